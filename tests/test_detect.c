#include "testutil.h"

#include "io/cv.h"
#include "io/srgb.h"
#include "core/numeric.h"
#include "core/rng.h"
#include "specular/detect.h"

enum { W = 640, H = 480 };

/* Pixel (x, y)'s centre in ellipse e's normalised radius, squared (1 on its outline). */
static double ellipse_r2(const jm_ellipse *e, int x, int y)
{
    double u = x + 0.5, v = y + 0.5, c = cos(e->theta), s = sin(e->theta);
    double du = ((u - e->cx) * c + (v - e->cy) * s) / e->a, dv = (-(u - e->cx) * s + (v - e->cy) * c) / e->b;
    return du * du + dv * dv;
}

/* A highlight: whiteness 255 inside the ellipse scaled by 1, falling linearly to the background at
 * scale 2; a textured grey background; a flat white square; a saturated orange patch. */
static void scene(jm_image *img, const jm_ellipse *e, double bg)
{
    jm_rng r;
    jm_rng_seed(&r, 1);
    jm_image_alloc(img, W, H, 3);
    double C[9];
    jm_ellipse_to_point(e, C);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double rho = sqrt(ellipse_r2(e, x, y));
            double w = rho <= 1 ? 255 : rho >= 2 ? bg : 255 - (255 - bg) * (rho - 1);
            double tex = 8 * jm_rng_normal(&r);
            unsigned char *p = img->data + (size_t)y * img->stride + 3 * (size_t)x;
            if (x > 480 && x < 540 && y > 60 && y < 120) { /* flat white object */
                p[0] = p[1] = p[2] = 252;
            } else if (x > 60 && x < 140 && y > 360 && y < 420) { /* bright but saturated */
                p[0] = 0, p[1] = 140, p[2] = 255;
            } else {
                double g = w + (rho >= 2 ? tex : 0);
                unsigned char q = (unsigned char)(g < 0 ? 0 : g > 255 ? 255 : g);
                p[0] = q, p[1] = q, p[2] = (unsigned char)fmin(255, q + (rho >= 2 ? 6 : 0));
            }
        }
}

static void test_known_ellipse(void **s)
{
    (void)s;
    jm_ellipse truth = {300.3, 250.6, 48, 30, 0.5};
    jm_image img;
    scene(&img, &truth, 90);
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    jm_detection d;
    assert_int_equal(jm_detect_frame(&img, NULL, &o, &d), 0);
    assert_int_equal(d.nblobs, 1); /* the white square and the orange patch are not highlights */
    assert_true(d.rejected >= 1);
    const jm_blob *b = &d.blobs[0];
    assert_true(b->fit_ok);
    /* the detected outline is the ellipse scaled to where whiteness crosses the threshold */
    double k = 1 + (255 - d.threshold) / (255 - 90);
    print_message("threshold %.1f, fitted c=(%.3f, %.3f) a=%.3f b=%.3f th=%.4f; expected a=%.3f b=%.3f\n", d.threshold,
                  b->ellipse.cx, b->ellipse.cy, b->ellipse.a, b->ellipse.b, b->ellipse.theta, k * truth.a, k * truth.b);
    assert_near(b->ellipse.cx, truth.cx, 0.1);
    assert_near(b->ellipse.cy, truth.cy, 0.1);
    assert_near(b->ellipse.a / (k * truth.a), 1, 0.01);
    assert_near(b->ellipse.b / (k * truth.b), 1, 0.01);
    assert_near(b->ellipse.theta, truth.theta, 0.01);
    assert_true(b->fit_iou > 0.97);
    assert_int_equal(b->nsamples, o.samples);
    assert_false(b->border);
    /* the mask holds exactly the blob */
    size_t n = 0;
    for (size_t p = 0; p < (size_t)W * H; p++) n += d.mask[p] == 255;
    assert_int_equal(n, (size_t)b->area);
    jm_detection_free(&d);
    jm_image_free(&img);
}

/* Two highlights that touch: the brighter of the two scenes per pixel. */
static void merged_scene(jm_image *img, const jm_ellipse *a, const jm_ellipse *b)
{
    jm_image other;
    scene(img, a, 90);
    scene(&other, b, 90);
    for (size_t p = 0; p < (size_t)W * H * 3; p++) img->data[p] = img->data[p] > other.data[p] ? img->data[p] : other.data[p];
    jm_image_free(&other);
}

