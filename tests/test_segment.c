/* The extended-light model (issue 17): a bead quadric swept along a segment, its shape, its
 * outline distance, its starting point from the highlights' axes and its refinement. */
#include "testutil.h"

#include "core/rng.h"
#include "core/status.h"
#include "sfm/camera.h"
#include "specular/conic.h"
#include "specular/predict.h"
#include "specular/quadric.h"
#include "specular/segment.h"
#include "synth.h"

static const double K[9] = {500, 0, 320, 0, 500, 240, 0, 0, 1};

enum { V = 12, NS = 64 };

static const double normal[3] = {0, 0, 1};

/* A 1.0 m tube 1.5 m above the plane z = 0: the bead round in the plane (radius 4 cm) and 1.5 cm
 * half-thick along its normal, as jm_segment_refine's last stage models it. */
static void truth(jm_segment *s)
{
    jm_ellipsoid e = {{0.1, 0.0, 1.5}, {0.04, 0.04, 0.015}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    jm_ellipsoid_to_dual(&e, s->Q);
    s->h[0] = 0.5 * cos(0.12), s->h[1] = 0.5 * sin(0.12), s->h[2] = 0;
    s->bulge = 0.3; /* the middle bead 14 % wider than the ends' */
    s->g[0] = s->g[1] = s->g[2] = 0;
}

/* V mirrored views on an arc of arc_deg around the tube. */
static void views_arc(double Pm[V][12], double arc_deg)
{
    double S[16];
    jm_synth_S_z0(S);
    for (int i = 0; i < V; i++) {
        /* around the tube, each looking at where its centre's highlight is */
        double R[9], t[3], P[12], ang = (-0.5 + (double)i / (V - 1)) * arc_deg * M_PI / 180 - M_PI / 2, h = 1.0 + 0.25 * sin(1.7 * i);
        double C[3] = {0.1 + 0.9 * cos(ang), 0.9 * sin(ang), h}, L[3] = {0.1, 0.0, -1.5}, s = h / (h - L[2]);
        double target[3] = {C[0] + s * (L[0] - C[0]), C[1] + s * (L[1] - C[1]), 0};
        jm_synth_camera(i, V, arc_deg, 0.9, h, target, R, t);
        for (int k = 0; k < 3; k++) t[k] = -(R[3 * k] * C[0] + R[3 * k + 1] * C[1] + R[3 * k + 2] * C[2]);
        jm_camera_P(K, R, t, P);
        jm_mirror_camera(P, S, Pm[i]);
    }
}

static void views(double Pm[V][12]) { views_arc(Pm, 140); }

/* Bisection from (x, y), inside, along (dx, dy) to the outline (distance 0 to 1e-12). */
static void to_outline(const double Pm[12], const jm_segment *s, double x, double y, double dx, double dy, double far, double *pt)
{
    double lo = 0, hi = far;
    assert_true(jm_segment_distance(Pm, s, x, y, NULL) < 0);
    assert_true(jm_segment_distance(Pm, s, x + hi * dx, y + hi * dy, NULL) > 0);
    for (int it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi);
        if (jm_segment_distance(Pm, s, x + mid * dx, y + mid * dy, NULL) < 0) lo = mid;
        else hi = mid;
    }
    pt[0] = x + lo * dx, pt[1] = y + lo * dy;
}

/* NS points exactly on the outline, spread along it as a detector's contour samples are: 24 on
 * each side (rays across the axis between the end conics' centres) and 8 round each end cap. */
static void outline(const double Pm[12], const jm_segment *s, double *pts)
{
    jm_shape sh;
    assert_true(jm_segment_shape(Pm, s, 0, &sh));
    const jm_ellipse *c0 = &sh.e[0], *c1 = &sh.e[sh.n - 1];
    double ax = c1->cx - c0->cx, ay = c1->cy - c0->cy, len = hypot(ax, ay), far = 4 * fmax(c0->a, c1->a);
    ax /= len, ay /= len;
    int k = 0;
    for (int side = -1; side <= 1; side += 2)
        for (int j = 0; j < 24; j++, k++) {
            double u = (j + 0.5) / 24;
            to_outline(Pm, s, c0->cx + u * len * ax, c0->cy + u * len * ay, -side * ay, side * ax, far, pts + 2 * k);
        }
    for (int end = 0; end < 2; end++)
        for (int j = 0; j < 8; j++, k++) {
            const jm_ellipse *c = end ? c1 : c0;
            double a = -M_PI / 2 + M_PI * (j + 0.5) / 8, ox = end ? ax : -ax, oy = end ? ay : -ay;
            to_outline(Pm, s, c->cx, c->cy, ox * cos(a) - oy * sin(a), ox * sin(a) + oy * cos(a), far, pts + 2 * k);
        }
    assert_int_equal(k, NS);
}

