#include "synth_scene.h"

#include "io/fs.h"
#include "io/png.h"
#include "io/json.h"
#include "io/srgb.h"
#include "synth_hdr.h"
#include "core/rng.h"
#include "core/status.h"
#include "sfm/colmap_model.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define PI 3.14159265358979323846
#define TABLE 1.6 /* half size of the table (m) */
/* Point samples along a tube: 24 at shininess 1500, more for sharper lobes (they narrow as
 * 1/sqrt(shininess)), so that a sharp tube's highlight is a streak, not a string of beads. */
#define TUBE_SAMPLES 24
#define TUBE_SAMPLES_MAX 160
#define PANEL_BEAD 0.02 /* m: a panel's highlight is where the mirrored ray passes within this of it */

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
    o->white_patches = 3, o->contrast = 1;
    o->occluder_side = 0.05, o->white_sheet_half = 0.05;
    o->seed = 1;
}

static uint64_t hash64(int x, int y, uint64_t seed)
{
    uint64_t h = (uint64_t)(uint32_t)x * 0x9E3779B97F4A7C15ull ^ (uint64_t)(uint32_t)y * 0xC2B2AE3D27D4EB4Full ^ seed;
    h ^= h >> 33, h *= 0xff51afd7ed558ccdull, h ^= h >> 33, h *= 0xc4ceb9fe1a85ec53ull, h ^= h >> 33;
    return h;
}

static double hash2(int x, int y, uint64_t seed)
{
    return (double)(hash64(x, y, seed) >> 11) / 9007199254740992.0;
}

/* The table top's grey level: five octaves of value noise (smoothstep-interpolated lattices of
 * hashed values, "granite") plus a speckle octave, tabulated once per render every TEX_STEP over
 * the whole table; pixels sample the table bilinearly. Each lattice is interpolated separably, so a
 * texel costs two loads and a multiply-add per octave. */
#define TEX_N 1601 /* texels per side: TEX_STEP = 2 mm */
#define TEX_STEP (2 * TABLE / (TEX_N - 1))
#define NOCT 6     /* five octaves of granite and one of speckle */

typedef struct {
    uint16_t *v; /* TEX_N x TEX_N grey levels in 1/65535 (a small table caches well), row y, column x,
                    texel (i, j) at (-TABLE + i TEX_STEP, -TABLE + j TEX_STEP) */
} texture_t;

/* One lattice axis: for every texel coordinate, its cell and smoothstep weight. */
typedef struct {
    int x0, n; /* lattice indices x0 .. x0 + n - 1 */
    int *cell;
    double *w;
} axis_t;

static int axis_init(axis_t *a, double f)
{
    a->x0 = (int)floor(-TABLE * f) - 1;
    a->n = (int)ceil(TABLE * f) - a->x0 + 3;
    a->cell = malloc(sizeof(int) * TEX_N);
    a->w = malloc(sizeof(double) * TEX_N);
    if (!a->cell || !a->w) return jm_fail(JM_ERR_NOMEM, "synth: out of memory");
    for (int i = 0; i < TEX_N; i++) {
        double u = (-TABLE + i * TEX_STEP) * f;
        int c = (int)floor(u);
        double t = u - c;
        a->cell[i] = c - a->x0, a->w[i] = t * t * (3 - 2 * t);
    }
    return JM_OK;
}