static void test_two_merged_highlights_split(void **s)
{
    (void)s;
    jm_image img;
    jm_ellipse a = {250, 240, 40, 26, 0.2}, b = {335, 250, 34, 30, -0.3};
    merged_scene(&img, &a, &b);
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    jm_detection d;
    assert_int_equal(jm_detect_frame(&img, NULL, &o, &d), 0);
    assert_int_equal(d.nblobs, 2);
    /* each part's ellipse lies at its highlight */
    double c0 = fmin(hypot(d.blobs[0].ellipse.cx - a.cx, d.blobs[0].ellipse.cy - a.cy), hypot(d.blobs[0].ellipse.cx - b.cx, d.blobs[0].ellipse.cy - b.cy));
    double c1 = fmin(hypot(d.blobs[1].ellipse.cx - a.cx, d.blobs[1].ellipse.cy - a.cy), hypot(d.blobs[1].ellipse.cx - b.cx, d.blobs[1].ellipse.cy - b.cy));
    print_message("split parts: areas %d %d, centre errors %.2f %.2f px\n", d.blobs[0].area, d.blobs[1].area, c0, c1);
    assert_true(c0 < 6 && c1 < 6);
    assert_true(d.blobs[0].cut && d.blobs[1].cut);
    jm_detection_free(&d);
    jm_image_free(&img);
}

/* The mask's regions, and the detect stage's second pass: a region the other views show to be a lit
 * surface (its centroid in drop_regions) is cleared, with the blob centred in it; the rest is as
 * before, pixel for pixel. */
static void test_regions_dropped(void **s)
{
    (void)s;
    jm_image img;
    jm_ellipse a = {200, 220, 40, 26, 0.2}, b = {420, 300, 30, 30, 0};
    merged_scene(&img, &a, &b);
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    jm_detection d, e;
    assert_int_equal(jm_detect_frame(&img, NULL, &o, &d), 0);
    assert_int_equal(d.nblobs, 2);
    double *r;
    int n;
    assert_int_equal(jm_detection_regions(&d, NULL, &r, &n), 0);
    assert_int_equal(n, 2);
    const double k = 1 + (255 - d.threshold) / (255 - 90); /* the outline's scale, as in test_known_ellipse */
    int rb = hypot(r[0] - b.cx, r[1] - b.cy) < hypot(r[5] - b.cx, r[6] - b.cy) ? 0 : 1;
    for (int q = 0; q < 2; q++) {
        const jm_ellipse *t = q == rb ? &b : &a;
        print_message("region %d: centroid (%.2f, %.2f), undistorted (%.2f, %.2f), major semi-axis %.2f; the highlight's (%.1f, %.1f), %.2f\n", q, r[5 * q],
                      r[5 * q + 1], r[5 * q + 2], r[5 * q + 3], r[5 * q + 4], t->cx, t->cy, k * t->a);
        assert_near(r[5 * q], t->cx, 0.5);
        assert_near(r[5 * q + 1], t->cy, 0.5);
        assert_true(r[5 * q + 2] == r[5 * q] && r[5 * q + 3] == r[5 * q + 1]); /* no camera */
        assert_near(r[5 * q + 4] / (k * t->a), 1, 0.03);
    }
    o.drop_regions = r + 5 * rb, o.ndrop_regions = 1;
    assert_int_equal(jm_detect_frame_diffuse(&img, NULL, &o, NULL, 1, &e), 0);
    assert_int_equal(e.nblobs, 1);
    assert_int_equal(e.rejected, d.rejected + 1);
    assert_true(hypot(e.blobs[0].cx - a.cx, e.blobs[0].cy - a.cy) < 1);
    long kept = 0, cleared = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            const size_t q = (size_t)y * W + x;
            const int in_b = hypot(x + 0.5 - b.cx, y + 0.5 - b.cy) < 2 * b.a;
            if (in_b) cleared += d.mask[q] != 0, assert_int_equal(e.mask[q], 0);
            else kept += e.mask[q] != 0, assert_int_equal(e.mask[q], d.mask[q]);
        }
    assert_true(cleared > 2000 && kept > 2000);
    free(r);
    jm_detection_free(&d), jm_detection_free(&e);
    jm_image_free(&img);
}

/* Unequal merged highlights: a part split off below min_part_frac of the merged blob is kept in
 * the mask, but its ellipse is not used (here the smaller part is a third of it). */