/* Larger of the two end-point errors, the ends taken in either order (h and -h are one model). */
static double ends_error(const jm_segment *a, const jm_segment *b)
{
    double a0[3], a1[3], b0[3], b1[3], same = 0, swap = 0;
    jm_segment_ends(a, NULL, a0, a1);
    jm_segment_ends(b, NULL, b0, b1);
    double d00 = 0, d11 = 0, d01 = 0, d10 = 0;
    for (int i = 0; i < 3; i++) {
        d00 += pow(a0[i] - b0[i], 2), d11 += pow(a1[i] - b1[i], 2);
        d01 += pow(a0[i] - b1[i], 2), d10 += pow(a1[i] - b0[i], 2);
    }
    same = fmax(sqrt(d00), sqrt(d11)), swap = fmax(sqrt(d01), sqrt(d10));
    return fmin(same, swap);
}

/* A zero segment is the paper's quadric: one conic, the same ellipse, Sampson distance. */
static void test_compact_is_the_quadric(void **st)
{
    (void)st;
    double Pm[V][12];
    views(Pm);
    jm_segment s;
    truth(&s);
    s.h[0] = s.h[1] = s.h[2] = 0;
    jm_shape sh;
    jm_ellipse e;
    double C[9];
    assert_true(jm_segment_shape(Pm[3], &s, 0, &sh));
    assert_true(jm_predict_has_conic(Pm[3], s.Q, &e, C));
    assert_int_equal(sh.n, 1);
    assert_near(sh.e[0].cx, e.cx, 1e-9);
    assert_near(sh.e[0].a, e.a, 1e-9);
    assert_near(sh.equiv.b, e.b, 1e-9);
    double x = e.cx + 1.3 * e.a * cos(e.theta), y = e.cy + 1.3 * e.a * sin(e.theta);
    assert_true(jm_segment_distance(Pm[3], &s, x, y, NULL) > 0);
}

/* The shape's raster (the conics' union) is the set where the outline distance is negative,
 * but for pixels within half a pixel of the outline; the union's moments are the equivalent
 * ellipse's. */
static void test_shape_matches_distance(void **st)
{
    (void)st;
    double Pm[V][12];
    views(Pm);
    jm_segment s;
    truth(&s);
    const int W = 640, H = 480;
    unsigned char *m = calloc((size_t)W * H, 1);
    for (int v = 0; v < V; v += 3) {
        jm_shape sh;
        assert_true(jm_segment_shape(Pm[v], &s, 0, &sh));
        assert_true(sh.n > 20);
        memset(m, 0, (size_t)W * H);
        size_t n = jm_predict_shape_raster(NULL, &sh, m, W, H, 255), cnt = 0, wrong = 0;
        double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
        double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9; /* outside the conics' boxes nothing is set */
        for (int k = 0; k < sh.n; k++) {
            double a0, b0, a1, b1;
            jm_ellipse_bbox(&sh.e[k], &a0, &b0, &a1, &b1);
            x0 = fmin(x0, a0), y0 = fmin(y0, b0), x1 = fmax(x1, a1), y1 = fmax(y1, b1);
        }
        for (int j = (int)fmax(0, y0 - 3); j < (int)fmin(H, y1 + 3); j++)
            for (int i = (int)fmax(0, x0 - 3); i < (int)fmin(W, x1 + 3); i++) {
                double x = i + 0.5, y = j + 0.5, d = jm_segment_distance(Pm[v], &s, x, y, NULL);
                int in = m[(size_t)j * W + i] != 0;
                if (in) cnt++, sx += x, sy += y, sxx += x * x, sxy += x * y, syy += y * y;
                if (fabs(d) > 0.5 && in != (d < 0)) wrong++;
            }
        assert_int_equal(cnt, n);
        assert_int_equal(wrong, 0);
        /* moments: centre within a pixel, the covariance's eigen-axes within 3 % */
        sx /= cnt, sy /= cnt;
        double cxx = sxx / cnt - sx * sx, cxy = sxy / cnt - sx * sy, cyy = syy / cnt - sy * sy;
        double tr = cxx + cyy, det = cxx * cyy - cxy * cxy, l1 = 0.5 * tr + sqrt(0.25 * tr * tr - det), l2 = tr - l1;
        assert_near(sh.equiv.cx, sx, 0.02 * sh.equiv.a);
        assert_near(sh.equiv.cy, sy, 0.02 * sh.equiv.a);
        assert_near(sh.equiv.a, 2 * sqrt(l1), 0.03 * sh.equiv.a);
        assert_near(sh.equiv.b, 2 * sqrt(l2), 0.05 * sh.equiv.b);
    }
    free(m);
}

