#include "synth_scene.h"

#include "io/cv.h"
#include "io/fs.h"
#include "io/json.h"
#include "pipeline/rng.h"
#include "pipeline/status.h"
#include "sfm/colmap_model.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define TABLE 1.6 /* half size of the table (m) */
#define TUBE_SAMPLES 24

void jm_synth_opts_init(jm_synth_opts *o)
{
    memset(o, 0, sizeof *o);
    o->width = 640, o->height = 480, o->frames = 30, o->focal = 500;
    o->arc_deg = 100, o->radius = 1.0, o->height_m = 0.95, o->shake = 0.01;
    o->nlights = 1;
    o->light[0][0] = -0.15, o->light[0][1] = 0.25, o->light[0][2] = 1.4;
    o->intensity[0] = 1.8;
    o->shininess = 200, o->ks = 1.0;
    o->noise = 1.0;
    o->white_patches = 3;
    o->seed = 1;
}

static double hash2(int x, int y, uint64_t seed)
{
    uint64_t h = (uint64_t)(uint32_t)x * 0x9E3779B97F4A7C15ull ^ (uint64_t)(uint32_t)y * 0xC2B2AE3D27D4EB4Full ^ seed;
    h ^= h >> 33, h *= 0xff51afd7ed558ccdull, h ^= h >> 33, h *= 0xc4ceb9fe1a85ec53ull, h ^= h >> 33;
    return (double)(h >> 11) / 9007199254740992.0;
}

/* Value noise over a lattice whose values are tabulated once per render (the same values as
 * hashing each lattice point): one table per octave, covering the table top. */
typedef struct {
    double f;     /* frequency (lattice points per metre) */
    int x0, n;    /* lattice indices x0 .. x0 + n - 1 in both axes */
    double *v;
} lattice_t;

#define NOCT 6 /* five octaves of granite and one of speckle */
typedef struct {
    lattice_t oct[NOCT];
} texture_t;

static int lattice_init(lattice_t *l, double f, uint64_t seed)
{
    l->f = f;
    l->x0 = (int)floor(-TABLE * f) - 1;
    l->n = (int)ceil(TABLE * f) - l->x0 + 3;
    l->v = malloc(sizeof(double) * (size_t)l->n * (size_t)l->n);
    if (!l->v) return jm_fail(JM_ERR_NOMEM, "synth: out of memory");
    for (int j = 0; j < l->n; j++)
        for (int i = 0; i < l->n; i++) l->v[(size_t)j * l->n + i] = hash2(l->x0 + i, l->x0 + j, seed);
    return JM_OK;
}

static int texture_init(texture_t *t, uint64_t seed)
{
    memset(t, 0, sizeof *t);
    double f = 12;
    int rc = JM_OK;
    for (int k = 0; k < 5 && !rc; k++, f *= 2.1) rc = lattice_init(&t->oct[k], f, seed + (uint64_t)k);
    if (!rc) rc = lattice_init(&t->oct[5], 40, seed + 99);
    return rc;
}

static void texture_free(texture_t *t)
{
    for (int k = 0; k < NOCT; k++) free(t->oct[k].v);
}

static double vnoise(const lattice_t *l, double x, double y)
{
    x *= l->f, y *= l->f;
    int xi = (int)floor(x), yi = (int)floor(y);
    double fx = x - xi, fy = y - yi;
    fx = fx * fx * (3 - 2 * fx), fy = fy * fy * (3 - 2 * fy);
    const double *r = l->v + (size_t)(yi - l->x0) * l->n + (xi - l->x0);
    double a = r[0], b = r[1], c = r[l->n], d = r[l->n + 1];
    return a + (b - a) * fx + (c - a) * fy + (a - b - c + d) * fx * fy;
}

/* Diffuse albedo of the table at (x, y): a granite-like multi-octave pattern, linear RGB. */
static void albedo(const jm_synth_opts *o, const texture_t *t, double x, double y, const double (*patch)[3], double rgb[3])
{
    double v = 0, amp = 0.5;
    for (int k = 0; k < 5; k++, amp *= 0.55) v += amp * vnoise(&t->oct[k], x, y);
    double w = vnoise(&t->oct[5], x, y);
    double base = 0.06 + 0.22 * v + (w > 0.8 ? 0.12 : 0);
    rgb[0] = base * 1.05, rgb[1] = base, rgb[2] = base * 0.92;
    for (int p = 0; p < o->white_patches; p++)
        if (fabs(x - patch[p][0]) < patch[p][2] && fabs(y - patch[p][1]) < patch[p][2]) rgb[0] = rgb[1] = rgb[2] = 0.85;
}