static int texture_init(texture_t *t, uint64_t seed)
{
    axis_t ax[NOCT] = {{0}};
    double *lat[NOCT] = {0};
    double freq[NOCT], amp[NOCT];
    int rc = JM_OK;
    t->v = malloc(sizeof(uint16_t) * TEX_N * TEX_N);
    if (!t->v) rc = jm_fail(JM_ERR_NOMEM, "synth: out of memory");
    for (int k = 0; k < NOCT; k++) freq[k] = k < 5 ? 12 * pow(2.1, k) : 40, amp[k] = 0.5 * pow(0.55, k);
    for (int k = 0; k < NOCT && !rc; k++) {
        uint64_t s = k < 5 ? seed + (uint64_t)k : seed + 99;
        if ((rc = axis_init(&ax[k], freq[k]))) break;
        int n = ax[k].n;
        if (!(lat[k] = malloc(sizeof(double) * (size_t)n * n))) {
            rc = jm_fail(JM_ERR_NOMEM, "synth: out of memory");
            break;
        }
        for (int j = 0; j < n; j++)
            for (int i = 0; i < n; i++) lat[k][(size_t)j * n + i] = hash2(ax[k].x0 + i, ax[k].x0 + j, s);
    }
    int nmax = 0;
    for (int k = 0; k < NOCT && !rc; k++) nmax = ax[k].n > nmax ? ax[k].n : nmax;
    if (!rc) {
#pragma omp parallel
        {
            double *col = malloc(sizeof(double) * (size_t)nmax), *row = malloc(sizeof(double) * TEX_N);
#pragma omp for schedule(static)
            for (int j = 0; j < TEX_N; j++) {
                if (!col || !row) continue;
                for (int i = 0; i < TEX_N; i++) row[i] = 0;
                for (int k = 0; k < NOCT; k++) {
                    /* the lattice rows around texel row j, blended: then one lerp per texel */
                    const axis_t *a = &ax[k];
                    const double *r0 = lat[k] + (size_t)a->cell[j] * a->n, *r1 = r0 + a->n, fy = a->w[j];
                    for (int c = 0; c < a->n; c++) col[c] = r0[c] + (r1[c] - r0[c]) * fy;
                    if (k < 5)
                        for (int i = 0; i < TEX_N; i++) {
                            const double *p = col + a->cell[i];
                            row[i] += amp[k] * (p[0] + (p[1] - p[0]) * a->w[i]);
                        }
                    else
                        for (int i = 0; i < TEX_N; i++) {
                            const double *p = col + a->cell[i];
                            row[i] = 0.06 + 0.22 * row[i] + (p[0] + (p[1] - p[0]) * a->w[i] > 0.8 ? 0.12 : 0);
                        }
                }
                for (int i = 0; i < TEX_N; i++) t->v[(size_t)j * TEX_N + i] = (uint16_t)(65535 * fmin(1, row[i]) + 0.5);
            }
            if (!col || !row)
#pragma omp critical
                rc = jm_fail(JM_ERR_NOMEM, "synth: out of memory");
            free(col), free(row);
        }
    }
    for (int k = 0; k < NOCT; k++) free(ax[k].cell), free(ax[k].w), free(lat[k]);
    return rc;
}

static void texture_free(texture_t *t)
{
    free(t->v);
}

/* The granite's grey level at (x, y), bilinear in the table. */
static double granite(const texture_t *t, double x, double y)
{
    const double inv = 1 / TEX_STEP;
    double u = (x + TABLE) * inv, v = (y + TABLE) * inv;
    int i = (int)u, j = (int)v;
    i = i < 0 ? 0 : i > TEX_N - 2 ? TEX_N - 2 : i, j = j < 0 ? 0 : j > TEX_N - 2 ? TEX_N - 2 : j;
    double fx = u - i, fy = v - j;
    const uint16_t *r = t->v + (size_t)j * TEX_N + i;
    double top = r[0] + ((double)r[1] - r[0]) * fx, bot = r[TEX_N] + ((double)r[TEX_N + 1] - r[TEX_N]) * fx;
    return (top + (bot - top) * fy) * (1 / 65535.0);
}

#define BRICK_W 0.14
#define BRICK_H 0.07
#define GROUT 0.008

/* Brick tile: running bond (every other row shifted by half a brick), grout lines, each brick a
 * faint tint of its own and the granite's fine grain at a tenth of its contrast. */