/* Exact outlines: from the start built on the outlines' fitted ellipses, the refinement recovers
 * the tube's end points to 1e-6 m, its bulge to 1e-6 and its outline distance to 1e-6 px. */
static void test_recovers_exact(void **st)
{
    (void)st;
    static double Pm[V][12], pts[V][2 * NS];
    const double *Pv[V], *Sv[V];
    int ns[V];
    jm_ellipse e[V];
    views(Pm);
    jm_segment s, s0, r;
    truth(&s);
    for (int i = 0; i < V; i++) {
        outline(Pm[i], &s, pts[i]);
        assert_int_equal(jm_ellipse_fit(pts[i], NS, &e[i], NULL), 0);
        Pv[i] = Pm[i], Sv[i] = pts[i], ns[i] = NS;
    }
    assert_int_equal(jm_segment_init(Pv, e, Sv, ns, NULL, V, K[0], &s0), 0);
    double err0 = ends_error(&s0, &s);
    printf("start: ends %.1f mm off, RMS %.2f px\n", 1000 * err0, jm_segment_rms(Pv, Sv, ns, V, &s0));
    assert_true(err0 < 0.2);
    jm_lsq_summary sum;
    assert_int_equal(jm_segment_refine(Pv, Sv, ns, V, &s0, normal, 200, JM_LOSS_NONE, 1, &r, &sum), 0);
    double err = ends_error(&r, &s), rms = jm_segment_rms(Pv, Sv, ns, V, &r);
    printf("refined: ends %.3g m off, bulge %.3g off, RMS %.3g px (%s)\n", err, r.bulge - s.bulge, rms, sum.brief);
    assert_true(err < 1e-6);
    assert_near(r.bulge, s.bulge, 1e-6);
    assert_true(rms < 1e-6);
}

/* A real track's refinement that stopped (issue 37, a Blender capture of 2026-12-25: a 0.8 m
 * tube over walnut, its true cameras, frames 1-21; the panel start of one cross-validation fold,
 * 16 views): in views where the streak runs out of the frame past its bottom border, a step of
 * the numerical derivative left the shape's domain on one side (a bead whose image is no longer an
 * ellipse), Ceres stopped with FAILURE, and that fold had no panel. Its mirrored cameras, contour
 * samples and start are in tests/data/segment_edge.txt, as the quadrics stage passed them. The
 * refinement now converges, its contour RMS below the start's. */
static void test_refine_at_the_view_edge(void **st)
{
    (void)st;
    FILE *f = fopen(JM_SOURCE_DIR "/tests/data/segment_edge.txt", "r");
    assert_non_null(f);
    int nv, iters, loss;
    double nrm[3], scale;
    jm_segment s0, r;
    assert_int_equal(fscanf(f, "%d %lf %lf %lf %d %d %lf", &nv, &nrm[0], &nrm[1], &nrm[2], &iters, &loss, &scale), 7);
    for (int k = 0; k < 16; k++) assert_int_equal(fscanf(f, "%lf", &s0.Q[k]), 1);
    for (int k = 0; k < 3; k++) assert_int_equal(fscanf(f, "%lf", &s0.h[k]), 1);
    for (int k = 0; k < 3; k++) assert_int_equal(fscanf(f, "%lf", &s0.g[k]), 1);
    assert_int_equal(fscanf(f, "%lf", &s0.bulge), 1);
    double(*Pm)[12] = malloc(sizeof *Pm * (size_t)nv), **pts = calloc((size_t)nv, sizeof *pts);
    const double **Pv = malloc(sizeof *Pv * (size_t)nv), **Sv = malloc(sizeof *Sv * (size_t)nv);
    int *ns = malloc(sizeof *ns * (size_t)nv);
    for (int v = 0; v < nv; v++) {
        for (int k = 0; k < 12; k++) assert_int_equal(fscanf(f, "%lf", &Pm[v][k]), 1);
        assert_int_equal(fscanf(f, "%d", &ns[v]), 1);
        pts[v] = malloc(sizeof **pts * 2 * (size_t)(ns[v] ? ns[v] : 1));
        for (int k = 0; k < 2 * ns[v]; k++) assert_int_equal(fscanf(f, "%lf", &pts[v][k]), 1);
        Pv[v] = Pm[v], Sv[v] = pts[v];
    }
    fclose(f);
    jm_lsq_summary sum;
    const int rc = jm_segment_refine(Pv, Sv, ns, nv, &s0, nrm, iters, loss, scale, &r, &sum);
    const double rms0 = jm_segment_rms(Pv, Sv, ns, nv, &s0), rms = rc ? NAN : jm_segment_rms(Pv, Sv, ns, nv, &r);
    printf("%d views: rc %d (%s), contour RMS %.2f px from %.2f\n", nv, rc, rc ? jm_last_error() : sum.brief, rms, rms0);
    assert_int_equal(rc, 0);
    assert_true(rms < rms0);
    for (int v = 0; v < nv; v++) free(pts[v]);
    free(pts), free(Pm), free(Pv), free(Sv), free(ns);
}

