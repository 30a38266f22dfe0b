// The OpenCV shim: the only file that includes OpenCV.
#include "cv.h"

extern "C" {
#include "../io/fs.h"
#include "../io/png.h"
#include "../core/status.h"
}

#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/photo.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#define GUARD(what, ...)                                                              \
    try {                                                                             \
        __VA_ARGS__                                                                   \
    } catch (const cv::Exception &e) {                                                \
        return jm_fail(JM_ERR_INPUT, "%s: OpenCV: %s", what, e.err.c_str());          \
    } catch (const std::bad_alloc &) {                                                \
        return jm_nomem(what);                      \
    } catch (...) {                                                                   \
        return jm_fail(JM_ERR_INTERNAL, "%s: unexpected C++ exception", what);        \
    }

static cv::Mat wrap(const jm_image *img)
{
    return cv::Mat(img->height, img->width, CV_8UC(img->channels), img->data, img->stride);
}

static int from_mat(const cv::Mat &m, jm_image *out)
{
    int rc = jm_image_alloc(out, m.cols, m.rows, m.channels());
    if (rc) return rc;
    for (int y = 0; y < m.rows; y++) memcpy(out->data + (size_t)y * out->stride, m.ptr(y), (size_t)m.cols * m.channels());
    return JM_OK;
}

extern "C" {

void jm_cv_set_threads(int n) { cv::setNumThreads(n > 0 ? n : -1); }

void jm_cv_quiet(void)
{
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    /* FFmpeg's own messages ("moov atom not found") would break our one-line errors; read by
     * OpenCV when its FFmpeg backend starts. A value set by the user wins. */
    setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);
}

/* Reads width/height from PNG and JPEG headers (other formats report 0, checked after decoding),
 * whether the file is complete and whether it is a PNG; an empty or unreadable file is an error. */
static int header_size(const char *path, int *w, int *h, int *complete, int *png)
{
    *w = *h = *png = 0;
    *complete = 1;
    FILE *f = fopen(path, "rb");
    if (!f) return jm_fail(JM_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno));
    unsigned char b[32];
    size_t n = fread(b, 1, sizeof b, f);
    int rc = JM_OK;
    if (n == 0) {
        rc = jm_fail(JM_ERR_INPUT, "%s: empty file", path);
    } else if (n >= 24 && !memcmp(b, "\x89PNG\r\n\x1a\n", 8)) {
        *png = 1;
        *w = (int)((unsigned)b[16] << 24 | (unsigned)b[17] << 16 | (unsigned)b[18] << 8 | b[19]);
        *h = (int)((unsigned)b[20] << 24 | (unsigned)b[21] << 16 | (unsigned)b[22] << 8 | b[23]);
        if (*w <= 0 || *h <= 0) rc = jm_fail(JM_ERR_INPUT, "%s: PNG header declares a bad size", path);
        /* walk the chunks to IEND: a truncated file is refused here, before libpng prints its own
         * complaint on stderr */
        long pos = 8, end;
        fseek(f, 0, SEEK_END);
        end = ftell(f);
        int iend = 0;
        while (!rc && pos + 12 <= end) {
            unsigned char ch[8];
            fseek(f, pos, SEEK_SET);
            if (fread(ch, 1, 8, f) != 8) break;
            long len = (long)((unsigned long)ch[0] << 24 | (unsigned long)ch[1] << 16 | (unsigned long)ch[2] << 8 | ch[3]);
            if (!memcmp(ch + 4, "IEND", 4)) { iend = 1; break; }
            pos += 12 + len;
        }
        *complete = iend;
    } else if (n >= 4 && b[0] == 0xFF && b[1] == 0xD8) {
        /* a JPEG must end with its EOI marker (trailing padding aside), or libjpeg decodes a part */
        unsigned char tail[64];
        fseek(f, 0, SEEK_END);
        long end = ftell(f), k = end < 64 ? end : 64;
        fseek(f, end - k, SEEK_SET);
        size_t got = fread(tail, 1, (size_t)k, f);
        int eoi = 0;
        for (long i = (long)got - 2; i >= 0 && !eoi; i--)
            if (tail[i] == 0xFF && tail[i + 1] == 0xD9) eoi = 1;
        *complete = eoi ? 1 : 2;
        fseek(f, 2, SEEK_SET);
        for (;;) {
            int c = fgetc(f);
            while (c == 0xFF) c = fgetc(f);
            if (c == EOF) break;
            int hi = fgetc(f), lo = fgetc(f);
            if (hi == EOF || lo == EOF) break;
            long len = hi << 8 | lo;
            if ((c >= 0xC0 && c <= 0xCF) && c != 0xC4 && c != 0xC8 && c != 0xCC) {
                unsigned char s[5];
                if (fread(s, 1, 5, f) == 5) {
                    *h = s[1] << 8 | s[2];
                    *w = s[3] << 8 | s[4];
                }
                break;
            }
            if (len < 2 || fseek(f, len - 2, SEEK_CUR) != 0) break;
        }
    }
    fclose(f);
    return rc;
}