static double brick(const texture_t *t, double x, double y)
{
    double fy = y / BRICK_H, row = floor(fy);
    double fx = x / BRICK_W + 0.5 * fmod(fabs(row), 2), col = floor(fx);
    double u = (fx - col) * BRICK_W, v = (fy - row) * BRICK_H;
    if (u < GROUT || v < GROUT) return 0.42;
    return 0.20 + 0.02 * hash2((int)col, (int)row, 77) + 0.1 * (granite(t, x, y) - 0.2);
}

/* A box standing on the table: centre (x, y), half sizes, height. */
typedef struct {
    double c[2], half[2], h;
    int white; /* painted white (--white-boxes): its lit top is as bright and sharp-edged as a sharp highlight */
} box_t;

/* What stands or lies on the table: flat white squares (centre x, y and half size) and boxes. */
typedef struct {
    int npatch, nbox;
    double patch[9][3];
    box_t box[9];
} clutter_t;

/* Diffuse albedo of the table at (x, y), linear RGB: granite or brick, or a white patch. */
static void albedo(const jm_synth_opts *o, const texture_t *t, double x, double y, const clutter_t *cl, double rgb[3])
{
    for (int p = 0; p < cl->npatch; p++)
        if (fabs(x - cl->patch[p][0]) < cl->patch[p][2] && fabs(y - cl->patch[p][1]) < cl->patch[p][2]) {
            rgb[0] = rgb[1] = rgb[2] = 0.85;
            return;
        }
    double base = o->bricks ? brick(t, x, y) : o->contrast < 1 ? 0.06 + o->contrast * (granite(t, x, y) - 0.2) : granite(t, x, y);
    rgb[0] = base * 1.05, rgb[1] = base, rgb[2] = base * 0.92;
}

/* The nearest box the ray C + s d meets at s < *s_max: its linear colour (cardboard printed with
 * the granite at twice its contrast, each face shaded by its orientation); *s_max becomes the
 * hit. 0 if none. */
static int box_hit(const box_t *b, int n, const texture_t *t, const double C[3], const double d[3], double *s_max, double rgb[3])
{
    int hit = 0;
    for (int k = 0; k < n; k++) {
        double lo[3] = {b[k].c[0] - b[k].half[0], b[k].c[1] - b[k].half[1], 0}, hi[3] = {b[k].c[0] + b[k].half[0], b[k].c[1] + b[k].half[1], b[k].h};
        double s0 = 0, s1 = *s_max;
        int axis = -1;
        for (int j = 0; j < 3 && s0 <= s1; j++) {
            if (fabs(d[j]) < 1e-12) {
                if (C[j] < lo[j] || C[j] > hi[j]) s0 = s1 + 1;
                continue;
            }
            double a = (lo[j] - C[j]) / d[j], c = (hi[j] - C[j]) / d[j];
            if (a > c) { double tmp = a; a = c; c = tmp; }
            if (a > s0) s0 = a, axis = j;
            if (c < s1) s1 = c;
        }
        if (s0 > s1 || axis < 0 || s0 <= 0) continue;
        double X[3] = {C[0] + s0 * d[0], C[1] + s0 * d[1], C[2] + s0 * d[2]};
        double g = axis == 2 ? granite(t, X[0], X[1]) : axis == 0 ? granite(t, X[1], X[2] + 1.1) : granite(t, X[0], X[2] - 1.1);
        double shade = axis == 2 ? 1.0 : axis == 0 ? 0.72 : 0.55, base = (0.1 + 2 * g) * shade;
        rgb[0] = 0.9 * base, rgb[1] = 0.72 * base, rgb[2] = 0.5 * base;
        if (b[k].white) rgb[0] = rgb[1] = rgb[2] = 0.95 * shade;
        *s_max = s0, hit = 1;
    }
    return hit;
}