static void test_split_sliver_not_fitted(void **s)
{
    (void)s;
    jm_image img;
    jm_ellipse a = {236, 240, 50, 32, 0.2}, b = {335, 250, 30, 27, -0.3};
    merged_scene(&img, &a, &b);
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    for (int k = 0; k < 2; k++) {
        o.min_part_frac = k ? 0.4 : 0.15;
        jm_detection d;
        assert_int_equal(jm_detect_frame(&img, NULL, &o, &d), 0);
        assert_int_equal(d.nblobs, 2);
        double frac = (double)d.blobs[1].area / (d.blobs[0].area + d.blobs[1].area);
        print_message("min_part_frac %.2f: parts of %d and %d px (%.2f), fitted %d %d\n", o.min_part_frac, d.blobs[0].area, d.blobs[1].area,
                      frac, d.blobs[0].fit_ok, d.blobs[1].fit_ok);
        assert_true(frac > 0.15 && frac < 0.4);
        assert_true(d.blobs[0].fit_ok);
        assert_int_equal(d.blobs[1].fit_ok, !k);
        assert_int_equal(d.mask[(size_t)250 * W + 335], 255); /* in the mask either way */
        jm_detection_free(&d);
    }
    jm_image_free(&img);
}

static void test_nothing_to_detect(void **s)
{
    (void)s;
    jm_image img;
    jm_image_alloc(&img, W, H, 3);
    memset(img.data, 80, (size_t)W * H * 3);
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    jm_detection d;
    assert_int_equal(jm_detect_frame(&img, NULL, &o, &d), 0);
    assert_int_equal(d.nblobs, 0);
    for (size_t p = 0; p < (size_t)W * H; p++) assert_int_equal(d.mask[p], 0);
    jm_detection_free(&d);
    jm_image_free(&img);
}

/* A highlight of radiance 0.5 on ellipse e (1 at its centre) over the diffuse level dif(x, y),
 * times exposure and clipped at 1, into img (grey BGR), diffuse (times exposure) and truth (1
 * where the radiance is at least 0.5); returns truth's count. */
static long render_exposed(const jm_ellipse *e, double (*dif)(int x, int y), double exposure, jm_image *img, float *diffuse, unsigned char *truth)
{
    long nt = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double spec = 0.5 * pow(2.0, 1 - ellipse_r2(e, x, y)), d = dif(x, y);
            size_t q = (size_t)y * W + x;
            diffuse[q] = (float)(exposure * d);
            truth[q] = spec >= 0.5, nt += truth[q];
            unsigned char g = (unsigned char)(jm_linear_to_srgb(fmin(1, exposure * (d + spec))) + 0.5);
            unsigned char *p = img->data + (size_t)y * img->stride + 3 * (size_t)x;
            p[0] = p[1] = p[2] = g;
        }
    return nt;
}

/* The same as SDR frames hold it: the radiance clipped at 1. */
static long render_on_diffuse(const jm_ellipse *e, double (*dif)(int x, int y), jm_image *img, float *diffuse, unsigned char *truth)
{
    return render_exposed(e, dif, 1, img, diffuse, truth);
}

/* IoU of a detection's mask and the nt pixels of truth. */
static double mask_iou(const unsigned char *mask, const unsigned char *truth, long nt)
{
    long tp = 0, np = 0;
    for (size_t q = 0; q < (size_t)W * H; q++) tp += mask[q] && truth[q], np += mask[q] != 0;
    return (double)tp / (double)(np + nt - tp);
}

/* A fitted ellipse within 3 px and 8 % of its axes of the true one. */
static void assert_ellipse_near(const jm_ellipse *got, const jm_ellipse *e)
{
    assert_near(got->cx, e->cx, 3);
    assert_near(got->cy, e->cy, 3);
    assert_near(got->a, e->a, 0.08 * e->a);
    assert_near(got->b, e->b, 0.08 * e->b);
}

/* bright stone, dark veins wider than the closing */
static double veined(int x, int y) { return fmod(x * 0.7 + y * 0.4, 20) < 8 ? 0.2 : 0.75; }
/* white squares past the clip */
static double checker(int x, int y) { return ((x / 24) + (y / 24)) % 2 ? 1.1 : 0.04; }

/* Issue 16: a highlight on a bright veined surface, clipped well beyond where its specular
 * radiance reaches 0.5. Against the frame's own level the clipped area is the detection; with
 * the surface's diffuse level known per pixel (what the plane's map gives), the outline comes
 * from the veins, where the 0.5 crossing is measurable: the fitted ellipse is the true one, and
 * the clipped pixels outside it go (the stripes of bright stone between veins inside it are split
 * off as parts, so the mask is not the ellipse itself). */