int jm_image_size(const char *path, int *width, int *height)
{
    int complete, png, rc = header_size(path, width, height, &complete, &png);
    if (rc || (*width > 0 && *height > 0)) return rc;
    jm_image img;
    if ((rc = jm_image_read(path, 1, 0, &img))) return rc;
    *width = img.width;
    *height = img.height;
    jm_image_free(&img);
    return JM_OK;
}

int jm_image_read(const char *path, int channels, int max_dim, jm_image *out)
{
    memset(out, 0, sizeof *out);
    int w, h, complete, png, plain = 0, rc = header_size(path, &w, &h, &complete, &png);
    if (rc) return rc;
    if (max_dim > 0 && (w > max_dim || h > max_dim))
        return jm_fail(JM_ERR_INPUT, "%s: image is %dx%d, larger than frames.max_dim = %d", path, w, h, max_dim);
    /* refused here, before libpng/libjpeg print their own complaint or decode a part */
    if (complete == 0) return jm_fail(JM_ERR_INPUT, "%s: truncated PNG (no IEND chunk)", path);
    if (complete == 2) return jm_fail(JM_ERR_INPUT, "%s: truncated JPEG (no end-of-image marker)", path);
    if (png && ((rc = jm_png_read_plain(path, channels, out, &plain)) || plain)) return rc; /* libdeflate: twice libpng's speed */
    GUARD(path, {
        int flags = cv::IMREAD_IGNORE_ORIENTATION | (channels == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
        cv::Mat m = cv::imread(path, flags);
        if (m.empty()) return jm_fail(JM_ERR_INPUT, "%s: cannot decode image (corrupt or unsupported format)", path);
        if (max_dim > 0 && (m.cols > max_dim || m.rows > max_dim))
            return jm_fail(JM_ERR_INPUT, "%s: image is %dx%d, larger than frames.max_dim = %d", path, m.cols, m.rows, max_dim);
        return from_mat(m, out);
    })
}

int jm_image_write_quality(const char *path, const jm_image *img, int quality)
{
    const char *dot = strrchr(path, '.');
    if (!dot || (strcmp(dot, ".jpg") && strcmp(dot, ".jpeg"))) return jm_png_write_file(path, img);
    GUARD(path, {
        std::vector<uchar> buf;
        if (!cv::imencode(dot, wrap(img), buf, {cv::IMWRITE_JPEG_QUALITY, quality}))
            return jm_fail(JM_ERR_IO, "%s: cannot encode image", path);
        return jm_write_file_atomic(path, buf.data(), buf.size());
    })
}

int jm_image_write(const char *path, const jm_image *img) { return jm_image_write_quality(path, img, 90); }

int jm_image_encode_jpeg(const jm_image *img, int quality, unsigned char **buf, size_t *n)
{
    *buf = nullptr, *n = 0;
    GUARD("jpeg", {
        std::vector<uchar> v;
        if (!cv::imencode(".jpg", wrap(img), v, {cv::IMWRITE_JPEG_QUALITY, quality})) return jm_fail(JM_ERR_INTERNAL, "jpeg: cannot encode image");
        if (!(*buf = (unsigned char *)malloc(v.size() ? v.size() : 1))) return jm_nomem("jpeg");
        memcpy(*buf, v.data(), v.size());
        *n = v.size();
        return JM_OK;
    })
}

struct jm_video {
    cv::VideoCapture cap;
    char path[4096];
};

int jm_video_open(const char *path, jm_video **v, jm_video_info *info)
{
    *v = nullptr;
    memset(info, 0, sizeof *info);
    GUARD(path, {
        jm_video *vid = new jm_video();
        snprintf(vid->path, sizeof vid->path, "%s", path);
        if (!vid->cap.open(path, cv::CAP_FFMPEG)) {
            delete vid;
            return jm_fail(JM_ERR_INPUT, "%s: cannot open video (corrupt, empty or unsupported codec)", path);
        }
        vid->cap.set(cv::CAP_PROP_ORIENTATION_AUTO, 1);
        info->fps = vid->cap.get(cv::CAP_PROP_FPS);
        info->frame_count = (long)vid->cap.get(cv::CAP_PROP_FRAME_COUNT);
        info->rotation = (int)vid->cap.get(cv::CAP_PROP_ORIENTATION_META);
        int w = (int)vid->cap.get(cv::CAP_PROP_FRAME_WIDTH), h = (int)vid->cap.get(cv::CAP_PROP_FRAME_HEIGHT);
        if (info->rotation == 90 || info->rotation == 270 || info->rotation == -90) std::swap(w, h);
        info->width = w;
        info->height = h;
        *v = vid;
        return JM_OK;
    })
}

int jm_video_read(jm_video *v, jm_image *frame, bool *got)
{
    memset(frame, 0, sizeof *frame);
    *got = false;
    GUARD(v->path, {
        cv::Mat m;
        if (!v->cap.read(m) || m.empty()) return JM_OK;
        if (m.type() != CV_8UC3) return jm_fail(JM_ERR_INPUT, "%s: unsupported frame type", v->path);
        int rc = from_mat(m, frame);
        *got = rc == JM_OK;
        return rc;
    })
}

void jm_video_close(jm_video *v) { delete v; }

int jm_cv_sharpness(const jm_image *img, double *out)
{
    GUARD("sharpness", {
        cv::Mat g, lap;
        if (img->channels == 3) cv::cvtColor(wrap(img), g, cv::COLOR_BGR2GRAY);
        else g = wrap(img);
        cv::Laplacian(g, lap, CV_64F);
        cv::Scalar mu, sd;
        cv::meanStdDev(lap, mu, sd);
        *out = sd[0] * sd[0];
        return JM_OK;
    })
}

static int morph(jm_image *mask, int radius, int op)
{
    if (radius <= 0) return JM_OK;
    GUARD("morphology", {
        cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
        cv::Mat m = wrap(mask);
        cv::morphologyEx(m, m, op, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
        return JM_OK;
    })
}

int jm_cv_close(jm_image *mask, int radius) { return morph(mask, radius, cv::MORPH_CLOSE); }
int jm_cv_dilate(jm_image *mask, int radius) { return morph(mask, radius, cv::MORPH_DILATE); }

int jm_cv_dilate_disc(jm_image *mask, double radius)
{
    if (radius <= 0) return JM_OK;
    GUARD("distance transform", {
        cv::Mat m = wrap(mask), outside = m == 0, d;
        cv::distanceTransform(outside, d, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
        m.setTo(255, d <= radius);
        return JM_OK;
    })
}

int jm_cv_downscale(const jm_image *src, int factor, int nearest, jm_image *out)
{
    int w = (src->width + factor - 1) / factor, h = (src->height + factor - 1) / factor; /* as ns-process-data: ceil */
    int rc = jm_image_alloc(out, w, h, src->channels);
    if (rc) return rc;
    GUARD("resize", {
        cv::Mat d = wrap(out);
        cv::resize(wrap(src), d, cv::Size(w, h), 0, 0, nearest ? cv::INTER_NEAREST : cv::INTER_AREA);
        return JM_OK;
    })
}

int jm_cv_open(jm_image *mask, int radius)
{
    if (radius <= 0) return JM_OK;
    GUARD("morphology", {
        cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1));
        cv::Mat m = wrap(mask);
        cv::morphologyEx(m, m, cv::MORPH_OPEN, k); /* OpenCV's default border: the frame's edge erodes nothing */
        return JM_OK;
    })
}

int jm_cv_components(const jm_image *mask, int connectivity, int **labels, int *count)
{
    *labels = nullptr;
    int *out = (int *)malloc((size_t)mask->width * mask->height * sizeof(int));
    if (!out) return jm_nomem(NULL);
    GUARD("components", {
        cv::Mat lab(mask->height, mask->width, CV_32S, out); /* OpenCV writes straight into our buffer */
        /* plain labelling: WithStats is 8x slower here */
        int n = cv::connectedComponents(wrap(mask), lab, connectivity, CV_32S);
        if (lab.data != (uchar *)out) {
            free(out);
            return jm_fail(JM_ERR_INTERNAL, "components: OpenCV reallocated the label image");
        }
        *labels = out;
        *count = n;
        return JM_OK;
    })
}

int jm_cv_outer_contour(const int *labels, int width, int height, int label, int x0, int y0, int w, int h,
                        int mode, double **pts, int *npts)
{
    *pts = nullptr;
    *npts = 0;
    (void)height;
    GUARD("contour", {
        cv::Mat m(h + 2, w + 2, CV_8U, cv::Scalar(0));
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++)
                if (labels[(size_t)(y0 + y) * width + x0 + x] == label) m.at<uchar>(y + 1, x + 1) = 255;
        std::vector<std::vector<cv::Point>> cs;
        cv::findContours(m, cs, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
        if (cs.empty()) return JM_OK;
        size_t best = 0;
        for (size_t i = 1; i < cs.size(); i++)
            if (cs[i].size() > cs[best].size()) best = i;
        std::vector<cv::Point> c = cs[best];
        if (mode == JM_OUTLINE_HULL) {
            std::vector<cv::Point> hc;
            cv::convexHull(c, hc);
            c = hc;
        }
        std::vector<cv::Point2d> q;
        const size_t n = c.size();
        for (size_t i = 0; i < n; i++) {
            if (mode == JM_OUTLINE_HULL) {
                q.emplace_back(c[i].x, c[i].y);
                continue;
            }
            /* the midpoints of the pixel's sides that face outside, in the order of travel */
            static const int nb[4][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}};
            const cv::Point d = c[(i + 1) % n] - c[(i + n - 1) % n];
            cv::Point2d mid[4];
            double along[4];
            int k = 0;
            for (int j = 0; j < 4; j++) {
                if (m.at<uchar>(c[i].y + nb[j][1], c[i].x + nb[j][0])) continue;
                mid[k] = cv::Point2d(c[i].x + 0.5 * nb[j][0], c[i].y + 0.5 * nb[j][1]);
                along[k++] = nb[j][0] * d.x + nb[j][1] * d.y;
            }
            for (int a = 1; a < k; a++) /* insertion sort of at most four */
                for (int b = a; b > 0 && along[b] < along[b - 1]; b--) std::swap(along[b], along[b - 1]), std::swap(mid[b], mid[b - 1]);
            for (int a = 0; a < k; a++)
                if (q.empty() || q.back() != mid[a]) q.push_back(mid[a]);
        }
        double *out = (double *)malloc(2 * q.size() * sizeof(double));
        if (!out) return jm_nomem(NULL);
        for (size_t i = 0; i < q.size(); i++) {
            out[2 * i] = q[i].x - 1 + x0 + 0.5;
            out[2 * i + 1] = q[i].y - 1 + y0 + 0.5;
        }
        *pts = out;
        *npts = (int)q.size();
        return JM_OK;
    })
}

