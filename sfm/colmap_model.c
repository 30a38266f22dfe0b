#include "colmap_model.h"

#include "../io/fs.h"
#include "../core/status.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

void jm_colmap_free(jm_colmap_model *m)
{
    if (!m) return;
    for (size_t i = 0; i < m->nimages; i++) {
        free(m->images[i].name);
        free(m->images[i].points2d);
    }
    for (size_t i = 0; i < m->npoints; i++) free(m->points[i].track);
    free(m->cameras);
    free(m->images);
    free(m->points);
    memset(m, 0, sizeof *m);
}

const jm_colmap_image *jm_colmap_image_by_name(const jm_colmap_model *m, const char *name)
{
    for (size_t i = 0; i < m->nimages; i++)
        if (!strcmp(m->images[i].name, name)) return &m->images[i];
    return NULL;
}

const jm_camera *jm_colmap_camera_by_id(const jm_colmap_model *m, unsigned id)
{
    for (size_t i = 0; i < m->ncameras; i++)
        if (m->cameras[i].id == id) return &m->cameras[i];
    return NULL;
}

void jm_colmap_image_center(const jm_colmap_image *im, double C[3])
{
    double R[9];
    jm_quat_to_R(im->q, R);
    for (int i = 0; i < 3; i++) C[i] = -(R[i] * im->t[0] + R[3 + i] * im->t[1] + R[6 + i] * im->t[2]);
}

static void normalize_quat(double q[4])
{
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (fabs(n - 1) > 1e-12)
        for (int i = 0; i < 4; i++) q[i] /= n;
}

static int check_camera(const char *file, long line, const jm_camera *c)
{
    char where[4200];
    if (line > 0) snprintf(where, sizeof where, "%s:%ld", file, line);
    else snprintf(where, sizeof where, "%s", file);
    const char *name = jm_camera_model_name(c->model);
    if (!jm_camera_is_supported(c->model))
        return jm_fail(JM_ERR_INPUT,
                       "%s: camera %u: unsupported camera model %s (jolimas handles SIMPLE_PINHOLE, PINHOLE, "
                       "SIMPLE_RADIAL, RADIAL, OPENCV)", where, c->id, name ? name : "(unknown id)");
    if (c->width <= 0 || c->height <= 0 || c->width > 1000000 || c->height > 1000000)
        return jm_fail(JM_ERR_INPUT, "%s: camera %u: bad size %lldx%lld", where, c->id, c->width, c->height);
    for (int i = 0; i < c->nparams; i++)
        if (!isfinite(c->params[i])) return jm_fail(JM_ERR_INPUT, "%s: camera %u: parameter %d is not finite", where, c->id, i + 1);
    if (c->params[0] <= 0) return jm_fail(JM_ERR_INPUT, "%s: camera %u: focal length must be positive", where, c->id);
    return JM_OK;
}

/* Cross-checks: image cameras exist, ids unique, tracks reference images and valid 2D indices. */
static int check_model(const char *dir, const jm_colmap_model *m, const char *ext)
{
    for (size_t i = 0; i < m->nimages; i++) {
        const jm_colmap_image *im = &m->images[i];
        if (!jm_colmap_camera_by_id(m, im->camera_id))
            return jm_fail(JM_ERR_INPUT, "%s/images%s: image %u '%s' refers to camera %u, which cameras%s lacks", dir,
                           ext, im->id, im->name, im->camera_id, ext);
        for (size_t j = 0; j < i; j++)
            if (m->images[j].id == im->id)
                return jm_fail(JM_ERR_INPUT, "%s/images%s: image id %u appears twice", dir, ext, im->id);
    }
    for (size_t i = 0; i < m->npoints; i++) {
        const jm_colmap_point *p = &m->points[i];
        for (size_t k = 0; k < p->track_len; k++) {
            unsigned iid = p->track[2 * k], idx = p->track[2 * k + 1];
            const jm_colmap_image *im = NULL;
            for (size_t j = 0; j < m->nimages && !im; j++)
                if (m->images[j].id == iid) im = &m->images[j];
            if (!im)
                return jm_fail(JM_ERR_INPUT, "%s/points3D%s: point %lld: track names image %u, which images%s lacks",
                               dir, ext, p->id, iid, ext);
            if (im->npoints2d && idx >= im->npoints2d)
                return jm_fail(JM_ERR_INPUT, "%s/points3D%s: point %lld: 2D index %u beyond image %u's %zu points",
                               dir, ext, p->id, idx, iid, im->npoints2d);
        }
    }
    return JM_OK;
}