/* Noisy (0.3 px) outlines, a third of the views cut (their samples past a line across the
 * streak dropped, as by the frame's border, and their ends not used for the start): ends within
 * 5 mm (1.7 mm here). */
static void test_recovers_noisy_cut(void **st)
{
    (void)st;
    static double Pm[V][12], pts[V][2 * NS];
    const double *Pv[V], *Sv[V];
    int ns[V];
    unsigned char ends_ok[V];
    jm_ellipse e[V];
    jm_rng g;
    jm_rng_seed(&g, 17);
    views(Pm);
    jm_segment s, s0, r;
    truth(&s);
    for (int i = 0; i < V; i++) {
        double clean[2 * NS];
        outline(Pm[i], &s, clean);
        jm_shape sh;
        assert_true(jm_segment_shape(Pm[i], &s, 0, &sh));
        const jm_ellipse *q = &sh.equiv;
        int n = 0;
        ends_ok[i] = i % 3 != 1;
        for (int k = 0; k < NS; k++) {
            double along = (clean[2 * k] - q->cx) * cos(q->theta) + (clean[2 * k + 1] - q->cy) * sin(q->theta);
            if (!ends_ok[i] && along > 0.3 * q->a) continue; /* cut */
            pts[i][2 * n] = clean[2 * k] + 0.3 * jm_rng_normal(&g);
            pts[i][2 * n + 1] = clean[2 * k + 1] + 0.3 * jm_rng_normal(&g);
            n++;
        }
        assert_int_equal(jm_ellipse_fit(pts[i], n, &e[i], NULL), 0);
        Pv[i] = Pm[i], Sv[i] = pts[i], ns[i] = n;
    }
    assert_int_equal(jm_segment_init(Pv, e, Sv, ns, ends_ok, V, K[0], &s0), 0);
    jm_lsq_summary sum;
    assert_int_equal(jm_segment_refine(Pv, Sv, ns, V, &s0, normal, 200, JM_LOSS_CAUCHY, 2, &r, &sum), 0);
    double err = ends_error(&r, &s), rms = jm_segment_rms(Pv, Sv, ns, V, &r);
    printf("noisy, cut: start %.1f mm off; refined ends %.2f mm off, bulge %.3f (true %.3f), RMS %.3f px\n", 1000 * ends_error(&s0, &s), 1000 * err,
           r.bulge, s.bulge, rms);
    assert_true(err < 0.005);
    assert_near(r.bulge, s.bulge, 0.05);
    assert_true(rms < 0.4);
}

/* Views over 24 degrees only, noisy (0.3 px), two of them a fragment's: the highlight split, its
 * ellipse fitted to 60 % of the streak and tilted by 0.2 rad (as the generator's sharp tube over
 * 40 degrees, whose least-squares start line lay 60 degrees off and every end behind the cameras,
 * so the tube was dropped). The start's ends lie within 0.2 m, and the refinement on the good
 * views' samples brings them within 2 cm. */