int jm_cv_concavity(const jm_image *mask, int **contour, int *n, int deepest[2], double *depth)
{
    *contour = nullptr, *n = 0, *depth = -1;
    GUARD("concavity", {
        std::vector<std::vector<cv::Point>> cs;
        cv::Mat tmp = wrap(mask).clone();
        cv::findContours(tmp, cs, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
        if (cs.empty()) return JM_OK;
        size_t best = 0;
        for (size_t i = 1; i < cs.size(); i++)
            if (cs[i].size() > cs[best].size()) best = i;
        const std::vector<cv::Point> &full = cs[best];
        int *out = (int *)malloc(2 * full.size() * sizeof(int));
        if (!out) return jm_nomem("concavity");
        for (size_t k = 0; k < full.size(); k++) out[2 * k] = full[k].x, out[2 * k + 1] = full[k].y;
        *contour = out, *n = (int)full.size();
        /* a simplified contour avoids the self-intersections convexityDefects rejects */
        std::vector<cv::Point> c;
        cv::approxPolyDP(full, c, 1.0, true);
        if (c.size() < 8) return JM_OK;
        std::vector<int> hull;
        cv::convexHull(c, hull, false, false);
        if (hull.size() < 3) return JM_OK;
        std::vector<cv::Vec4i> defects;
        try {
            cv::convexityDefects(c, hull, defects);
        } catch (const cv::Exception &) {
            return JM_OK; /* a degenerate contour: no defect */
        }
        double d = 0;
        for (size_t i = 0; i < defects.size(); i++)
            if (defects[i][3] / 256.0 > d) d = defects[i][3] / 256.0, deepest[0] = c[defects[i][2]].x, deepest[1] = c[defects[i][2]].y;
        if (d > 0) *depth = d;
        return JM_OK;
    })
}

int jm_cv_draw_line(jm_image *mask, int x0, int y0, int x1, int y1, unsigned char value, int thickness)
{
    GUARD("line", {
        cv::Mat m = wrap(mask);
        cv::line(m, cv::Point(x0, y0), cv::Point(x1, y1), cv::Scalar(value), thickness, cv::LINE_8);
        return JM_OK;
    })
}

int jm_cv_distance_to(const jm_image *set, float *dist)
{
    GUARD("distance", {
        cv::Mat d(set->height, set->width, CV_32F, dist);
        cv::distanceTransform(~wrap(set), d, cv::DIST_L2, 3);
        if (d.data != (uchar *)dist) return jm_fail(JM_ERR_INTERNAL, "distance: OpenCV reallocated the output");
        return JM_OK;
    })
}

int jm_cv_inpaint(const jm_image *bgr, const jm_image *mask, double radius, jm_image *out)
{
    GUARD("inpaint", {
        cv::Mat r;
        cv::inpaint(wrap(bgr), wrap(mask), r, radius, cv::INPAINT_TELEA);
        return from_mat(r, out);
    })
}

int jm_cv_draw_ellipse(jm_image *bgr, double cx, double cy, double a, double b, double angle,
                       unsigned char r, unsigned char g, unsigned char bl, int thickness)
{
    GUARD("draw", {
        cv::Mat m = wrap(bgr);
        cv::RotatedRect rr(cv::Point2f((float)(cx - 0.5), (float)(cy - 0.5)), cv::Size2f((float)(2 * a), (float)(2 * b)),
                           (float)(angle * 180.0 / CV_PI));
        cv::ellipse(m, rr, cv::Scalar(bl, g, r), thickness, cv::LINE_AA);
        return JM_OK;
    })
}

} // extern "C"