static void test_clipped_on_bright_surface(void **s)
{
    (void)s;
    jm_image img;
    jm_image_alloc(&img, W, H, 3);
    static float diffuse[W * H];
    static unsigned char truth[W * H];
    const jm_ellipse e = {320, 240, 60, 40, 0.3};
    const long nt = render_on_diffuse(&e, veined, &img, diffuse, truth);
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    double iou[2];
    for (int k = 0; k < 2; k++) {
        jm_detection d;
        assert_int_equal(jm_detect_frame_diffuse(&img, NULL, &o, k ? diffuse : NULL, 1, &d), 0);
        iou[k] = mask_iou(d.mask, truth, nt);
        if (k) {
            assert_true(d.nblobs >= 1);
            const jm_blob *b = &d.blobs[0];
            print_message("with the diffuse level: blob %d px, %.2f of its edge measured, %.2f clipped, fitted %d, ellipse (%.1f, %.1f) %.1f x %.1f\n",
                          b->area, b->free_frac, b->clip_frac, b->fit_ok, b->ellipse.cx, b->ellipse.cy, b->ellipse.a, b->ellipse.b);
            assert_true(b->fit_ok);
            assert_true(b->clip_frac > 0.2);
            assert_ellipse_near(&b->ellipse, &e);
        }
        jm_detection_free(&d);
    }
    print_message("IoU with the true region: the frame's own level %.3f, the diffuse level %.3f\n", iou[0], iou[1]);
    assert_true(iou[0] < 0.7);
    assert_true(iou[1] > 0.75 && iou[1] > iou[0] + 0.5);
    jm_image_free(&img);
}

/* Issue 17: a sharp tube's highlight on a glossy surface is a streak with an edge as steep as a
 * white object's. Against the frame's own level it is rejected like one; measured against the
 * plane's diffuse map (where what is painted on the plane has no residual) the streak is kept,
 * while a compact sharp white square beside it is still taken for the top of an object. */
static void test_sharp_streak_on_map(void **s)
{
    (void)s;
    jm_image img;
    jm_image_alloc(&img, W, H, 3);
    static float diffuse[W * H];
    const double c = cos(0.4), sn = sin(0.4);
    long streak = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double u = x + 0.5 - 300, v = y + 0.5 - 220, along = u * c + v * sn, across = -u * sn + v * c;
            /* a capsule 200 x 14 px, its edge falling over 1.5 px */
            double d = fmax(fabs(along) - 93, 0), r = hypot(d, across), spec = 2.0 / (1 + exp((r - 7) / 0.5));
            double dif = 0.18 + 0.04 * sin(0.3 * x) * cos(0.2 * y);
            int square = x >= 480 && x < 500 && y >= 100 && y < 120; /* a white box top, 20 x 20 px */
            size_t q = (size_t)y * W + x;
            diffuse[q] = (float)dif;
            double lin = square ? 0.9 : dif + spec;
            streak += spec >= 0.5;
            unsigned char g = (unsigned char)(jm_linear_to_srgb(fmin(1, lin)) + 0.5);
            unsigned char *p = img.data + (size_t)y * img.stride + 3 * (size_t)x;
            p[0] = p[1] = p[2] = g;
        }
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    for (int k = 0; k < 2; k++) {
        jm_detection d;
        assert_int_equal(jm_detect_frame_diffuse(&img, NULL, &o, k ? diffuse : NULL, 1, &d), 0);
        long in_streak = 0, in_square = 0;
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                if (!d.mask[(size_t)y * W + x]) continue;
                if (x >= 480 && x < 500 && y >= 100 && y < 120) in_square++;
                else in_streak++;
            }
        print_message("%s: %d blobs, %d rejected; %ld of the streak's %ld px masked, %ld of the square's\n", k ? "against the map" : "own level",
                      d.nblobs, d.rejected, in_streak, streak, in_square);
        assert_int_equal(in_square, 0);
        if (k) {
            assert_int_equal(d.nblobs, 1);
            assert_true(in_streak >= 0.9 * streak && in_streak <= 1.1 * streak);
        } else {
            assert_int_equal(d.nblobs, 0);
        }
        jm_detection_free(&d);
    }
    jm_image_free(&img);
}