void jm_synth_pose(const jm_synth_opts *o, int i, double R[9], double t[3])
{
    jm_rng r;
    jm_rng_seed(&r, o->seed * 7919 + (uint64_t)i);
    double s = o->frames > 1 ? (double)i / (o->frames - 1) : 0.5;
    double ang = (-0.5 + s) * o->arc_deg * PI / 180 - PI / 2;
    double C[3] = {o->radius * cos(ang) + o->shake * jm_rng_normal(&r), o->radius * sin(ang) + o->shake * jm_rng_normal(&r),
                   o->height_m + 0.05 * sin(3 * s) + o->shake * jm_rng_normal(&r)};
    /* look between the table centre and the first light's highlight */
    const double *L = o->light[0];
    double k = L[2] / (L[2] + C[2]);
    double spec[2] = {L[0] + k * (C[0] - L[0]), L[1] + k * (C[1] - L[1])};
    double tg[3] = {0.75 * spec[0] + 0.01 * jm_rng_normal(&r), 0.75 * spec[1] + 0.01 * jm_rng_normal(&r), 0};
    double z[3] = {tg[0] - C[0], tg[1] - C[1], tg[2] - C[2]}, zn = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
    for (int j = 0; j < 3; j++) z[j] /= zn;
    double roll = 0.02 * jm_rng_normal(&r);
    double up[3] = {sin(roll), 0, cos(roll)};
    double x[3] = {z[1] * up[2] - z[2] * up[1], z[2] * up[0] - z[0] * up[2], z[0] * up[1] - z[1] * up[0]};
    double xn = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
    for (int j = 0; j < 3; j++) x[j] /= xn;
    double y[3] = {z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]};
    for (int j = 0; j < 3; j++) R[j] = x[j], R[3 + j] = y[j], R[6 + j] = z[j];
    for (int j = 0; j < 3; j++) t[j] = -(R[3 * j] * C[0] + R[3 * j + 1] * C[1] + R[3 * j + 2] * C[2]);
}

static int light_on(const jm_synth_opts *o, int l, int frame1)
{
    return !(o->off_from[l] && frame1 >= o->off_from[l] && frame1 <= o->off_to[l]);
}

/* 8-bit sRGB of a linear value, rounded: code k from lin >= enc_t[k] (the decoded k - 0.5);
 * enc_lut[i] is the code at lin = i / ENC_N, and a bin is narrower than one code, so one step
 * corrects it. */
#define ENC_N 65536
static double enc_t[256];
static unsigned char enc_lut[ENC_N + 1];
static void encode_init(void)
{
    for (int k = 1; k < 256; k++) {
        double v = (k - 0.5) / 255.0;
        enc_t[k] = v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
    }
    int k = 0;
    for (int i = 0; i <= ENC_N; i++) {
        while (k < 255 && (double)i / ENC_N >= enc_t[k + 1]) k++;
        enc_lut[i] = (unsigned char)k;
    }
}

static int encode(double lin)
{
    if (!(lin > 0)) return 0;
    if (lin >= 1) return 255;
    int k = enc_lut[(int)(lin * ENC_N)];
    return k < 255 && lin >= enc_t[k + 1] ? k + 1 : k;
}

/* Pixel noise: a fixed table of standard normal samples, picked by a hash of frame, pixel and
 * channel, so rows can be rendered in any order (and in parallel) with the same result. */
#define NGAUSS 65536
static double gauss[NGAUSS];
static void gauss_init(uint64_t seed)
{
    jm_rng r;
    jm_rng_seed(&r, seed);
    for (int i = 0; i < NGAUSS; i++) gauss[i] = jm_rng_normal(&r);
}