int jm_cv_corners(const jm_image *gray, int max, double min_dist, float *xy, int *n)
{
    *n = 0;
    GUARD("corners", {
        if (max <= 0) return JM_OK;
        std::vector<cv::Point2f> c;
        cv::goodFeaturesToTrack(wrap(gray), c, max, 0.005, min_dist, cv::noArray(), 5);
        for (size_t i = 0; i < c.size() && (int)i < max; i++) xy[2 * i] = c[i].x, xy[2 * i + 1] = c[i].y;
        *n = (int)(c.size() < (size_t)max ? c.size() : (size_t)max);
        return JM_OK;
    })
}

int jm_cv_local_contrast(jm_image *g, double sigma)
{
    GUARD("local contrast", {
        cv::Mat G = wrap(g), f, mean, d, var;
        G.convertTo(f, CV_32F);
        cv::GaussianBlur(f, mean, cv::Size(), sigma);
        d = f - mean;
        cv::GaussianBlur(d.mul(d), var, cv::Size(), sigma);
        cv::sqrt(var, var);
        cv::divide(d, var + 2.0f, d, 40.0);
        d.convertTo(G, CV_8U, 1.0, 128.0); /* saturating */
        return JM_OK;
    })
}

/* An image's pyramid for Lucas-Kanade, with its Scharr derivatives (what calcOpticalFlowPyrLK
 * builds from an image at every call, built once). */
