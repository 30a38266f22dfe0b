#include "camera.h"

#include "../core/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const struct {
    const char *name;
    int nparams;
} MODELS[] = {
    {"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4},         {"SIMPLE_RADIAL", 4},        {"RADIAL", 5},
    {"OPENCV", 8},         {"OPENCV_FISHEYE", 8},  {"FULL_OPENCV", 12},         {"FOV", 5},
    {"SIMPLE_RADIAL_FISHEYE", 4}, {"RADIAL_FISHEYE", 5}, {"THIN_PRISM_FISHEYE", 12},
};
#define NMODELS ((int)(sizeof MODELS / sizeof MODELS[0]))

int jm_camera_param_count(int model) { return model >= 0 && model < NMODELS ? MODELS[model].nparams : -1; }
const char *jm_camera_model_name(int model) { return model >= 0 && model < NMODELS ? MODELS[model].name : NULL; }
bool jm_camera_is_supported(int model) { return model >= JM_CAM_SIMPLE_PINHOLE && model <= JM_CAM_OPENCV; }

int jm_camera_model_id(const char *name)
{
    for (int i = 0; i < NMODELS; i++)
        if (!strcmp(MODELS[i].name, name)) return i;
    return -1;
}

static void focal_pp(const jm_camera *c, double *fx, double *fy, double *cx, double *cy)
{
    const double *p = c->params;
    if (c->model == JM_CAM_PINHOLE || c->model == JM_CAM_OPENCV) {
        *fx = p[0], *fy = p[1], *cx = p[2], *cy = p[3];
    } else {
        *fx = *fy = p[0], *cx = p[1], *cy = p[2];
    }
}

void jm_camera_K(const jm_camera *c, double K[9])
{
    double fx, fy, cx, cy;
    focal_pp(c, &fx, &fy, &cx, &cy);
    double k[9] = {fx, 0, cx, 0, fy, cy, 0, 0, 1};
    memcpy(K, k, sizeof k);
}

static void distortion(const jm_camera *c, double u, double v, double *du, double *dv)
{
    const double *p = c->params;
    double r2 = u * u + v * v, radial;
    switch (c->model) {
    case JM_CAM_SIMPLE_RADIAL:
        radial = p[3] * r2;
        *du = u * radial, *dv = v * radial;
        return;
    case JM_CAM_RADIAL:
        radial = p[3] * r2 + p[4] * r2 * r2;
        *du = u * radial, *dv = v * radial;
        return;
    case JM_CAM_OPENCV: {
        double k1 = p[4], k2 = p[5], p1 = p[6], p2 = p[7];
        radial = k1 * r2 + k2 * r2 * r2;
        *du = u * radial + 2 * p1 * u * v + p2 * (r2 + 2 * u * u);
        *dv = v * radial + 2 * p2 * u * v + p1 * (r2 + 2 * v * v);
        return;
    }
    default:
        *du = *dv = 0;
    }
}

/* Index of the first distortion parameter: after f, cx, cy (or fx, fy, cx, cy). */
static int first_extra(const jm_camera *c) { return c->model == JM_CAM_PINHOLE || c->model == JM_CAM_OPENCV ? 4 : 3; }

bool jm_camera_is_pinhole(const jm_camera *c)
{
    for (int i = first_extra(c); i < c->nparams; i++)
        if (c->params[i] != 0) return 0;
    return 1;
}

int jm_camera_params_with_focal(const jm_camera *c, double f, char *out, size_t n)
{
    size_t len = 0;
    int two = first_extra(c) == 4;
    for (int i = 0; i < c->nparams; i++) {
        double v = i < (two ? 2 : 1) ? f : i < first_extra(c) ? c->params[i] : 0;
        int w = snprintf(out + len, len < n ? n - len : 0, "%s%.3f", i ? "," : "", v);
        if (w < 0 || (len += (size_t)w) >= n) return -1;
    }
    return 0;
}

void jm_camera_from_normalized(const jm_camera *c, double u, double v, double *x, double *y)
{
    double fx, fy, cx, cy, du, dv;
    focal_pp(c, &fx, &fy, &cx, &cy);
    distortion(c, u, v, &du, &dv);
    *x = fx * (u + du) + cx;
    *y = fy * (v + dv) + cy;
}

void jm_camera_to_normalized(const jm_camera *c, double x, double y, double *u, double *v)
{
    double fx, fy, cx, cy;
    focal_pp(c, &fx, &fy, &cx, &cy);
    /* target distorted normalised coordinates; solve u + d(u) = ud by Newton */
    double ud = (x - cx) / fx, vd = (y - cy) / fy, uu = ud, vv = vd;
    if (jm_camera_is_pinhole(c)) {
        *u = ud, *v = vd;
        return;
    }
    const double eps = 1e-7;
    for (int it = 0; it < 100; it++) {
        double du, dv, a, b, e, f;
        distortion(c, uu, vv, &du, &dv);
        double ru = uu + du - ud, rv = vv + dv - vd;
        distortion(c, uu + eps, vv, &a, &b);
        distortion(c, uu - eps, vv, &e, &f);
        double j00 = 1 + (a - e) / (2 * eps), j10 = (b - f) / (2 * eps);
        distortion(c, uu, vv + eps, &a, &b);
        distortion(c, uu, vv - eps, &e, &f);
        double j01 = (a - e) / (2 * eps), j11 = 1 + (b - f) / (2 * eps);
        double det = j00 * j11 - j01 * j10;
        if (fabs(det) < 1e-15) break;
        double su = (j11 * ru - j01 * rv) / det, sv = (-j10 * ru + j00 * rv) / det;
        uu -= su, vv -= sv;
        if (su * su + sv * sv < 1e-26) break;
    }
    *u = uu, *v = vv;
}

void jm_camera_undistort_pixel(const jm_camera *c, double x, double y, double *xu, double *yu)
{
    double fx, fy, cx, cy, u, v;
    focal_pp(c, &fx, &fy, &cx, &cy);
    jm_camera_to_normalized(c, x, y, &u, &v);
    *xu = fx * u + cx;
    *yu = fy * v + cy;
}

void jm_camera_distort_pixel(const jm_camera *c, double xu, double yu, double *x, double *y)
{
    double fx, fy, cx, cy;
    focal_pp(c, &fx, &fy, &cx, &cy);
    jm_camera_from_normalized(c, (xu - cx) / fx, (yu - cy) / fy, x, y);
}

void jm_quat_to_R(const double qin[4], double R[9])
{
    double n = sqrt(qin[0] * qin[0] + qin[1] * qin[1] + qin[2] * qin[2] + qin[3] * qin[3]);
    double w = qin[0] / n, x = qin[1] / n, y = qin[2] / n, z = qin[3] / n;
    R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
}

void jm_R_to_quat(const double R[9], double q[4])
{
    double tr = R[0] + R[4] + R[8];
    if (tr > 0) {
        double s = 2 * sqrt(tr + 1);
        q[0] = s / 4, q[1] = (R[7] - R[5]) / s, q[2] = (R[2] - R[6]) / s, q[3] = (R[3] - R[1]) / s;
    } else if (R[0] > R[4] && R[0] > R[8]) {
        double s = 2 * sqrt(1 + R[0] - R[4] - R[8]);
        q[0] = (R[7] - R[5]) / s, q[1] = s / 4, q[2] = (R[1] + R[3]) / s, q[3] = (R[2] + R[6]) / s;
    } else if (R[4] > R[8]) {
        double s = 2 * sqrt(1 + R[4] - R[0] - R[8]);
        q[0] = (R[2] - R[6]) / s, q[1] = (R[1] + R[3]) / s, q[2] = s / 4, q[3] = (R[5] + R[7]) / s;
    } else {
        double s = 2 * sqrt(1 + R[8] - R[0] - R[4]);
        q[0] = (R[3] - R[1]) / s, q[1] = (R[2] + R[6]) / s, q[2] = (R[5] + R[7]) / s, q[3] = s / 4;
    }
    if (q[0] < 0)
        for (int i = 0; i < 4; i++) q[i] = -q[i];
}

void jm_camera_P(const double K[9], const double R[9], const double t[3], double P[12])
{
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) P[4 * r + c] = K[3 * r] * R[c] + K[3 * r + 1] * R[3 + c] + K[3 * r + 2] * R[6 + c];
        P[4 * r + 3] = K[3 * r] * t[0] + K[3 * r + 1] * t[1] + K[3 * r + 2] * t[2];
    }
}