static void test_start_ignores_fragments(void **st)
{
    (void)st;
    static double Pm[V][12], pts[V][2 * NS];
    const double *Pv[V], *Sv[V];
    int ns[V];
    unsigned char ends_ok[V];
    jm_ellipse e[V];
    jm_rng g;
    jm_rng_seed(&g, 5);
    views_arc(Pm, 24);
    jm_segment s, s0, r;
    truth(&s);
    for (int i = 0; i < V; i++) {
        outline(Pm[i], &s, pts[i]);
        for (int k = 0; k < 2 * NS; k++) pts[i][k] += 0.3 * jm_rng_normal(&g);
        assert_int_equal(jm_ellipse_fit(pts[i], NS, &e[i], NULL), 0);
        Pv[i] = Pm[i], Sv[i] = pts[i], ns[i] = NS, ends_ok[i] = 1;
        if (i == 3 || i == 8) { /* a fragment: one end's part, tilted */
            e[i].cx += 0.4 * e[i].a * cos(e[i].theta), e[i].cy += 0.4 * e[i].a * sin(e[i].theta);
            e[i].a *= 0.6, e[i].theta += 0.2, ends_ok[i] = 0, ns[i] = 0;
        }
    }
    assert_int_equal(jm_segment_init(Pv, e, Sv, ns, ends_ok, V, K[0], &s0), 0);
    double err0 = ends_error(&s0, &s);
    jm_lsq_summary sum;
    assert_int_equal(jm_segment_refine(Pv, Sv, ns, V, &s0, normal, 200, JM_LOSS_CAUCHY, 2, &r, &sum), 0);
    double err = ends_error(&r, &s);
    printf("24 degrees, 2 fragments: start ends %.1f mm off, refined %.1f mm, RMS %.3f px\n", 1000 * err0, 1000 * err, jm_segment_rms(Pv, Sv, ns, V, &r));
    assert_true(err0 < 0.2);
    assert_true(err < 0.02);
}

/* Planes that cannot pin a line (one view) are an error with its reason. */
static void test_init_needs_views(void **st)
{
    (void)st;
    double Pm[V][12];
    views(Pm);
    const double *Pv[1] = {Pm[0]}, pts[2] = {320, 240}, *Sv[1] = {pts};
    int ns[1] = {1};
    jm_ellipse e = {320, 240, 80, 8, 0.1};
    jm_segment s0;
    assert_int_equal(jm_segment_init(Pv, &e, Sv, ns, NULL, 1, K[0], &s0), JM_ERR_GEOMETRY);
    assert_string_equal(jm_last_error(), "segment: 1 views, need at least 2");
}

/* ---- panels (issue 37) ---- */

/* A 0.5 x 0.3 m panel 1.5 m above the plane, turned 0.4 rad, its bead round in the plane (2 cm)
 * and 1 cm half-thick along its normal. */
static void panel_truth(jm_segment *s)
{
    jm_ellipsoid e = {{0.1, 0.0, 1.5}, {0.02, 0.02, 0.01}, {1, 0, 0, 0, 1, 0, 0, 0, 1}};
    jm_ellipsoid_to_dual(&e, s->Q);
    s->h[0] = 0.25 * cos(0.4), s->h[1] = 0.25 * sin(0.4), s->h[2] = 0;
    s->g[0] = -0.15 * sin(0.4), s->g[1] = 0.15 * cos(0.4), s->g[2] = 0;
    s->bulge = 0;
}

/* NS points on the panel's outline: bisection along rays from its equivalent ellipse's centre. */
static void panel_outline(const double Pm[12], const jm_segment *s, double *pts)
{
    jm_shape sh;
    assert_true(jm_segment_shape(Pm, s, 0, &sh));
    assert_int_equal(sh.nq, 4);
    for (int k = 0; k < NS; k++) {
        const double a = 2 * M_PI * (k + 0.5) / NS;
        to_outline(Pm, s, sh.equiv.cx, sh.equiv.cy, cos(a), sin(a), 3 * sh.equiv.a, pts + 2 * k);
    }
}

/* The largest distance from a true corner to the nearest corner of r (the half axes' signs and
 * order are one model). */
static double corners_error(const jm_segment *r, const jm_segment *s)
{
    double cr[3], cs[3], worst = 0;
    jm_segment_ends(r, cr, NULL, NULL), jm_segment_ends(s, cs, NULL, NULL);
    for (int a = -1; a <= 1; a += 2)
        for (int b = -1; b <= 1; b += 2) {
            double best = INFINITY;
            for (int c = -1; c <= 1; c += 2)
                for (int d = -1; d <= 1; d += 2) {
                    double e = 0;
                    for (int i = 0; i < 3; i++) e += pow(cs[i] + a * s->h[i] + b * s->g[i] - (cr[i] + c * r->h[i] + d * r->g[i]), 2);
                    best = fmin(best, sqrt(e));
                }
            worst = fmax(worst, best);
        }
    return worst;
}