struct jm_flow_pyr {
    std::vector<cv::Mat> pyr;
    int width, height;
};

static const cv::Size FLOW_WIN(21, 21);

int jm_cv_flow_pyr(const jm_image *img, int levels, jm_flow_pyr **out)
{
    *out = nullptr;
    GUARD("flow", {
        std::unique_ptr<jm_flow_pyr> p(new jm_flow_pyr);
        p->width = img->width, p->height = img->height;
        cv::buildOpticalFlowPyramid(wrap(img), p->pyr, FLOW_WIN, levels, true);
        *out = p.release();
        return JM_OK;
    })
}

void jm_cv_flow_pyr_free(jm_flow_pyr *p) { delete p; }

/* Tracks pa from A to B and back (A, B: images or pyramids as calcOpticalFlowPyrLK takes them). */
static void flow_both(cv::InputArray A, cv::InputArray B, int bw, int bh, const float *pa, int n, float *pb, bool guess, int levels, double fb_px,
                      unsigned char *ok)
{
    std::vector<cv::Point2f> p0(n), p1(n), back(n);
    for (int i = 0; i < n; i++) p0[i] = cv::Point2f(pa[2 * i], pa[2 * i + 1]);
    for (int i = 0; i < n; i++) p1[i] = guess ? cv::Point2f(pb[2 * i], pb[2 * i + 1]) : p0[i];
    std::vector<uchar> s1, s2;
    std::vector<float> e;
    cv::TermCriteria tc(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 0.01);
    cv::calcOpticalFlowPyrLK(A, B, p0, p1, s1, e, FLOW_WIN, levels, tc, cv::OPTFLOW_USE_INITIAL_FLOW);
    back = p0;
    cv::calcOpticalFlowPyrLK(B, A, p1, back, s2, e, FLOW_WIN, levels, tc, cv::OPTFLOW_USE_INITIAL_FLOW);
    for (int i = 0; i < n; i++) {
        double dx = back[i].x - p0[i].x, dy = back[i].y - p0[i].y;
        ok[i] = s1[i] && s2[i] && dx * dx + dy * dy <= fb_px * fb_px && p1[i].x >= 0 && p1[i].y >= 0 && p1[i].x <= bw - 1 && p1[i].y <= bh - 1;
        pb[2 * i] = p1[i].x, pb[2 * i + 1] = p1[i].y;
    }
}