/* ---------- text ---------- */

typedef struct {
    char *buf, *p;
    long line;
    const char *path;
    char msg[512];
} text_in;

static int is_skip(const char *s)
{
    while (*s == ' ' || *s == '\t') s++;
    return *s == '#' || *s == '\0';
}

/* Next line (NUL-terminated in place), or NULL at the end. */
static char *next_line(text_in *t)
{
    if (!*t->p) return NULL;
    char *s = t->p, *e = strchr(s, '\n');
    if (e) {
        *e = '\0';
        t->p = e + 1;
    } else {
        t->p = s + strlen(s);
    }
    size_t n = strlen(s);
    if (n && s[n - 1] == '\r') s[n - 1] = '\0';
    t->line++;
    return s;
}

/* Next line that is neither blank nor a comment, or NULL at the end. */
static char *next_record(text_in *t)
{
    char *s;
    while ((s = next_line(t)) && is_skip(s)) {
    }
    return s;
}

static int open_text(text_in *t, const char *path)
{
    memset(t, 0, sizeof *t);
    t->path = path;
    int rc = jm_read_file(path, &t->buf, NULL);
    t->p = t->buf;
    return rc;
}

#define TFAIL(t, ...) (jm_fail(JM_ERR_INPUT, "%s:%ld: %s", (t)->path, (t)->line, (snprintf((t)->msg, sizeof (t)->msg, __VA_ARGS__), (t)->msg)))

static int grow(void **v, size_t *cap, size_t n, size_t elem)
{
    if (n < *cap) return 0;
    size_t nc = *cap ? *cap * 2 : 16;
    void *nv = realloc(*v, nc * elem);
    if (!nv) return -1;
    memset((char *)nv + *cap * elem, 0, (nc - *cap) * elem);
    *v = nv;
    *cap = nc;
    return 0;
}