/* jm_predict_shape_soft writes nothing outside jm_predict_shape_soft_box (a tube and a panel, a
 * pinhole and a distorted camera), and the box is that of what it writes, give or take its margins. */
static void test_soft_box(void **st)
{
    (void)st;
    double Pm[V][12];
    views(Pm);
    const int W = 640, H = 480;
    const jm_camera radial = {1, JM_CAM_SIMPLE_RADIAL, W, H, 4, {500, 320, 240, -0.08}};
    float *img = malloc(sizeof *img * (size_t)W * H);
    int tested = 0;
    for (int kind = 0; kind < 2; kind++)
        for (int c = 0; c < 2; c++)
            for (int v = 0; v < V; v += 4) {
                jm_segment s;
                jm_shape sh;
                if (kind) panel_truth(&s);
                else truth(&s);
                if (!jm_segment_shape(Pm[v], &s, 0, &sh)) continue;
                const jm_camera *cam = c ? &radial : NULL;
                int b[4] = {W, H, -1, -1}, nz[4] = {W, H, -1, -1};
                jm_predict_shape_soft_box(cam, &sh, 0.5, W, H, b);
                memset(img, 0, sizeof *img * (size_t)W * H);
                jm_predict_shape_soft(cam, &sh, 0.5, img, W, H);
                for (int y = 0; y < H; y++)
                    for (int x = 0; x < W; x++) {
                        if (img[(size_t)y * W + x] == 0) continue;
                        if (x < b[0] || x > b[2] || y < b[1] || y > b[3]) fail_msg("kind %d camera %d view %d: (%d, %d) outside the box", kind, c, v, x, y);
                        nz[0] = x < nz[0] ? x : nz[0], nz[2] = x > nz[2] ? x : nz[2], nz[1] = y < nz[1] ? y : nz[1], nz[3] = y;
                    }
                if (nz[2] < 0) continue;
                for (int k = 0; k < 2; k++) {
                    assert_true(nz[k] - b[k] <= 4 + 0.1 * (nz[k + 2] - nz[k]));
                    assert_true(b[k + 2] - nz[k + 2] <= 4 + 0.1 * (nz[k + 2] - nz[k]));
                }
                tested++;
            }
    assert_true(tested >= 8);
    free(img);
}

/* The panel's raster (edge conics and the corners' quadrilateral) is where its outline distance is
 * negative, but for pixels within a pixel of the outline; the distance is continuous across the
 * quadrilateral's edges (its two formulas meet there). */
static void test_panel_shape_matches_distance(void **st)
{
    (void)st;
    double Pm[V][12];
    views(Pm);
    jm_segment s;
    panel_truth(&s);
    assert_true(jm_segment_is_panel(&s));
    const int W = 640, H = 480;
    unsigned char *m = calloc((size_t)W * H, 1);
    for (int v = 0; v < V; v += 3) {
        jm_shape sh;
        assert_true(jm_segment_shape(Pm[v], &s, 0, &sh));
        assert_int_equal(sh.nq, 4);
        memset(m, 0, (size_t)W * H);
        size_t n = jm_predict_shape_raster(NULL, &sh, m, W, H, 1), inside = 0, bad = 0;
        for (int j = 0; j < H; j++)
            for (int i = 0; i < W; i++) {
                const double d = jm_segment_distance(Pm[v], &s, i + 0.5, j + 0.5, NULL);
                inside += m[(size_t)j * W + i];
                if (fabs(d) > 1 && (d < 0) != (m[(size_t)j * W + i] == 1)) bad++;
            }
        assert_int_equal(inside, n);
        assert_true(n > 2000);
        assert_int_equal(bad, 0);
        /* across an edge of the quadrilateral, from its middle outwards */
        const double mx = 0.5 * (sh.quad[0] + sh.quad[2]), my = 0.5 * (sh.quad[1] + sh.quad[3]);
        const double cx = 0.25 * (sh.quad[0] + sh.quad[2] + sh.quad[4] + sh.quad[6]), cy = 0.25 * (sh.quad[1] + sh.quad[3] + sh.quad[5] + sh.quad[7]);
        const double ux = (mx - cx) / hypot(mx - cx, my - cy), uy = (my - cy) / hypot(mx - cx, my - cy);
        const double din = jm_segment_distance(Pm[v], &s, mx - 1e-6 * ux, my - 1e-6 * uy, NULL);
        const double dout = jm_segment_distance(Pm[v], &s, mx + 1e-6 * ux, my + 1e-6 * uy, NULL);
        assert_true(din < 0);
        assert_near(din, dout, 1e-4);
        /* the equivalent ellipse: about the union's area */
        assert_near(M_PI * sh.equiv.a * sh.equiv.b, (double)n, 0.1 * n);
    }
    free(m);
}