/* Frame f into img and the lights' masks (zeroed first). */
static void render_frame(const jm_synth_opts *o, const texture_t *tex, int f, const double (*patch)[3], double lobe_min, jm_image *img,
                         jm_image *mask)
{
    const int W = o->width, H = o->height;
    double R[9], t[3], C[3];
    jm_synth_pose(o, f, R, t);
    for (int j = 0; j < 3; j++) C[j] = -(R[j] * t[0] + R[3 + j] * t[1] + R[6 + j] * t[2]);
    for (int l = 0; l < o->nlights; l++) memset(mask[l].data, 0, (size_t)W * H);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            /* ray through the pixel centre, in world coordinates */
            double dc[3] = {(x + 0.5 - W / 2.0) / o->focal, (y + 0.5 - H / 2.0) / o->focal, 1}, d[3];
            for (int j = 0; j < 3; j++) d[j] = R[j] * dc[0] + R[3 + j] * dc[1] + R[6 + j] * dc[2];
            double lin[3] = {0.35, 0.37, 0.40}; /* background wall */
            if (d[2] < 0) {
                double s = -C[2] / d[2], X[3] = {C[0] + s * d[0], C[1] + s * d[1], 0};
                if (fabs(X[0]) < TABLE && fabs(X[1]) < TABLE) {
                    double a[3];
                    albedo(o, tex, X[0], X[1], patch, a);
                    double diff = 0.25, spec_total = 0;
                    double v[3] = {C[0] - X[0], C[1] - X[1], C[2] - X[2]}, vn = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                    for (int j = 0; j < 3; j++) v[j] /= vn;
                    for (int l = 0; l < o->nlights; l++) {
                        if (!light_on(o, l, f + 1)) continue;
                        if (o->ellipsoid[l][0] > 0) {
                            /* the model itself: specular where the mirrored ray meets the ellipsoid */
                            double cy = cos(o->yaw[l]), sy = sin(o->yaw[l]);
                            double pw[3] = {X[0] - o->light[l][0], X[1] - o->light[l][1], X[2] - o->light[l][2]}, rw[3] = {-v[0], -v[1], v[2]};
                            double p2[3] = {(cy * pw[0] + sy * pw[1]) / o->ellipsoid[l][0], (-sy * pw[0] + cy * pw[1]) / o->ellipsoid[l][1],
                                            pw[2] / o->ellipsoid[l][2]};
                            double r2[3] = {(cy * rw[0] + sy * rw[1]) / o->ellipsoid[l][0], (-sy * rw[0] + cy * rw[1]) / o->ellipsoid[l][1],
                                            rw[2] / o->ellipsoid[l][2]};
                            double qa = r2[0] * r2[0] + r2[1] * r2[1] + r2[2] * r2[2], qb = p2[0] * r2[0] + p2[1] * r2[1] + p2[2] * r2[2];
                            double qc = p2[0] * p2[0] + p2[1] * p2[1] + p2[2] * p2[2] - 1, disc = qb * qb - qa * qc;
                            double Lv[3] = {-pw[0], -pw[1], -pw[2]}, d2 = Lv[0] * Lv[0] + Lv[1] * Lv[1] + Lv[2] * Lv[2];
                            diff += 0.35 * o->intensity[l] / d2 * Lv[2] / sqrt(d2);
                            if (disc >= 0 && -qb + sqrt(disc) > 0) {
                                spec_total += o->ks * 1.5;
                                mask[l].data[(size_t)y * W + x] = 255;
                            } else if (qb < 0) {
                                /* a glow below the specular level around it, as real highlights have:
                                 * by how far the ray misses (closest approach in the unit-sphere frame) */
                                double miss = sqrt(fmax(0, qc + 1 - qb * qb / qa)) - 1;
                                spec_total += o->ks * 0.48 * exp(-miss / 1.0);
                            }
                            continue;
                        }
                        /* a point light, or a tube as TUBE_SAMPLES points along its length */
                        int ns = o->length[l] > 0 ? TUBE_SAMPLES : 1;
                        double spec = 0, ax = cos(o->yaw[l]), ay = sin(o->yaw[l]);
                        for (int k = 0; k < ns; k++) {
                            double off = ns > 1 ? o->length[l] * ((k + 0.5) / ns - 0.5) : 0;
                            double Lv[3] = {o->light[l][0] + off * ax - X[0], o->light[l][1] + off * ay - X[1], o->light[l][2] - X[2]};
                            double d2 = Lv[0] * Lv[0] + Lv[1] * Lv[1] + Lv[2] * Lv[2], ln = sqrt(d2);
                            for (int j = 0; j < 3; j++) Lv[j] /= ln;
                            double E = o->intensity[l] / d2 / ns;
                            diff += 0.35 * E * Lv[2];
                            double h[3] = {Lv[0] + v[0], Lv[1] + v[1], Lv[2] + v[2]}, hn = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
                            double c = h[2] / hn;
                            spec += c > lobe_min ? o->ks * E * pow(c, o->shininess) : 0;
                        }
                        spec_total += spec;
                        if (spec >= 0.5) mask[l].data[(size_t)y * W + x] = 255;
                    }
                    for (int j = 0; j < 3; j++) lin[j] = a[j] * diff + spec_total;
                }
            }
            unsigned char *px = img->data + (size_t)y * img->stride + 3 * (size_t)x;
            for (int j = 0; j < 3; j++) {
                int gi = (int)(hash2(x + W * j, y + H * f, o->seed + 11) * NGAUSS); /* hash2 is in [0, 1) */
                double v8 = encode(lin[2 - j]) + o->noise * gauss[gi];
                px[j] = (unsigned char)(v8 < 0 ? 0 : v8 > 255 ? 255 : v8 + 0.5);
            }
        }
    /* motion blur: a horizontal box of blur_px pixels over the frame (the masks stay sharp) */
    int b = (int)o->blur_px;
    if (b > 1 && f + 1 >= o->blur_from && f + 1 <= o->blur_to) {
        unsigned char *row = malloc(3 * (size_t)W);
        for (int y = 0; y < H && row; y++) {
            unsigned char *r = img->data + (size_t)y * img->stride;
            memcpy(row, r, 3 * (size_t)W);
            for (int x = 0; x < W; x++)
                for (int j = 0; j < 3; j++) {
                    int sum = 0, n = 0;
                    for (int k = x - b / 2; k < x - b / 2 + b; k++)
                        if (k >= 0 && k < W) sum += row[3 * k + j], n++;
                    r[3 * x + j] = (unsigned char)((sum + n / 2) / n);
                }
        }
        free(row);
    }
}