/* The table of either precision: elem bytes (a float or a double) per coordinate. */
static int undistort_table(const jm_camera *c, int w, int h, size_t elem, void **out)
{
    *out = NULL;
    if (!c || jm_camera_is_pinhole(c)) return JM_OK;
    unsigned char *t = malloc(elem * 2 * (size_t)w * (size_t)h);
    if (!t) return jm_nomem("undistortion table");
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double uv[2];
            size_t q = 2 * ((size_t)y * w + x);
            jm_camera_undistort_pixel(c, x + 0.5, y + 0.5, &uv[0], &uv[1]);
            for (int k = 0; k < 2; k++) {
                if (elem == sizeof(float)) ((float *)(void *)t)[q + k] = (float)uv[k];
                else ((double *)(void *)t)[q + k] = uv[k];
            }
        }
    *out = t;
    return JM_OK;
}

int jm_camera_undistort_table(const jm_camera *c, int w, int h, float **out)
{
    void *t;
    int rc = undistort_table(c, w, h, sizeof(float), &t);
    *out = t;
    return rc;
}

int jm_camera_undistort_table_f64(const jm_camera *c, int w, int h, double **out)
{
    void *t;
    int rc = undistort_table(c, w, h, sizeof(double), &t);
    *out = t;
    return rc;
}

double jm_camera_distortion_px(const jm_camera *c)
{
    double W = (double)c->width, H = (double)c->height, dmax = 0;
    for (int k = 0; k <= 40; k++) {
        /* 10 points along each side */
        double s = (k % 10) / 10.0, x = k < 10 ? s * W : k < 20 ? W : k < 30 ? (1 - s) * W : 0;
        double y = k < 10 ? 0 : k < 20 ? s * H : k < 30 ? H : (1 - s) * H, xu, yu;
        jm_camera_undistort_pixel(c, x, y, &xu, &yu);
        double d = hypot(xu - x, yu - y);
        if (d > dmax) dmax = d;
    }
    return dmax;
}