int jm_cv_flow(const jm_image *a, const jm_image *b, const float *pa, int n, float *pb, bool guess, int levels, double fb_px,
               unsigned char *ok)
{
    GUARD("flow", {
        if (n > 0) flow_both(wrap(a), wrap(b), b->width, b->height, pa, n, pb, guess, levels, fb_px, ok);
        return JM_OK;
    })
}

int jm_cv_flow_pyrs(const jm_flow_pyr *a, const jm_flow_pyr *b, const float *pa, int n, float *pb, bool guess, int levels, double fb_px,
                    unsigned char *ok)
{
    GUARD("flow", {
        if (n > 0) flow_both(a->pyr, b->pyr, b->width, b->height, pa, n, pb, guess, levels, fb_px, ok);
        return JM_OK;
    })
}

int jm_cv_warp(const jm_image *src, const double H[9], jm_image *out)
{
    memset(out, 0, sizeof *out);
    if (jm_image_alloc(out, src->width, src->height, src->channels)) return jm_nomem("warp");
    GUARD("warp", {
        cv::Mat Hm(3, 3, CV_64F, (void *)H), S = wrap(src), D = wrap(out);
        cv::warpPerspective(S, D, Hm, D.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
        return JM_OK;
    })
}

int jm_cv_warp_mad(const jm_image *a, const jm_image *b, const double H[9], double *mad, double *overlap)
{
    *mad = NAN, *overlap = 0;
    GUARD("warp agreement", {
        cv::Mat A, B, W, Hm(3, 3, CV_64F, (void *)H);
        wrap(a).convertTo(A, CV_32F);
        wrap(b).convertTo(B, CV_32F);
        /* W(x) = B(H x); -1 where H x falls outside b */
        cv::warpPerspective(B, W, Hm, A.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT, cv::Scalar(-1));
        std::vector<float> d;
        d.reserve((size_t)A.total());
        for (int y = 0; y < A.rows; y++) {
            const float *pa = A.ptr<float>(y), *pw = W.ptr<float>(y);
            for (int x = 0; x < A.cols; x++)
                if (pw[x] >= 0) d.push_back(std::fabs(pa[x] - pw[x]));
        }
        *overlap = (double)d.size() / (double)A.total();
        if (d.empty()) return JM_OK;
        std::nth_element(d.begin(), d.begin() + (long)(d.size() / 2), d.end());
        *mad = d[d.size() / 2];
        return JM_OK;
    })
}

int jm_cv_blur_down(const jm_image *g, double sigma, int factor, float **out, int *w, int *h)
{
    *out = NULL, *w = *h = 0;
    if (factor < 1) return jm_fail(JM_ERR_INTERNAL, "blur: factor %d", factor);
    GUARD("blur", {
        cv::Mat F, B, D;
        wrap(g).convertTo(F, CV_32F);
        cv::GaussianBlur(F, B, cv::Size(), sigma);
        const int dw = g->width / factor, dh = g->height / factor;
        cv::resize(B(cv::Rect(0, 0, dw * factor, dh * factor)), D, cv::Size(dw, dh), 0, 0, cv::INTER_AREA);
        float *o = (float *)malloc(sizeof(float) * (size_t)(dw ? dw : 1) * (size_t)(dh ? dh : 1));
        if (!o) return jm_nomem("blur");
        for (int y = 0; y < dh; y++) memcpy(o + (size_t)y * dw, D.ptr<float>(y), sizeof(float) * (size_t)dw);
        *out = o, *w = dw, *h = dh;
        return JM_OK;
    })
}

int jm_cv_ransac(const float *pa, const float *pb, int n, bool fundamental, double thr_px, double H[9], unsigned char *inl)
{
    GUARD("ransac", {
        if (n < (fundamental ? 8 : 4)) return jm_fail(JM_ERR_GEOMETRY, "ransac: %d point pairs are too few", n);
        std::vector<cv::Point2f> p0(n), p1(n);
        for (int i = 0; i < n; i++) p0[i] = cv::Point2f(pa[2 * i], pa[2 * i + 1]), p1[i] = cv::Point2f(pb[2 * i], pb[2 * i + 1]);
        std::vector<uchar> m;
        cv::Mat M = fundamental ? cv::findFundamentalMat(p0, p1, cv::FM_RANSAC, thr_px, 0.999, m)
                                : cv::findHomography(p0, p1, cv::RANSAC, thr_px, m, 4000, 0.999);
        if (M.rows != 3 || M.cols != 3) return jm_fail(JM_ERR_GEOMETRY, "ransac: no model fits the %d point pairs", n);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) H[3 * r + c] = M.at<double>(r, c);
        for (int i = 0; i < n; i++) inl[i] = m.empty() ? 0 : m[i];
        return JM_OK;
    })
}