/* The centre of frame f's camera (0-based). */
static void camera_centre(const jm_synth_opts *o, int f, double C[3])
{
    double R[9], t[3];
    jm_synth_pose(o, f, R, t);
    for (int j = 0; j < 3; j++) C[j] = -(R[j] * t[0] + R[3 + j] * t[1] + R[6 + j] * t[2]);
}

/* Where point light l's highlight lies on the table seen from frame f (0-based): the mirror point. */
static void highlight_point(const jm_synth_opts *o, int l, int f, double P[2])
{
    double C[3];
    camera_centre(o, f, C);
    const double *L = o->light[l];
    double k = L[2] / (L[2] + C[2]);
    P[0] = L[0] + k * (C[0] - L[0]), P[1] = L[1] + k * (C[1] - L[1]);
}

/* The occluder (a box just in front of light 0's highlight, on the camera's side and shifted
 * sideways so that its edge runs through the highlight) and the white sheet (lying where the
 * switched-off light's highlight would be in the middle of its off range). */
static void place_props(const jm_synth_opts *o, clutter_t *cl)
{
    if (o->occluder > 0 && o->occluder <= o->frames) {
        double C[3], P[2];
        camera_centre(o, o->occluder - 1, C);
        highlight_point(o, 0, o->occluder - 1, P);
        double u[2] = {C[0] - P[0], C[1] - P[1]}, un = hypot(u[0], u[1]);
        u[0] /= un, u[1] /= un;
        const double along = 0.06, side = o->occluder_side;
        cl->box[cl->nbox++] = (box_t){{P[0] + along * u[0] - side * u[1], P[1] + along * u[1] + side * u[0]}, {0.06, 0.035}, 0.14, 0};
    }
    int l = o->white_sheet - 1;
    if (l >= 0 && l < o->nlights && o->off_from[l] > 0) {
        double P[2];
        highlight_point(o, l, (o->off_from[l] + o->off_to[l]) / 2 - 1, P);
        cl->patch[cl->npatch][0] = P[0], cl->patch[cl->npatch][1] = P[1], cl->patch[cl->npatch][2] = o->white_sheet_half;
        cl->npatch++;
    }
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

double jm_synth_exposure(const jm_synth_opts *o, int f)
{
    return 1 + o->exposure_drift * (o->frames > 1 ? 2.0 * f / (o->frames - 1) - 1 : 0);
}

static int light_on(const jm_synth_opts *o, int l, int frame1)
{
    return !(o->off_from[l] && frame1 >= o->off_from[l] && frame1 <= o->off_to[l]);
}

/* 8-bit sRGB of a linear value, from a table of the codes of 0, 1 / ENC_N, ..., 1 (exactly
 * rounded there; a value within half a table step of a code boundary may come out one code off,
 * which the pixel noise swamps). */
#define ENC_N 16384
static unsigned char enc_lut[ENC_N + 1];
static void encode_init(void)
{
    for (int i = 0; i <= ENC_N; i++) enc_lut[i] = (unsigned char)(jm_linear_to_srgb((double)i / ENC_N) + 0.5);
}

static int encode(double lin)
{
    lin = lin > 0 ? lin : 0;
    lin = lin < 1 ? lin : 1;
    return enc_lut[(int)(lin * ENC_N + 0.5)];
}

/* Pixel noise: a fixed table of standard normal samples, picked by a hash of frame, pixel and
 * channel, so rows can be rendered in any order (and in parallel) with the same result. */
#define NGAUSS 4096
static int gauss[NGAUSS]; /* noise in whole codes: round(code + noise) = code + round(noise) */
static void gauss_init(uint64_t seed, double sigma)
{
    jm_rng r;
    jm_rng_seed(&r, seed);
    for (int i = 0; i < NGAUSS; i++) gauss[i] = (int)floor(sigma * jm_rng_normal(&r) + 0.5);
}

/* The Blinn-Phong lobe (n.h)^shininess as a function of c2 = (n.h)^2, tabulated where it is at
 * least 1e-9 of its peak (c2 >= min; below, it is not evaluated). Linear interpolation between
 * LOBE_N + 1 values is within 1e-5 of it, relative, for any shininess. */
#define LOBE_N 8192
typedef struct {
    double min, scale, v[LOBE_N + 2];
} lobe_t;

static void lobe_init(lobe_t *l, double shininess)
{
    l->min = exp(2 * log(1e-9) / (shininess > 1 ? shininess : 1));
    l->scale = LOBE_N / (1 - l->min);
    for (int i = 0; i <= LOBE_N; i++) l->v[i] = pow(l->min + i / l->scale, shininess / 2);
    l->v[LOBE_N + 1] = l->v[LOBE_N];
}

static double lobe_eval(const lobe_t *l, double c2)
{
    double u = (c2 - l->min) * l->scale;
    int i = (int)u;
    if (i >= LOBE_N) return l->v[LOBE_N];
    return l->v[i] + (l->v[i + 1] - l->v[i]) * (u - i);
}

static int tube_samples(double shininess)
{
    if (shininess <= 1500) return TUBE_SAMPLES;
    return (int)fmin(TUBE_SAMPLES_MAX, ceil(TUBE_SAMPLES * 2 * sqrt(shininess / 1500)));
}

/* A light as frame f sees it: its points (one, or tube_samples along a tube) and the intensity
 * of each; its yaw for an ellipsoid. */
typedef struct {
    int on, ns;
    double p[TUBE_SAMPLES_MAX][3], e, cy, sy, inv_axes[3];
} light_t;

/* Frame f into img and the lights' masks (zeroed first), and its radiance into lin_out (W x H
 * pixels of R, G, B) unless NULL. */
static void render_frame(const jm_synth_opts *o, const texture_t *tex, int f, const clutter_t *cl,
                         const lobe_t *lobe, jm_image *img, jm_image *mask, double *lin_out)
{
    const int W = o->width, H = o->height;
    double R[9], t[3], C[3];
    jm_synth_pose(o, f, R, t);
    for (int j = 0; j < 3; j++) C[j] = -(R[j] * t[0] + R[3 + j] * t[1] + R[6 + j] * t[2]);
    /* the ray through the centre of pixel (x, y) is d0 + x dx + y dy, in world coordinates */
    double d0[3], dx[3], dy[3];
    for (int j = 0; j < 3; j++) {
        dx[j] = R[j] / o->focal, dy[j] = R[3 + j] / o->focal;
        d0[j] = (0.5 - W / 2.0) * dx[j] + (0.5 - H / 2.0) * dy[j] + R[6 + j];
    }
    const double exposure = jm_synth_exposure(o, f);
    light_t lt[JM_SYNTH_MAX_LIGHTS];
    for (int l = 0; l < o->nlights; l++) {
        light_t *q = &lt[l];
        q->on = light_on(o, l, f + 1), q->ns = o->length[l] > 0 && !(o->breadth[l] > 0) ? tube_samples(o->shininess) : 1;
        q->cy = cos(o->yaw[l]), q->sy = sin(o->yaw[l]), q->e = o->intensity[l] / q->ns;
        for (int j = 0; j < 3; j++) q->inv_axes[j] = o->ellipsoid[l][j] > 0 ? 1 / o->ellipsoid[l][j] : 0;
        for (int k = 0; k < q->ns; k++) {
            double off = q->ns > 1 ? o->length[l] * ((k + 0.5) / q->ns - 0.5) : 0;
            const double u = o->frames > 1 ? (double)f / (o->frames - 1) - 0.5 : 0; /* the sway's share at this frame */
            q->p[k][0] = o->light[l][0] + off * q->cy + u * o->sway[l][0], q->p[k][1] = o->light[l][1] + off * q->sy + u * o->sway[l][1];
            q->p[k][2] = o->light[l][2] + u * o->sway[l][2];
        }
        memset(mask[l].data, 0, (size_t)W * H);
    }
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            double d[3];
            for (int j = 0; j < 3; j++) d[j] = d0[j] + x * dx[j] + y * dy[j];
            double lin[3] = {0.35, 0.37, 0.40}; /* background wall */
            double s = d[2] < 0 ? -C[2] / d[2] : 1e9;
            int on_box = cl->nbox && box_hit(cl->box, cl->nbox, tex, C, d, &s, lin);
            if (!on_box && d[2] < 0) {
                double X[3] = {C[0] + s * d[0], C[1] + s * d[1], 0};
                if (fabs(X[0]) < TABLE && fabs(X[1]) < TABLE) {
                    double a[3];
                    albedo(o, tex, X[0], X[1], cl, a);
                    double diff = 0.25, spec_total = 0;
                    /* towards the camera: X - C is along d */
                    double idn = -1 / sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), v[3] = {d[0] * idn, d[1] * idn, d[2] * idn};
                    for (int l = 0; l < o->nlights; l++) {
                        const light_t *q = &lt[l];
                        if (!q->on) continue;
                        if (o->ellipsoid[l][0] > 0) {
                            /* the model itself: specular where the mirrored ray meets the ellipsoid */
                            double cy = q->cy, sy = q->sy;
                            const double *ia = q->inv_axes;
                            double pw[3] = {X[0] - o->light[l][0], X[1] - o->light[l][1], X[2] - o->light[l][2]}, rw[3] = {-v[0], -v[1], v[2]};
                            double p2[3] = {(cy * pw[0] + sy * pw[1]) * ia[0], (-sy * pw[0] + cy * pw[1]) * ia[1], pw[2] * ia[2]};
                            double r2[3] = {(cy * rw[0] + sy * rw[1]) * ia[0], (-sy * rw[0] + cy * rw[1]) * ia[1], rw[2] * ia[2]};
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
                        if (o->breadth[l] > 0) {
                            /* a panel, as a mirror sees it: specular where the mirrored ray meets its
                             * plane within PANEL_BEAD of the rectangle, a glow falling off beyond */
                            double rw[3] = {-v[0], -v[1], v[2]}, Lv[3] = {o->light[l][0] - X[0], o->light[l][1] - X[1], o->light[l][2]};
                            double d2 = Lv[0] * Lv[0] + Lv[1] * Lv[1] + Lv[2] * Lv[2];
                            diff += 0.35 * o->intensity[l] / d2 * Lv[2] / sqrt(d2);
                            if (rw[2] > 0) {
                                double s = o->light[l][2] / rw[2], px = X[0] + s * rw[0] - o->light[l][0], py = X[1] + s * rw[1] - o->light[l][1];
                                double pu = q->cy * px + q->sy * py, pv = -q->sy * px + q->cy * py;
                                double du = fmax(0, fabs(pu) - 0.5 * o->length[l]), dv = fmax(0, fabs(pv) - 0.5 * o->breadth[l]), dist = hypot(du, dv);
                                if (dist <= PANEL_BEAD) spec_total += o->ks * 1.5, mask[l].data[(size_t)y * W + x] = 255;
                                else spec_total += o->ks * 0.48 * exp(-(dist - PANEL_BEAD) / 0.03);
                            }
                            continue;
                        }
                        /* Blinn-Phong from each of the light's points: (n.h)^shininess, h the half vector */
                        double spec = 0;
                        for (int k = 0; k < q->ns; k++) {
                            double Lv[3] = {q->p[k][0] - X[0], q->p[k][1] - X[1], q->p[k][2]};
                            double il = 1 / sqrt(Lv[0] * Lv[0] + Lv[1] * Lv[1] + Lv[2] * Lv[2]), E = q->e * il * il;
                            diff += 0.35 * E * Lv[2] * il;
                            double h[3] = {Lv[0] * il + v[0], Lv[1] * il + v[1], Lv[2] * il + v[2]};
                            double hz2 = h[2] * h[2], hh = h[0] * h[0] + h[1] * h[1] + hz2;
                            if (hz2 > lobe->min * hh) spec += o->ks * E * lobe_eval(lobe, hz2 / hh);
                        }
                        spec_total += spec;
                        if (spec >= 0.5) mask[l].data[(size_t)y * W + x] = 255;
                    }
                    for (int j = 0; j < 3; j++) lin[j] = a[j] * diff + spec_total;
                }
            }
            unsigned char *px = img->data + (size_t)y * img->stride + 3 * (size_t)x;
            uint64_t hn = hash64(x, y + H * f, o->seed + 11); /* three picks of the noise table */
            for (int j = 0; j < 3; j++) {
                const int noise = gauss[(hn >> (16 * j)) & (NGAUSS - 1)], v8 = encode(exposure * lin[2 - j]) + noise;
                px[j] = (unsigned char)(v8 < 0 ? 0 : v8 > 255 ? 255 : v8);
                if (lin_out) { /* the pixel's B, G, R as R, G, B */
                    const double v = exposure * lin[2 - j], c = (v > 0.0031308 ? 1.055 * pow(v, 1 / 2.4) - 0.055 : 12.92 * (v > 0 ? v : 0)) + noise / 255.0;
                    lin_out[3 * ((size_t)y * W + x) + 2 - j] = c <= 0.04045 ? (c > 0 ? c : 0) / 12.92 : pow((c + 0.055) / 1.055, 2.4);
                }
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

/* Fixtures need no temp file or fsync; frames are stored uncompressed (the fastest PNG, 0.9 MB
 * at 640x480), masks compressed (mostly zeros). */
static int write_png(const char *path, const jm_image *img, int level)
{
    FILE *f = fopen(path, "wb");
    if (!f) return jm_fail(JM_ERR_IO, "%s: cannot create: %s", path, strerror(errno));
    int rc = jm_png_write(f, path, img, level);
    if (fclose(f) && !rc) rc = jm_fail(JM_ERR_IO, "%s: cannot write: %s", path, strerror(errno));
    return rc;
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
    clutter_t cl = {0};
    jm_rng pr;
    jm_rng_seed(&pr, o->seed + 5);
    for (int k = 0; k < o->white_patches && k < 8; k++, cl.npatch++) {
        double a = 2 * PI * jm_rng_uniform(&pr), rad = 0.35 + 0.3 * jm_rng_uniform(&pr);
        cl.patch[k][0] = rad * cos(a), cl.patch[k][1] = rad * sin(a), cl.patch[k][2] = 0.03 + 0.02 * jm_rng_uniform(&pr);
    }
    /* boxes on a ring around the table centre, clear of the highlights' middle */
    for (int k = 0; k < o->boxes && k < 8; k++, cl.nbox++) {
        double a = 2 * PI * (k + 0.3 * jm_rng_uniform(&pr)) / o->boxes, rad = 0.3 + 0.15 * jm_rng_uniform(&pr);
        cl.box[k] = (box_t){{rad * cos(a), rad * sin(a)}, {0.03 + 0.03 * jm_rng_uniform(&pr), 0.03 + 0.03 * jm_rng_uniform(&pr)},
                            0.05 + 0.07 * jm_rng_uniform(&pr), o->white_boxes};
    }
    place_props(o, &cl);
    encode_init();
    gauss_init(o->seed + 11, o->noise);
    texture_t tex;
    if ((rc = texture_init(&tex, o->seed))) {
        texture_free(&tex);
        return rc;
    }
    lobe_t *lobe = malloc(sizeof *lobe);
    if (!lobe) {
        texture_free(&tex);
        return jm_fail(JM_ERR_NOMEM, "synth: out of memory");
    }
    lobe_init(lobe, o->shininess);
    snprintf(p, sizeof p, "%s/hdr.yuv", dir);
    const int hdr_fd = o->hdr ? open(p, O_WRONLY | O_CREAT | O_TRUNC, 0644) : -1;
    if (o->hdr && hdr_fd < 0) rc = jm_fail(JM_ERR_IO, "%s: cannot create", p);
    /* frames in parallel, each thread with its own buffers; every file depends on its frame only */
    char err[1024] = "";
    if (rc) snprintf(err, sizeof err, "%s", jm_last_error());
    const int rc0 = rc;
#pragma omp parallel
    {
        jm_image img = {0}, mask[JM_SYNTH_MAX_LIGHTS] = {{0}};
        double *lin = o->hdr ? malloc(sizeof *lin * 3 * (size_t)W * H) : NULL;
        uint16_t *yuv = o->hdr ? malloc(sizeof *yuv * 3 * (size_t)W * H / 2) : NULL;
        int trc = rc0 ? rc0 : o->hdr && (!lin || !yuv) ? JM_ERR_NOMEM : jm_image_alloc(&img, W, H, 3);
        for (int l = 0; l < o->nlights && !trc; l++) trc = jm_image_alloc(&mask[l], W, H, 1);
#pragma omp for schedule(dynamic, 1)
        for (int f = 0; f < o->frames; f++) {
            char fp[4200];
            int frc = trc;
            if (!frc) {
                render_frame(o, &tex, f, &cl, lobe, &img, mask, lin);
                snprintf(fp, sizeof fp, "%s/images/frame_%04d.png", dir, f + 1);
                frc = write_png(fp, &img, 0);
            }
            if (!frc && lin) { /* frame f's place in hdr.yuv */
                const size_t bytes = sizeof *yuv * 3 * (size_t)W * H / 2;
                jm_synth_hdr_yuv(lin, W, H, o->hdr == 1, yuv);
                if (pwrite(hdr_fd, yuv, bytes, (off_t)(bytes * (size_t)f)) != (ssize_t)bytes) frc = jm_fail(JM_ERR_IO, "%s/hdr.yuv: cannot write", dir);
            }
            for (int l = 0; l < o->nlights && !frc; l++) {
                snprintf(fp, sizeof fp, "%s/gt/mask_L%d_%04d.png", dir, l, f + 1);
                frc = write_png(fp, &mask[l], 1);
            }
            if (frc)
#pragma omp critical
            {
                if (!rc) rc = frc, snprintf(err, sizeof err, "%s", jm_last_error());
            }
        }
        jm_image_free(&img);
        free(lin), free(yuv);
        for (int l = 0; l < o->nlights; l++) jm_image_free(&mask[l]);
    }
    texture_free(&tex);
    free(lobe);
    if (hdr_fd >= 0 && close(hdr_fd) && !rc) rc = JM_ERR_IO, snprintf(err, sizeof err, "%s/hdr.yuv: cannot write", dir);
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
        json_object_set_new(jf, "exposure", json_real(jm_synth_exposure(o, f)));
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
        json_object_set_new(jl, "kind", json_string(o->ellipsoid[l][0] > 0 ? "quadric" : o->length[l] > 0 && o->breadth[l] > 0 ? "panel" : o->length[l] > 0 ? "tube" : "point"));
        if (o->ellipsoid[l][0] > 0) {
            json_object_set_new(jl, "axes", jm_json_darray(o->ellipsoid[l], 3));
            json_object_set_new(jl, "rotation_z", json_real(o->yaw[l]));
        }
        if (o->length[l] > 0) {
            double size[2] = {o->length[l], o->breadth[l]};
            json_object_set_new(jl, "size", jm_json_darray(size, 2));
            json_object_set_new(jl, "rotation_z", json_real(o->yaw[l]));
        }
        json_object_set_new(jl, "position", jm_json_darray(o->light[l], 3));
        if (o->sway[l][0] != 0 || o->sway[l][1] != 0 || o->sway[l][2] != 0) json_object_set_new(jl, "sway", jm_json_darray(o->sway[l], 3));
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