/* Issue 37: a highlight over a black-and-white checkerboard whose white squares clip on diffuse
 * light alone (dev_checker_floor: 0 highlights in 27 of 30 frames). Against the map, the white
 * squares are blind (their residual is a lower bound below the specular level) and the dark
 * squares show the highlight: the blind squares it encloses join it, the ones outside its
 * outline stay out, and one blob's ellipse is the true one. Before, the white squares were
 * candidates clipped like the highlight: everything white was one blob, rejected. */
static void test_checkerboard_blind_squares(void **s)
{
    (void)s;
    jm_image img;
    jm_image_alloc(&img, W, H, 3);
    static float diffuse[W * H];
    static unsigned char truth[W * H];
    const jm_ellipse e = {330, 250, 80, 50, 0.25};
    const long nt = render_on_diffuse(&e, checker, &img, diffuse, truth);
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    jm_detection d;
    assert_int_equal(jm_detect_frame_diffuse(&img, NULL, &o, diffuse, 1, &d), 0);
    const double iou = mask_iou(d.mask, truth, nt);
    int fitted = 0;
    for (int k = 0; k < d.nblobs; k++) fitted += d.blobs[k].fit_ok;
    assert_true(d.nblobs >= 1);
    const jm_blob *b = &d.blobs[0];
    print_message("checkerboard: %d blobs (%d fitted), mask IoU with the truth %.3f; largest: %d px, ellipse (%.1f, %.1f) %.1f x %.1f\n", d.nblobs,
                  fitted, iou, b->area, b->ellipse.cx, b->ellipse.cy, b->ellipse.a, b->ellipse.b);
    assert_int_equal(fitted, 1);
    assert_true(b->fit_ok);
    assert_ellipse_near(&b->ellipse, &e);
    assert_true(iou >= 0.9);
    jm_detection_free(&d);
    jm_image_free(&img);
}

/* dark stone under the light: nothing but the highlight's core clips */
static double dark(int x, int y) { return 0.15 + 0.1 * (((x / 9) + (y / 7)) % 3) / 2.0; }

/* Issue 36: an HDR video's frames hold its radiance times an exposure below 1 (io/hdr.h), and the
 * detector, its radiance levels exposed the same (jm_detect_opts_expose), finds in them what an SDR
 * frame shows, and where SDR clips the surface, the outline that SDR loses. On dark stone the mask
 * is the SDR frame's to within a pixel (every pixel that differs touches the SDR mask's edge); on
 * bright veined stone and on a checkerboard whose white squares clip (1.1 reference whites), the
 * exposure that puts the highlight's outline there at 0.95 of white (0.95 / 1.6) gives a mask
 * closer to the truth than SDR's. */
static void test_hdr_exposure(void **s)
{
    (void)s;
    static float diffuse[W * H];
    static unsigned char truth[W * H], sdr[W * H];
    double (*const surf[3])(int, int) = {dark, veined, checker};
    const char *names[3] = {"dark stone", "veined stone", "checkerboard"};
    const jm_ellipse e = {330, 250, 80, 50, 0.25};
    for (int k = 0; k < 3; k++) {
        double iou[2];
        long far = 0, diff = 0;
        for (int h = 0; h < 2; h++) {
            const double x = h ? 0.95 / (1.1 + 0.5) : 1;
            jm_image img;
            jm_image_alloc(&img, W, H, 3);
            const long nt = render_exposed(&e, surf[k], x, &img, diffuse, truth);
            jm_detect_opts o;
            jm_detect_opts_init(&o);
            jm_detect_opts_expose(&o, x);
            jm_detection d;
            assert_int_equal(jm_detect_frame_diffuse(&img, NULL, &o, diffuse, 1, &d), 0);
            iou[h] = mask_iou(d.mask, truth, nt);
            if (!h) memcpy(sdr, d.mask, sizeof sdr);
            for (int y = 1; h && y < H - 1; y++)
                for (int xx = 1; xx < W - 1; xx++) {
                    const size_t q = (size_t)y * W + xx;
                    if (!d.mask[q] == !sdr[q]) continue;
                    diff++;
                    int edge = 0; /* a pixel of the SDR mask's edge within one pixel */
                    for (int dy = -1; dy <= 1; dy++)
                        for (int dx = -1; dx <= 1; dx++) edge |= !sdr[q + (size_t)(dy * W) + dx] != !sdr[q];
                    far += !edge;
                }
            jm_detection_free(&d);
            jm_image_free(&img);
        }
        print_message("%s: IoU with the truth, SDR %.3f, HDR %.3f; %ld pixels differ, %ld of them more than a pixel from SDR's edge\n", names[k], iou[0],
                      iou[1], diff, far);
        if (k == 0) assert_int_equal(far, 0);
        else assert_true(iou[1] > iou[0] + 0.02);
        assert_true(iou[1] >= 0.9);
    }
}