int jm_synth_render(const jm_synth_opts *o, const char *dir)
{
    char p[4096];
    int rc;
    snprintf(p, sizeof p, "%s/images", dir);
    if ((rc = jm_mkdir_p(p))) return rc;
    snprintf(p, sizeof p, "%s/gt", dir);
    if ((rc = jm_mkdir_p(p))) return rc;
    const int W = o->width, H = o->height;
    double patch[8][3];
    jm_rng pr;
    jm_rng_seed(&pr, o->seed + 5);
    for (int k = 0; k < o->white_patches && k < 8; k++) {
        double a = 2 * PI * jm_rng_uniform(&pr), rad = 0.35 + 0.3 * jm_rng_uniform(&pr);
        patch[k][0] = rad * cos(a), patch[k][1] = rad * sin(a), patch[k][2] = 0.03 + 0.02 * jm_rng_uniform(&pr);
    }
    encode_init();
    gauss_init(o->seed + 11);
    texture_t tex;
    if ((rc = texture_init(&tex, o->seed))) {
        texture_free(&tex);
        return rc;
    }
    /* Blinn-Phong lobes below 1e-9 of their peak are not evaluated */
    const double lobe_min = exp(log(1e-9) / (o->shininess > 1 ? o->shininess : 1));
    /* frames in parallel, each thread with its own buffers; every file depends on its frame only */
    char err[1024] = "";
#pragma omp parallel
    {
        jm_image img = {0}, mask[JM_SYNTH_MAX_LIGHTS] = {{0}};
        int trc = jm_image_alloc(&img, W, H, 3);
        for (int l = 0; l < o->nlights && !trc; l++) trc = jm_image_alloc(&mask[l], W, H, 1);
#pragma omp for schedule(dynamic, 1)
        for (int f = 0; f < o->frames; f++) {
            char fp[4200];
            int frc = trc;
            if (!frc) {
                render_frame(o, &tex, f, (const double(*)[3])patch, lobe_min, &img, mask);
                snprintf(fp, sizeof fp, "%s/images/frame_%04d.png", dir, f + 1);
                frc = jm_image_write(fp, &img);
            }
            for (int l = 0; l < o->nlights && !frc; l++) {
                snprintf(fp, sizeof fp, "%s/gt/mask_L%d_%04d.png", dir, l, f + 1);
                frc = jm_image_write(fp, &mask[l]);
            }
            if (frc)
#pragma omp critical
            {
                if (!rc) rc = frc, snprintf(err, sizeof err, "%s", jm_last_error());
            }
        }
        jm_image_free(&img);
        for (int l = 0; l < o->nlights; l++) jm_image_free(&mask[l]);
    }
    texture_free(&tex);
    if (rc) return jm_fail(rc, "%s", err);
    jm_colmap_model gt = {0};
    gt.ncameras = 1;
    gt.cameras = calloc(1, sizeof(jm_camera));
    gt.cameras[0] = (jm_camera){1, 1, W, H, 4, {o->focal, o->focal, W / 2.0, H / 2.0}};
    gt.nimages = (size_t)o->frames;
    gt.images = calloc((size_t)o->frames, sizeof(jm_colmap_image));
    json_t *scene = json_object(), *jframes = json_array(), *jlights = json_array();
    for (int f = 0; f < o->frames; f++) {
        double R[9], t[3], C[3];
        jm_synth_pose(o, f, R, t);
        for (int j = 0; j < 3; j++) C[j] = -(R[j] * t[0] + R[3 + j] * t[1] + R[6 + j] * t[2]);
        char name[64];
        snprintf(name, sizeof name, "frame_%04d.png", f + 1);
        jm_colmap_image *im = &gt.images[f];
        im->id = (unsigned)f + 1, im->camera_id = 1, im->name = strdup(name);
        jm_R_to_quat(R, im->q);
        memcpy(im->t, t, sizeof im->t);
        json_t *jf = json_object(), *Rj = json_array(), *on = json_array();
        for (int r = 0; r < 3; r++) json_array_append_new(Rj, jm_json_darray(R + 3 * r, 3));
        for (int l = 0; l < o->nlights; l++) json_array_append_new(on, json_boolean(light_on(o, l, f + 1)));
        json_object_set_new(jf, "name", json_string(name));
        json_object_set_new(jf, "R_w2c", Rj);
        json_object_set_new(jf, "t", jm_json_darray(t, 3));
        json_object_set_new(jf, "C", jm_json_darray(C, 3));
        json_object_set_new(jf, "lights_on", on);
        json_array_append_new(jframes, jf);
    }
    /* points on the table for the plane stage of imported models */
    gt.npoints = 2000;
    gt.points = calloc(gt.npoints, sizeof(jm_colmap_point));
    for (size_t k = 0; k < gt.npoints; k++) {
        gt.points[k].id = (long long)k + 1;
        gt.points[k].xyz[0] = (2 * jm_rng_uniform(&pr) - 1) * 0.8, gt.points[k].xyz[1] = (2 * jm_rng_uniform(&pr) - 1) * 0.8;
    }
    if (!rc) {
        snprintf(p, sizeof p, "%s/gt", dir);
        rc = jm_colmap_write_text(p, &gt);
    }
    for (int l = 0; l < o->nlights; l++) {
        json_t *jl = json_object();
        json_object_set_new(jl, "kind", json_string(o->ellipsoid[l][0] > 0 ? "quadric" : o->length[l] > 0 ? "tube" : "point"));
        if (o->ellipsoid[l][0] > 0) {
            json_object_set_new(jl, "axes", jm_json_darray(o->ellipsoid[l], 3));
            json_object_set_new(jl, "rotation_z", json_real(o->yaw[l]));
        }
        if (o->length[l] > 0) {
            double size[2] = {o->length[l], 0};
            json_object_set_new(jl, "size", jm_json_darray(size, 2));
            json_object_set_new(jl, "rotation_z", json_real(o->yaw[l]));
        }
        json_object_set_new(jl, "position", jm_json_darray(o->light[l], 3));
        json_array_append_new(jlights, jl);
    }
    double K[3][3] = {{o->focal, 0, W / 2.0}, {0, o->focal, H / 2.0}, {0, 0, 1}}, pl[4] = {0, 0, 1, 0};
    json_t *Kj = json_array();
    for (int r = 0; r < 3; r++) json_array_append_new(Kj, jm_json_darray(K[r], 3));
    json_object_set_new(scene, "scene", json_string("synthetic"));
    json_object_set_new(scene, "width", json_integer(W));
    json_object_set_new(scene, "height", json_integer(H));
    json_object_set_new(scene, "K", Kj);
    json_object_set_new(scene, "plane", jm_json_darray(pl, 4));
    json_object_set_new(scene, "shininess", json_real(o->shininess));
    json_object_set_new(scene, "lights", jlights);
    json_object_set_new(scene, "frames", jframes);
    if (!rc) {
        snprintf(p, sizeof p, "%s/gt/scene.json", dir);
        rc = jm_json_save(scene, p);
    }
    json_decref(scene);
    jm_colmap_free(&gt);
    return rc;
}