int jm_cv_pnp(const double *X, const double *x, int n, const double K[9], double thr_px, double R[9], double t[3],
              unsigned char *inl, int *ninl)
{
    GUARD("pnp", {
        *ninl = 0;
        if (n < 6) return jm_fail(JM_ERR_GEOMETRY, "pnp: %d 2D-3D pairs are too few", n);
        std::vector<cv::Point3d> P(n);
        std::vector<cv::Point2d> p(n);
        for (int i = 0; i < n; i++) P[i] = cv::Point3d(X[3 * i], X[3 * i + 1], X[3 * i + 2]), p[i] = cv::Point2d(x[2 * i], x[2 * i + 1]);
        cv::Mat Km(3, 3, CV_64F, (void *)K), Rm(3, 3, CV_64F, R), guess, tguess = cv::Mat(3, 1, CV_64F, t).clone();
        cv::Rodrigues(Rm, guess);
        /* RANSAC from the given pose; when that pose's refinement keeps fewer than half the pairs
         * (once in 1800 frames of a generator walk it kept none), RANSAC again with SQPnP's
         * minimal solver and no guess; the pose with more inliers is kept */
        int best = -1;
        for (int attempt = 0; attempt < 2 && best < n / 2; attempt++) {
            cv::Mat rv = guess.clone(), tv = tguess.clone();
            std::vector<int> idx;
            if (!cv::solvePnPRansac(P, p, Km, cv::noArray(), rv, tv, attempt == 0, 200, (float)thr_px, 0.999, idx,
                                    attempt == 0 ? cv::SOLVEPNP_ITERATIVE : cv::SOLVEPNP_SQPNP) ||
                idx.size() < 6)
                continue;
            std::vector<cv::Point3d> Pi;
            std::vector<cv::Point2d> pi;
            for (int i : idx) Pi.push_back(P[i]), pi.push_back(p[i]);
            cv::solvePnPRefineLM(Pi, pi, Km, cv::noArray(), rv, tv);
            /* the inliers of the refined pose */
            std::vector<cv::Point2d> proj;
            cv::projectPoints(P, rv, tv, Km, cv::noArray(), proj);
            std::vector<unsigned char> in(n);
            int k = 0;
            for (int i = 0; i < n; i++) {
                double dx = proj[i].x - p[i].x, dy = proj[i].y - p[i].y;
                k += in[i] = dx * dx + dy * dy <= thr_px * thr_px;
            }
            if (k <= best) continue;
            best = k;
            cv::Mat Rn;
            cv::Rodrigues(rv, Rn);
            for (int q = 0; q < 9; q++) R[q] = Rn.at<double>(q / 3, q % 3);
            for (int q = 0; q < 3; q++) t[q] = tv.at<double>(q);
            memcpy(inl, in.data(), (size_t)n);
        }
        if (best < 0) return jm_fail(JM_ERR_GEOMETRY, "pnp: no pose fits the %d 2D-3D pairs", n);
        *ninl = best;
        return JM_OK;
    })
}