/* Issue 17: a curved sharp streak with a ragged edge (noise in its radiance) keeps its outline:
 * the contour samples lie on its edge on both sides of the bend (samples on the convex hull of
 * the boundary ran along the chord of the inner side, up to its sagitta, 38 px, inside it, and
 * over every bump of the outer one). The splitter still cuts it at the concavities of its bend
 * (three parts here; the cuts' samples are dropped): left open. */
static void test_curved_ragged_streak(void **s)
{
    (void)s;
    jm_image img;
    jm_image_alloc(&img, W, H, 3);
    static float diffuse[W * H];
    const double R = 220, cx = 320, cy = 420, half = 35 * M_PI / 180, hw = 7; /* an arc of 70 degrees, 14 px wide */
    jm_rng g;
    jm_rng_seed(&g, 5);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double u = x + 0.5 - cx, v = y + 0.5 - cy, r = hypot(u, v), a = atan2(u, -v); /* a = 0 straight up */
            double off = fmax(fabs(a) - half, 0) * R, d = hypot(fmax(off, 0), r - R);
            if (fabs(a) <= half) d = fabs(r - R);
            double spec = 2.0 / (1 + exp((d - hw) / 0.5)) + 0.06 * jm_rng_normal(&g);
            double dif = 0.18 + 0.04 * sin(0.3 * x) * cos(0.2 * y);
            diffuse[(size_t)y * W + x] = (float)dif;
            unsigned char q = (unsigned char)(jm_linear_to_srgb(fmin(1, fmax(0, dif + spec))) + 0.5);
            unsigned char *p = img.data + (size_t)y * img.stride + 3 * (size_t)x;
            p[0] = p[1] = p[2] = q;
        }
    jm_detect_opts o;
    jm_detect_opts_init(&o);
    jm_detection d;
    assert_int_equal(jm_detect_frame_diffuse(&img, NULL, &o, diffuse, 1, &d), 0);
    assert_true(d.nblobs >= 1);
    /* the edge where spec = 0.5: hw + 0.5 ln 3 from the arc */
    const double edge = hw + 0.5 * log(3.0);
    double dev_in[1024], dev_out[1024];
    int nin = 0, nout = 0, nsamples = 0;
    for (int j = 0; j < d.nblobs; j++) {
        const jm_blob *b = &d.blobs[j];
        nsamples += b->nsamples;
        for (int k = 0; k < b->nsamples; k++) {
            double u = b->samples[2 * k] - cx, v = b->samples[2 * k + 1] - cy, r = hypot(u, v), a = atan2(u, -v);
            if (fabs(a) > half - 0.05) continue; /* the end caps */
            if (r < R) dev_in[nin++] = fabs(R - edge - r);
            else dev_out[nout++] = fabs(r - R - edge);
        }
    }
    double mi = jm_median(dev_in, (size_t)nin), mo = jm_median(dev_out, (size_t)nout), worst = 0;
    for (int k = 0; k < nin; k++) worst = fmax(worst, dev_in[k]);
    for (int k = 0; k < nout; k++) worst = fmax(worst, dev_out[k]);
    print_message("curved streak: %d blobs, %d samples, %d inside the bend, %d outside; off the edge median %.2f / %.2f px, worst %.2f px\n",
                  d.nblobs, nsamples, nin, nout, mi, mo, worst);
    assert_true(nin >= nsamples / 4 && nout >= nsamples / 4);
    assert_true(mi <= 0.5 && mo <= 0.5);
    assert_true(worst <= 2);
    jm_detection_free(&d);
    jm_image_free(&img);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_known_ellipse),
        cmocka_unit_test(test_two_merged_highlights_split),
        cmocka_unit_test(test_regions_dropped),
        cmocka_unit_test(test_split_sliver_not_fitted),
        cmocka_unit_test(test_nothing_to_detect),
        cmocka_unit_test(test_clipped_on_bright_surface),
        cmocka_unit_test(test_sharp_streak_on_map),
        cmocka_unit_test(test_checkerboard_blind_squares),
        cmocka_unit_test(test_curved_ragged_streak),
        cmocka_unit_test(test_hdr_exposure),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