/* Exact outlines, the start from jm_panel_init given a centre 5 cm off: the refinement recovers
 * the corners to 0.1 mm and the outline to 1e-4 px; with 0.3 px noise and a third of the views
 * cut (their samples past a line dropped, as by the frame's border), the corners within 1 cm. */
static void test_panel_recovers(void **st)
{
    (void)st;
    static double Pm[V][12], pts[V][2 * NS], cut[V][2 * NS];
    const double *Pv[V], *Sv[V], *Cv[V];
    int ns[V], nc[V];
    jm_rng g;
    jm_rng_seed(&g, 23);
    views(Pm);
    jm_segment s, s0, r;
    panel_truth(&s);
    for (int i = 0; i < V; i++) {
        panel_outline(Pm[i], &s, pts[i]);
        Pv[i] = Pm[i], Sv[i] = pts[i], ns[i] = NS, Cv[i] = cut[i], nc[i] = 0;
        double mx = 0;
        for (int k = 0; k < NS; k++) mx += pts[i][2 * k] / NS;
        for (int k = 0; k < NS; k++) {
            if (i % 3 == 1 && pts[i][2 * k] > mx + 10) continue; /* cut */
            cut[i][2 * nc[i]] = pts[i][2 * k] + 0.3 * jm_rng_normal(&g), cut[i][2 * nc[i] + 1] = pts[i][2 * k + 1] + 0.3 * jm_rng_normal(&g);
            nc[i]++;
        }
    }
    double c[3];
    jm_segment_ends(&s, c, NULL, NULL);
    c[0] += 0.03, c[1] -= 0.03, c[2] += 0.02;
    assert_int_equal(jm_panel_init(Pv, Sv, ns, V, c, normal, &s0), 0);
    assert_true(jm_segment_is_panel(&s0));
    double err0 = corners_error(&s0, &s);
    printf("panel start: corners %.1f mm off, RMS %.2f px\n", 1000 * err0, jm_segment_rms(Pv, Sv, ns, V, &s0));
    assert_true(err0 < 0.1);
    jm_lsq_summary sum;
    assert_int_equal(jm_segment_refine(Pv, Sv, ns, V, &s0, normal, 200, JM_LOSS_NONE, 1, &r, &sum), 0);
    double err = corners_error(&r, &s), rms = jm_segment_rms(Pv, Sv, ns, V, &r);
    printf("panel refined: corners %.3g m off, RMS %.3g px (%s)\n", err, rms, sum.brief);
    assert_true(jm_segment_is_panel(&r));
    assert_true(err < 1e-4);
    assert_true(rms < 1e-4);
    assert_int_equal(jm_panel_init(Pv, Cv, nc, V, c, normal, &s0), 0);
    assert_int_equal(jm_segment_refine(Pv, Cv, nc, V, &s0, normal, 200, JM_LOSS_CAUCHY, 2, &r, &sum), 0);
    err = corners_error(&r, &s);
    printf("panel noisy and cut: corners %.1f mm off, RMS %.2f px\n", 1000 * err, jm_segment_rms(Pv, Cv, nc, V, &r));
    assert_true(err < 0.01);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_compact_is_the_quadric),  cmocka_unit_test(test_shape_matches_distance),
        cmocka_unit_test(test_soft_box),                cmocka_unit_test(test_recovers_exact),
        cmocka_unit_test(test_refine_at_the_view_edge), cmocka_unit_test(test_recovers_noisy_cut),
        cmocka_unit_test(test_start_ignores_fragments), cmocka_unit_test(test_init_needs_views),
        cmocka_unit_test(test_panel_shape_matches_distance), cmocka_unit_test(test_panel_recovers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