static int read_cameras_txt(const char *path, jm_colmap_model *m)
{
    text_in t;
    int rc = open_text(&t, path);
    if (rc) return rc;
    size_t cap = 0;
    for (char *s; (s = next_record(&t));) {
        if (grow((void **)&m->cameras, &cap, m->ncameras, sizeof(jm_camera))) { rc = jm_nomem(path); break; }
        jm_camera *c = &m->cameras[m->ncameras];
        char model[64];
        int used;
        if (sscanf(s, "%u %63s %lld %lld%n", &c->id, model, &c->width, &c->height, &used) != 4) {
            rc = TFAIL(&t, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS...");
            break;
        }
        c->model = jm_camera_model_id(model);
        if (c->model < 0) {
            rc = TFAIL(&t, "camera %u: unknown camera model %s", c->id, model);
            break;
        }
        c->nparams = jm_camera_param_count(c->model);
        char *q = s + used, *end;
        for (int i = 0; i < c->nparams; i++) {
            c->params[i] = strtod(q, &end);
            if (end == q) { rc = TFAIL(&t, "camera %u: %s needs %d parameters", c->id, model, c->nparams); break; }
            q = end;
        }
        if (rc) break;
        if ((rc = check_camera(path, t.line, c))) break;
        m->ncameras++;
    }
    free(t.buf);
    return rc;
}

static int read_images_txt(const char *path, jm_colmap_model *m, int poses)
{
    text_in t;
    int rc = open_text(&t, path);
    if (rc) return rc;
    size_t cap = 0;
    for (char *s; (s = next_record(&t));) {
        if (grow((void **)&m->images, &cap, m->nimages, sizeof(jm_colmap_image))) { rc = jm_nomem(path); break; }
        jm_colmap_image *im = &m->images[m->nimages];
        char name[4096];
        int used = 0;
        if (sscanf(s, "%u %lf %lf %lf %lf %lf %lf %lf %u %4095s%n", &im->id, &im->q[0], &im->q[1], &im->q[2], &im->q[3],
                   &im->t[0], &im->t[1], &im->t[2], &im->camera_id, name, &used) != 10) {
            rc = TFAIL(&t, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
            break;
        }
        const char *rest = s + used;
        while (*rest == ' ') rest++;
        if (*rest) { rc = TFAIL(&t, "image %u: name with spaces or extra fields ('%s ...')", im->id, name); break; }
        if (!(im->name = strdup(name))) { rc = jm_nomem(path); break; }
        m->nimages++;
        int finite = 1;
        for (int i = 0; i < 4; i++) finite &= isfinite(im->q[i]);
        for (int i = 0; i < 3; i++) finite &= isfinite(im->t[i]);
        double qn = sqrt(im->q[0] * im->q[0] + im->q[1] * im->q[1] + im->q[2] * im->q[2] + im->q[3] * im->q[3]);
        if (!finite || qn < 1e-12) { rc = TFAIL(&t, "image %u '%s': pose is not finite or the quaternion is zero", im->id, name); break; }
        normalize_quat(im->q);
        /* the points line follows unconditionally, and may be empty */
        char *pl = next_line(&t);
        if (!pl || poses) continue; /* poses: the 2D points skipped */
        size_t pcap = 0;
        char *q = pl, *end;
        for (;;) {
            double x = strtod(q, &end);
            if (end == q) break;
            q = end;
            double y = strtod(q, &end);
            if (end == q) { rc = TFAIL(&t, "image %u: incomplete 2D point", im->id); break; }
            q = end;
            long long pid = strtoll(q, &end, 10);
            if (end == q) { rc = TFAIL(&t, "image %u: incomplete 2D point", im->id); break; }
            q = end;
            if (grow((void **)&im->points2d, &pcap, im->npoints2d, sizeof(jm_point2d))) { rc = jm_nomem(path); break; }
            im->points2d[im->npoints2d++] = (jm_point2d){x, y, pid < 0 ? -1 : pid};
        }
        if (rc) break;
        while (*q == ' ' || *q == '\t') q++;
        if (*q) { rc = TFAIL(&t, "image %u: unreadable 2D points near '%.20s'", im->id, q); break; }
    }
    free(t.buf);
    return rc;
}

static int read_points_txt(const char *path, jm_colmap_model *m)
{
    text_in t;
    int rc = open_text(&t, path);
    if (rc) return rc;
    size_t cap = 0;
    for (char *s; (s = next_record(&t));) {
        if (grow((void **)&m->points, &cap, m->npoints, sizeof(jm_colmap_point))) { rc = jm_nomem(path); break; }
        jm_colmap_point *p = &m->points[m->npoints];
        unsigned r, g, b;
        int used;
        if (sscanf(s, "%lld %lf %lf %lf %u %u %u %lf%n", &p->id, &p->xyz[0], &p->xyz[1], &p->xyz[2], &r, &g, &b,
                   &p->error, &used) != 8) {
            rc = TFAIL(&t, "expected POINT3D_ID X Y Z R G B ERROR TRACK...");
            break;
        }
        m->npoints++;
        if (!isfinite(p->xyz[0]) || !isfinite(p->xyz[1]) || !isfinite(p->xyz[2])) { rc = TFAIL(&t, "point %lld is not finite", p->id); break; }
        p->rgb[0] = (unsigned char)r, p->rgb[1] = (unsigned char)g, p->rgb[2] = (unsigned char)b;
        size_t tcap = 0;
        char *q = s + used, *end;
        for (;;) {
            unsigned long a = strtoul(q, &end, 10);
            if (end == q) break;
            q = end;
            unsigned long c = strtoul(q, &end, 10);
            if (end == q) { rc = TFAIL(&t, "point %lld: incomplete track element", p->id); break; }
            q = end;
            if (grow((void **)&p->track, &tcap, p->track_len, 2 * sizeof(unsigned))) { rc = jm_nomem(path); break; }
            p->track[2 * p->track_len] = (unsigned)a;
            p->track[2 * p->track_len + 1] = (unsigned)c;
            p->track_len++;
        }
        if (rc) break;
    }
    free(t.buf);
    return rc;
}

/* ---------- binary ---------- */

/* A binary model file read through a window of it (pread), so that no file is held whole and
 * skipped bytes are never read. */
typedef struct {
    int fd;
    uint64_t size, off; /* file size; file offset of win[0] */
    size_t len, pos;    /* bytes in win; next byte to read */
    const char *path;
    char msg[512];
    unsigned char win[1 << 16];
} bin_in;

static uint64_t at(const bin_in *b) { return b->off + b->pos; }
static uint64_t left(const bin_in *b) { return b->size - at(b); }

static int rd(bin_in *b, void *dst, size_t n)
{
    if (left(b) < n) return -1;
    unsigned char *d = dst;
    while (n > 0) {
        if (b->pos == b->len) {
            b->off += b->len, b->pos = 0;
            ssize_t got = pread(b->fd, b->win, sizeof b->win, (off_t)b->off);
            if (got <= 0) return b->len = 0, -1;
            b->len = (size_t)got;
        }
        size_t k = b->len - b->pos < n ? b->len - b->pos : n;
        memcpy(d, b->win + b->pos, k);
        d += k, b->pos += k, n -= k;
    }
    return 0;
}

static void skip(bin_in *b, uint64_t n) /* n <= left(b) */
{
    if (n <= b->len - b->pos) b->pos += (size_t)n;
    else b->off = at(b) + n, b->pos = b->len = 0;
}

#define BFAIL(b, ...) (jm_fail(JM_ERR_INPUT, "%s: %s", (b)->path, (snprintf((b)->msg, sizeof (b)->msg, __VA_ARGS__), (b)->msg)))
#define TRUNC(b, what) BFAIL(b, "truncated (%s at byte %zu)", what, (size_t)at(b))

/* Opens a binary model file and reads its count of `what` records: each takes at least min_size
 * bytes, so the count must fit the file. *recs gets n zeroed records of elem bytes. Closed with
 * close_bin, also on failure. */
static int open_bin(bin_in *b, const char *path, const char *what, size_t min_size, size_t elem, void **recs, uint64_t *n)
{
    struct stat st;
    b->off = b->len = b->pos = 0, b->path = path;
    b->fd = open(path, O_RDONLY | O_CLOEXEC);
    if (b->fd < 0 || fstat(b->fd, &st) != 0) return jm_fail(JM_ERR_IO, "%s: cannot read: %s", path, strerror(errno));
    b->size = (uint64_t)st.st_size;
    if (rd(b, n, 8)) return BFAIL(b, "truncated (%s count at byte 0)", what);
    if (*n > left(b) / min_size) return BFAIL(b, "%s count %" PRIu64 " exceeds the file size", what, *n);
    if (!(*recs = calloc(*n ? *n : 1, elem))) return jm_nomem(path);
    return JM_OK;
}

static void close_bin(bin_in *b)
{
    if (b->fd >= 0) close(b->fd);
}

static int read_cameras_bin(const char *path, jm_colmap_model *m)
{
    bin_in b;
    uint64_t n;
    int rc = open_bin(&b, path, "camera", 24, sizeof(jm_camera), (void **)&m->cameras, &n);
    if (rc) goto out;
    for (uint64_t i = 0; i < n; i++) {
        jm_camera *c = &m->cameras[i];
        uint32_t id;
        int32_t model;
        uint64_t w, h;
        if (rd(&b, &id, 4) || rd(&b, &model, 4) || rd(&b, &w, 8) || rd(&b, &h, 8)) { rc = TRUNC(&b, "camera header"); goto out; }
        c->id = id, c->model = model, c->width = (long long)w, c->height = (long long)h;
        c->nparams = jm_camera_param_count(model);
        if (c->nparams < 0) { rc = BFAIL(&b, "camera %u: unknown camera model id %d (cannot read further)", id, model); goto out; }
        if (rd(&b, c->params, 8 * (size_t)c->nparams)) { rc = TRUNC(&b, "camera parameters"); goto out; }
        m->ncameras++;
        if ((rc = check_camera(path, 0, c))) goto out;
    }
    if (left(&b)) rc = BFAIL(&b, "%zu bytes of trailing data", (size_t)left(&b));
out:
    close_bin(&b);
    return rc;
}

static int read_images_bin(const char *path, jm_colmap_model *m, int poses)
{
    bin_in b;
    uint64_t n;
    int rc = open_bin(&b, path, "image", 73, sizeof(jm_colmap_image), (void **)&m->images, &n);
    if (rc) goto out;
    for (uint64_t i = 0; i < n; i++) {
        jm_colmap_image *im = &m->images[i];
        uint32_t id, cam;
        if (rd(&b, &id, 4) || rd(&b, im->q, 32) || rd(&b, im->t, 24) || rd(&b, &cam, 4)) { rc = TRUNC(&b, "image header"); goto out; }
        im->id = id, im->camera_id = cam;
        char name[4096];
        size_t nl = 0, name_at = (size_t)at(&b);
        do {
            if (nl == sizeof name) { rc = BFAIL(&b, "image %u: name over %zu bytes", id, sizeof name - 1); goto out; }
            if (rd(&b, &name[nl], 1)) { rc = BFAIL(&b, "truncated (image name at byte %zu)", name_at); goto out; }
        } while (name[nl++]);
        if (!(im->name = strdup(name))) { rc = jm_nomem(path); goto out; }
        m->nimages++;
        int finite = 1;
        for (int k = 0; k < 4; k++) finite &= isfinite(im->q[k]);
        for (int k = 0; k < 3; k++) finite &= isfinite(im->t[k]);
        if (!finite || (im->q[0] == 0 && im->q[1] == 0 && im->q[2] == 0 && im->q[3] == 0)) {
            rc = BFAIL(&b, "image %u '%s': pose is not finite or the quaternion is zero", id, im->name);
            goto out;
        }
        normalize_quat(im->q);
        uint64_t n2;
        if (rd(&b, &n2, 8)) { rc = TRUNC(&b, "2D point count"); goto out; }
        if (n2 > left(&b) / 24) { rc = BFAIL(&b, "image %u: 2D point count %" PRIu64 " exceeds the file size", id, n2); goto out; }
        if (poses) { /* the 2D points skipped, never read */
            skip(&b, 24 * n2);
            continue;
        }
        im->npoints2d = (size_t)n2;
        im->points2d = malloc((n2 ? n2 : 1) * sizeof(jm_point2d));
        if (!im->points2d) { rc = jm_nomem(path); goto out; }
        for (uint64_t k = 0; k < n2; k++) {
            uint64_t pid = 0;
            rd(&b, &im->points2d[k].x, 8);
            rd(&b, &im->points2d[k].y, 8);
            rd(&b, &pid, 8);
            im->points2d[k].point3d_id = pid == UINT64_MAX ? -1 : (long long)pid;
        }
    }
    if (left(&b)) rc = BFAIL(&b, "%zu bytes of trailing data", (size_t)left(&b));
out:
    close_bin(&b);
    return rc;
}

static int read_points_bin(const char *path, jm_colmap_model *m)
{
    bin_in b;
    uint64_t n;
    int rc = open_bin(&b, path, "point", 51, sizeof(jm_colmap_point), (void **)&m->points, &n);
    if (rc) goto out;
    for (uint64_t i = 0; i < n; i++) {
        jm_colmap_point *p = &m->points[i];
        uint64_t id, tl;
        if (rd(&b, &id, 8) || rd(&b, p->xyz, 24) || rd(&b, p->rgb, 3) || rd(&b, &p->error, 8) || rd(&b, &tl, 8)) {
            rc = TRUNC(&b, "point header");
            goto out;
        }
        p->id = (long long)id;
        m->npoints++;
        if (!isfinite(p->xyz[0]) || !isfinite(p->xyz[1]) || !isfinite(p->xyz[2])) { rc = BFAIL(&b, "point %lld is not finite", p->id); goto out; }
        if (tl > left(&b) / 8) { rc = BFAIL(&b, "point %lld: track length %" PRIu64 " exceeds the file size", p->id, tl); goto out; }
        p->track_len = (size_t)tl;
        p->track = malloc((tl ? tl : 1) * 2 * sizeof(unsigned));
        if (!p->track) { rc = jm_nomem(path); goto out; }
        for (uint64_t k = 0; k < tl; k++) {
            uint32_t a = 0, c = 0;
            rd(&b, &a, 4);
            rd(&b, &c, 4);
            p->track[2 * k] = a, p->track[2 * k + 1] = c;
        }
    }
    if (left(&b)) rc = BFAIL(&b, "%zu bytes of trailing data", (size_t)left(&b));
out:
    close_bin(&b);
    return rc;
}

static int read_model(const char *dir, jm_colmap_model *m, int poses)
{
    memset(m, 0, sizeof *m);
    static const char *const names[3] = {"cameras", "images", "points3D"};
    char bin[3][4200], txt[3][4200];
    int have_bin = 1, have_txt = 1, rc;
    for (int i = 0; i < 3; i++) {
        if ((rc = jm_path_fmt(bin[i], sizeof bin[i], "%s/%s.bin", dir, names[i])) ||
            (rc = jm_path_fmt(txt[i], sizeof txt[i], "%s/%s.txt", dir, names[i])))
            return rc;
        have_bin &= jm_is_file(bin[i]);
        have_txt &= jm_is_file(txt[i]);
    }
    if (have_bin) {
        if (!(rc = read_cameras_bin(bin[0], m)) && !(rc = read_images_bin(bin[1], m, poses)) &&
            (poses || !(rc = read_points_bin(bin[2], m))))
            rc = check_model(dir, m, ".bin");
    } else if (have_txt) {
        if (!(rc = read_cameras_txt(txt[0], m)) && !(rc = read_images_txt(txt[1], m, poses)) &&
            (poses || !(rc = read_points_txt(txt[2], m))))
            rc = check_model(dir, m, ".txt");
    } else {
        const char *missing = "cameras";
        for (int i = 0; i < 3; i++)
            if (!jm_is_file(bin[i]) && !jm_is_file(txt[i])) { missing = names[i]; break; }
        rc = jm_fail(JM_ERR_INPUT, "%s: not a COLMAP model (no %s.bin or %s.txt)", dir, missing, missing);
    }
    if (rc) jm_colmap_free(m);
    return rc;
}

int jm_colmap_read(const char *dir, jm_colmap_model *m) { return read_model(dir, m, 0); }

int jm_colmap_read_poses(const char *dir, jm_colmap_model *m) { return read_model(dir, m, 1); }

/* ---------- writers ---------- */

static int write_part(const char *dir, const char *name, int (*fn)(FILE *, const jm_colmap_model *), const jm_colmap_model *m)
{
    char path[4200];
    jm_atomic a;
    int rc = jm_path_join(path, sizeof path, dir, name);
    if (!rc) rc = jm_atomic_open(&a, path);
    if (rc) return rc;
    if (fn(a.f, m)) {
        jm_atomic_abort(&a);
        return jm_fail(JM_ERR_IO, "%s: write failed", path);
    }
    return jm_atomic_commit(&a);
}

static int cams_txt(FILE *f, const jm_colmap_model *m)
{
    fprintf(f, "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
               "# Number of cameras: %zu\n", m->ncameras);
    for (size_t i = 0; i < m->ncameras; i++) {
        const jm_camera *c = &m->cameras[i];
        fprintf(f, "%u %s %lld %lld", c->id, jm_camera_model_name(c->model), c->width, c->height);
        for (int k = 0; k < c->nparams; k++) fprintf(f, " %.17g", c->params[k]);
        fputc('\n', f);
    }
    return ferror(f);
}

static int imgs_txt(FILE *f, const jm_colmap_model *m)
{
    fprintf(f, "# Image list with two lines of data per image:\n"
               "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
               "# Number of images: %zu\n", m->nimages);
    for (size_t i = 0; i < m->nimages; i++) {
        const jm_colmap_image *im = &m->images[i];
        fprintf(f, "%u %.17g %.17g %.17g %.17g %.17g %.17g %.17g %u %s\n", im->id, im->q[0], im->q[1], im->q[2], im->q[3],
                im->t[0], im->t[1], im->t[2], im->camera_id, im->name);
        for (size_t k = 0; k < im->npoints2d; k++)
            fprintf(f, "%s%.17g %.17g %lld", k ? " " : "", im->points2d[k].x, im->points2d[k].y, im->points2d[k].point3d_id);
        fputc('\n', f);
    }
    return ferror(f);
}

static int pts_txt(FILE *f, const jm_colmap_model *m)
{
    fprintf(f, "# 3D point list with one line of data per point:\n"
               "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
               "# Number of points: %zu\n", m->npoints);
    for (size_t i = 0; i < m->npoints; i++) {
        const jm_colmap_point *p = &m->points[i];
        fprintf(f, "%lld %.17g %.17g %.17g %u %u %u %.17g", p->id, p->xyz[0], p->xyz[1], p->xyz[2], p->rgb[0], p->rgb[1],
                p->rgb[2], p->error);
        for (size_t k = 0; k < p->track_len; k++) fprintf(f, " %u %u", p->track[2 * k], p->track[2 * k + 1]);
        fputc('\n', f);
    }
    return ferror(f);
}

static void w64(FILE *f, uint64_t v) { fwrite(&v, 8, 1, f); }
static void w32(FILE *f, uint32_t v) { fwrite(&v, 4, 1, f); }

static int cams_bin(FILE *f, const jm_colmap_model *m)
{
    w64(f, m->ncameras);
    for (size_t i = 0; i < m->ncameras; i++) {
        const jm_camera *c = &m->cameras[i];
        w32(f, c->id);
        int32_t model = c->model;
        fwrite(&model, 4, 1, f);
        w64(f, (uint64_t)c->width);
        w64(f, (uint64_t)c->height);
        fwrite(c->params, 8, (size_t)c->nparams, f);
    }
    return ferror(f);
}

static int imgs_bin(FILE *f, const jm_colmap_model *m)
{
    w64(f, m->nimages);
    for (size_t i = 0; i < m->nimages; i++) {
        const jm_colmap_image *im = &m->images[i];
        w32(f, im->id);
        fwrite(im->q, 8, 4, f);
        fwrite(im->t, 8, 3, f);
        w32(f, im->camera_id);
        fwrite(im->name, 1, strlen(im->name) + 1, f);
        w64(f, im->npoints2d);
        for (size_t k = 0; k < im->npoints2d; k++) {
            fwrite(&im->points2d[k].x, 8, 1, f);
            fwrite(&im->points2d[k].y, 8, 1, f);
            w64(f, im->points2d[k].point3d_id < 0 ? UINT64_MAX : (uint64_t)im->points2d[k].point3d_id);
        }
    }
    return ferror(f);
}

static int pts_bin(FILE *f, const jm_colmap_model *m)
{
    w64(f, m->npoints);
    for (size_t i = 0; i < m->npoints; i++) {
        const jm_colmap_point *p = &m->points[i];
        w64(f, (uint64_t)p->id);
        fwrite(p->xyz, 8, 3, f);
        fwrite(p->rgb, 1, 3, f);
        fwrite(&p->error, 8, 1, f);
        w64(f, p->track_len);
        for (size_t k = 0; k < p->track_len; k++) {
            w32(f, p->track[2 * k]);
            w32(f, p->track[2 * k + 1]);
        }
    }
    return ferror(f);
}

int jm_colmap_write_text(const char *dir, const jm_colmap_model *m)
{
    int rc;
    if (!(rc = write_part(dir, "cameras.txt", cams_txt, m)) && !(rc = write_part(dir, "images.txt", imgs_txt, m)))
        rc = write_part(dir, "points3D.txt", pts_txt, m);
    return rc;
}

int jm_colmap_write_binary(const char *dir, const jm_colmap_model *m)
{
    int rc;
    if (!(rc = write_part(dir, "cameras.bin", cams_bin, m)) && !(rc = write_part(dir, "images.bin", imgs_bin, m)))
        rc = write_part(dir, "points3D.bin", pts_bin, m);
    return rc;
}
