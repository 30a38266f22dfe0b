/* io/png.c: PNG writing and plain-PNG reading over libdeflate, against libpng (what OpenCV, and
 * through it COLMAP, read and write PNGs with). */
#include "testutil.h"

#include "io/cv.h"
#include "io/fs.h"
#include "io/png.h"
#include "core/status.h"

#include <png.h>

static char tmp[64];

/* An image with every byte value in every channel, odd width (rows not 4-byte aligned). */
static void pattern(jm_image *im, int channels)
{
    assert_int_equal(jm_image_alloc(im, 257, 31, channels), 0);
    for (int y = 0; y < im->height; y++)
        for (size_t x = 0; x < im->stride; x++) im->data[(size_t)y * im->stride + x] = (unsigned char)(x * 7 + y * 13 + (x % 3) * 101);
}

static void test_round_trip(void **s)
{
    (void)s;
    char p[256];
    jm_test_tmpdir(tmp, sizeof tmp);
    static const int levels[] = {0, 1, 9};
    for (int c = 1; c <= 3; c += 2)
        for (int k = 0; k < 3; k++) {
            int level = levels[k];
            jm_image im, back;
            pattern(&im, c);
            snprintf(p, sizeof p, "%s/l%d_c%d.png", tmp, level, c);
            FILE *f = fopen(p, "wb");
            assert_non_null(f);
            assert_int_equal(jm_png_write(f, p, &im, level), 0);
            assert_int_equal(fclose(f), 0);
            assert_int_equal(jm_image_read(p, c, 0, &back), 0);
            assert_int_equal(back.width, im.width);
            assert_int_equal(back.height, im.height);
            assert_memory_equal(back.data, im.data, im.stride * (size_t)im.height);
            jm_image_free(&back);
            jm_image_free(&im);
        }
    /* jm_image_write (temp file, then rename): the same bytes back */
    jm_image im, back;
    pattern(&im, 3);
    snprintf(p, sizeof p, "%s/w.png", tmp);
    assert_int_equal(jm_image_write(p, &im), 0);
    assert_int_equal(jm_image_read(p, 3, 0, &back), 0);
    assert_memory_equal(back.data, im.data, im.stride * (size_t)im.height);
    jm_image_free(&back);
    jm_image_free(&im);
    assert_int_equal(jm_remove_tree(tmp), 0);
}

/* path decoded by libpng as OpenCV 4.6's PNG decoder asks it (grey from RGB with weights 0.299
 * and 0.587, grey repeated into BGR, BGR order); 0, or -1 when libpng refuses the file. */
static int libpng_read(const char *path, int channels, jm_image *out)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    unsigned char **rows = NULL;
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_read_struct(&png, &info, NULL), fclose(f), free(rows), jm_image_free(out);
        return -1;
    }
    png_init_io(png, f);
    png_read_info(png, info);
    const int type = png_get_color_type(png, info), w = (int)png_get_image_width(png, info), h = (int)png_get_image_height(png, info);
    if (channels == 1 && (type & PNG_COLOR_MASK_COLOR)) png_set_rgb_to_gray(png, 1, 0.299, 0.587);
    if (channels == 3 && !(type & PNG_COLOR_MASK_COLOR)) png_set_gray_to_rgb(png);
    if (channels == 3) png_set_bgr(png);
    png_set_strip_alpha(png), png_set_strip_16(png);
    png_set_interlace_handling(png);
    png_read_update_info(png, info);
    assert_int_equal(jm_image_alloc(out, w, h, channels), 0);
    rows = malloc(sizeof *rows * (size_t)h);
    for (int y = 0; y < h; y++) rows[y] = out->data + (size_t)y * out->stride;
    png_read_image(png, rows);
    png_read_end(png, NULL);
    png_destroy_read_struct(&png, &info, NULL);
    free(rows), fclose(f);
    return 0;
}

/* im written by libpng with every row filter it has (its heuristic picks all five on this
 * pattern), zlib level 6, interlaced or not. */
static void libpng_write(const char *path, const jm_image *im, int interlace)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    assert_int_equal(setjmp(png_jmpbuf(png)), 0);
    png_init_io(png, f);
    png_set_IHDR(png, info, (png_uint_32)im->width, (png_uint_32)im->height, 8, im->channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY,
                 interlace ? PNG_INTERLACE_ADAM7 : PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_ALL_FILTERS);
    png_set_compression_level(png, 6);
    png_write_info(png, info);
    if (im->channels == 3) png_set_bgr(png);
    unsigned char **rows = malloc(sizeof *rows * (size_t)im->height);
    for (int y = 0; y < im->height; y++) rows[y] = im->data + (size_t)y * im->stride;
    png_write_image(png, rows);
    png_write_end(png, info);
    png_destroy_write_struct(&png, &info);
    free(rows);
    assert_int_equal(fclose(f), 0);
}

/* A noisy pattern with smooth and sharp parts, so that libpng's filter heuristic uses them all. */
static void mixed(jm_image *im, int channels)
{
    assert_int_equal(jm_image_alloc(im, 203, 57, channels), 0);
    for (int y = 0; y < im->height; y++)
        for (size_t x = 0; x < im->stride; x++)
            im->data[(size_t)y * im->stride + x] = (unsigned char)(y < 20 ? x + 3 * y : y < 40 ? (x * x * 31 + y * 17) % 251 : (x / 9) * 40 + y);
}

static void assert_same(const jm_image *a, const jm_image *b)
{
    assert_int_equal(a->width, b->width);
    assert_int_equal(a->height, b->height);
    assert_int_equal(a->channels, b->channels);
    assert_memory_equal(a->data, b->data, a->stride * (size_t)a->height);
}

/* What we write, libpng reads as we do (both layouts, every level); what libpng writes with every
 * filter, we read as libpng does, in either number of channels; what is not plain (interlaced)
 * OpenCV reads; a damaged file is refused with OpenCV's error. */
static void test_libpng_agrees(void **s)
{
    (void)s;
    char p[256];
    jm_test_tmpdir(tmp, sizeof tmp);
    for (int c = 1; c <= 3; c += 2) {
        jm_image im, ours, theirs;
        mixed(&im, c);
        for (int level = 0; level <= 9; level += level ? 8 : 1) {
            snprintf(p, sizeof p, "%s/ours_%d_%d.png", tmp, c, level);
            FILE *f = fopen(p, "wb");
            assert_int_equal(jm_png_write(f, p, &im, level), 0);
            assert_int_equal(fclose(f), 0);
            for (int want = 1; want <= 3; want += 2) {
                assert_int_equal(libpng_read(p, want, &theirs), 0);
                assert_int_equal(jm_image_read(p, want, 0, &ours), 0);
                assert_same(&ours, &theirs);
                if (want == c) assert_same(&ours, &im);
                jm_image_free(&ours), jm_image_free(&theirs);
            }
        }
        for (int interlace = 0; interlace <= 1; interlace++) {
            snprintf(p, sizeof p, "%s/libpng_%d_%d.png", tmp, c, interlace);
            libpng_write(p, &im, interlace);
            for (int want = 1; want <= 3; want += 2) {
                int done;
                assert_int_equal(jm_png_read_plain(p, want, &ours, &done), 0);
                assert_int_equal(done, !interlace); /* an interlaced file is OpenCV's to read */
                jm_image_free(&ours);
                assert_int_equal(libpng_read(p, want, &theirs), 0);
                assert_int_equal(jm_image_read(p, want, 0, &ours), 0);
                assert_same(&ours, &theirs);
                if (want == c) assert_same(&ours, &im);
                jm_image_free(&ours), jm_image_free(&theirs);
            }
        }
        jm_image_free(&im);
    }
    /* one byte of the compressed rows changed: the CRC no longer holds, neither reader takes it */
    snprintf(p, sizeof p, "%s/ours_3_1.png", tmp);
    FILE *f = fopen(p, "r+b");
    assert_int_equal(fseek(f, 8 + 25 + 8 + 40, SEEK_SET), 0);
    int b = fgetc(f);
    assert_int_equal(fseek(f, 8 + 25 + 8 + 40, SEEK_SET), 0);
    fputc(b ^ 0x5a, f);
    assert_int_equal(fclose(f), 0);
    int done;
    jm_image im;
    assert_int_equal(jm_png_read_plain(p, 3, &im, &done), 0);
    assert_int_equal(done, 0);
    assert_null(im.data);
    assert_int_equal(jm_image_read(p, 3, 0, &im), JM_ERR_INPUT);
    assert_non_null(strstr(jm_last_error(), "ours_3_1.png: cannot decode image (corrupt or unsupported format)"));
    assert_int_equal(jm_remove_tree(tmp), 0);
}

/* The first two bytes of path's compressed data (its zlib header). */
static int zlib_header(const char *path)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    unsigned char b[8 + 25 + 10];
    assert_int_equal(fread(b, 1, sizeof b, f), sizeof b);
    fclose(f);
    assert_memory_equal(b + 8 + 25 + 4, "IDAT", 4);
    return b[8 + 25 + 8] << 8 | b[8 + 25 + 9];
}

/* Grey masks go straight from their runs into DEFLATE (zlib header 78 01; libdeflate's is 78 5e):
 * every run length from 1 to 600 (every length code and the 258-byte repeat), every byte value
 * (3-, 10- and 11-bit literals), runs across rows, an empty and a full frame, a one-pixel image;
 * libpng (zlib) and we read each back exactly. A grey image that is no mask (its runs' stream
 * would be over an eighth of its bytes) goes through libdeflate. */
static void test_mask_runs(void **s)
{
    (void)s;
    char p[256];
    jm_test_tmpdir(tmp, sizeof tmp);
    static const int size[][2] = {{1920, 1080}, {1920, 1080}, {1920, 1080}, {613, 97}, {1, 1}, {1, 3000}, {257, 31}};
    for (int k = 0; k < 7; k++) {
        jm_image im, ours, theirs;
        assert_int_equal(jm_image_alloc(&im, size[k][0], size[k][1], 1), 0);
        const size_t n = (size_t)im.width * im.height;
        if (k == 1) memset(im.data, 255, n);
        for (size_t q = 0, run = 1, v = 0; k == 2 && q < n; run = run % 600 + 1, v = (v + 1) % 256) /* runs of 1..600 of every value */
            for (size_t r = 0; r < run && q < n; r++) im.data[q++] = (unsigned char)(v % 3 ? (v % 2 ? 255 : 0) : v);
        for (size_t q = 0; k == 3 && q < n; q++) im.data[q] = (unsigned char)((q / 37) % 2 ? 255 : 0);
        for (size_t q = 0; k == 5 && q < n; q++) im.data[q] = (unsigned char)(q % 70 < 3 ? 255 : 0);
        if (k == 6) jm_image_free(&im), pattern(&im, 1);
        snprintf(p, sizeof p, "%s/mask_%d.png", tmp, k);
        assert_int_equal(jm_image_write(p, &im), 0);
        const int h = zlib_header(p);
        if (k == 6 || k == 4) assert_int_equal(h, 0x785e); /* no mask; a stream longer than its 2 bytes */
        else assert_int_equal(h, 0x7801);
        assert_int_equal(libpng_read(p, 1, &theirs), 0);
        assert_same(&theirs, &im);
        assert_int_equal(jm_image_read(p, 1, 0, &ours), 0);
        assert_same(&ours, &im);
        jm_image_free(&ours), jm_image_free(&theirs), jm_image_free(&im);
    }
    assert_int_equal(jm_remove_tree(tmp), 0);
}

/* Lucas-Kanade between built pyramids tracks exactly as between the images (a textured image and
 * itself moved by (3.4, -2.7) px), at 3 levels and at 1 from the same pyramids. */
static void test_flow_pyramids(void **s)
{
    (void)s;
    enum { W = 320, H = 240, NP = 60 };
    jm_image a, b;
    assert_int_equal(jm_image_alloc(&a, W, H, 1), 0);
    assert_int_equal(jm_image_alloc(&b, W, H, 1), 0);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            const double u = x - 3.4, v = y + 2.7;
            a.data[y * W + x] = (unsigned char)(128 + 60 * sin(x * 0.21) * cos(y * 0.17) + 40 * sin((x + 2 * y) * 0.05));
            b.data[y * W + x] = (unsigned char)(128 + 60 * sin(u * 0.21) * cos(v * 0.17) + 40 * sin((u + 2 * v) * 0.05));
        }
    float pa[2 * NP], p1[2 * NP], p2[2 * NP];
    unsigned char ok1[NP], ok2[NP];
    for (int i = 0; i < NP; i++) pa[2 * i] = 30.0f + (float)(i % 10) * 26, pa[2 * i + 1] = 30.0f + (float)(i / 10) * 33;
    jm_flow_pyr *A, *B;
    assert_int_equal(jm_cv_flow_pyr(&a, 3, &A), 0);
    assert_int_equal(jm_cv_flow_pyr(&b, 3, &B), 0);
    for (int levels = 3; levels >= 1; levels -= 2) {
        assert_int_equal(jm_cv_flow(&a, &b, pa, NP, p1, false, levels, 0.5, ok1), 0);
        assert_int_equal(jm_cv_flow_pyrs(A, B, pa, NP, p2, false, levels, 0.5, ok2), 0);
        assert_memory_equal(p1, p2, sizeof p1);
        assert_memory_equal(ok1, ok2, sizeof ok1);
        int good = 0;
        for (int i = 0; i < NP; i++) good += ok1[i] && fabs(p1[2 * i] - pa[2 * i] - 3.4) < 0.1 && fabs(p1[2 * i + 1] - pa[2 * i + 1] + 2.7) < 0.1;
        assert_true(good >= NP * 3 / 4);
    }
    jm_cv_flow_pyr_free(A), jm_cv_flow_pyr_free(B);
    jm_image_free(&a), jm_image_free(&b);
}

/* A full device: JM_ERR_IO and a message naming the file. */
static void test_write_error(void **s)
{
    (void)s;
    jm_image im;
    pattern(&im, 3);
    FILE *f = fopen("/dev/full", "wb");
    if (!f) jm_test_skip("/dev/full cannot be opened");
    assert_int_equal(jm_png_write(f, "/dev/full", &im, 0), JM_ERR_IO);
    fclose(f);
    assert_non_null(strstr(jm_last_error(), "/dev/full: cannot write PNG: "));
    jm_image_free(&im);
}

/* jm_cv_dilate_disc against the definition: a pixel is set iff some set pixel's centre lies
 * within the radius of its centre; at the border, and with an empty mask. */
static void test_dilate_disc(void **s)
{
    (void)s;
    jm_image m;
    enum { W = 61, H = 47 };
    static const int set[][2] = {{30, 20}, {0, 0}, {60, 46}, {45, 10}, {31, 20}};
    static const double radii[] = {0.5, 1, 3.2, 7, 12.5};
    for (size_t r = 0; r < sizeof radii / sizeof *radii; r++) {
        assert_int_equal(jm_image_alloc(&m, W, H, 1), 0);
        for (size_t k = 0; k < sizeof set / sizeof *set; k++) m.data[set[k][1] * W + set[k][0]] = 255;
        assert_int_equal(jm_cv_dilate_disc(&m, radii[r]), 0);
        long on = 0;
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++) {
                int want = 0;
                for (size_t k = 0; k < sizeof set / sizeof *set; k++) {
                    double dx = x - set[k][0], dy = y - set[k][1];
                    want |= dx * dx + dy * dy <= radii[r] * radii[r];
                }
                if (m.data[y * W + x] != (want ? 255 : 0)) fail_msg("radius %g: pixel (%d, %d) is %d", radii[r], x, y, m.data[y * W + x]);
                on += want;
            }
        assert_true(on >= 5);
        jm_image_free(&m);
    }
    assert_int_equal(jm_image_alloc(&m, W, H, 1), 0); /* nothing set: nothing to grow */
    assert_int_equal(jm_cv_dilate_disc(&m, 10), 0);
    for (int q = 0; q < W * H; q++) assert_int_equal(m.data[q], 0);
    jm_image_free(&m);
}

/* jm_cv_pnp on a plane's points (a fifth of them outliers) from a pose guess that is far off (the
 * camera turned half a turn about its axis): the pose is found all the same, every inlier flagged. */
static void test_pnp_bad_guess(void **s)
{
    (void)s;
    enum { NP = 400 };
    static double X[3 * NP], x[2 * NP];
    const double K[9] = {500, 0, 320, 0, 500, 240, 0, 0, 1};
    /* camera 1.5 above z = 0, looking down and tilted by 20 degrees about x */
    const double a = 20 * M_PI / 180, Rt[9] = {1, 0, 0, 0, -cos(a), -sin(a), 0, sin(a), -cos(a)}, C[3] = {0.1, -0.5, 1.5};
    double tt[3];
    for (int r = 0; r < 3; r++) tt[r] = -(Rt[3 * r] * C[0] + Rt[3 * r + 1] * C[1] + Rt[3 * r + 2] * C[2]);
    unsigned long long st = 7;
    for (int i = 0; i < NP; i++) {
        st = st * 6364136223846793005ULL + 1442695040888963407ULL;
        X[3 * i] = -0.8 + 1.6 * (double)(i % 20) / 19, X[3 * i + 1] = -1.0 + 1.4 * (double)(i / 20) / 19, X[3 * i + 2] = 0;
        double Xc[3];
        for (int r = 0; r < 3; r++) Xc[r] = Rt[3 * r] * X[3 * i] + Rt[3 * r + 1] * X[3 * i + 1] + Rt[3 * r + 2] * X[3 * i + 2] + tt[r];
        x[2 * i] = K[0] * Xc[0] / Xc[2] + K[2], x[2 * i + 1] = K[4] * Xc[1] / Xc[2] + K[5];
        if (i % 5 == 0) x[2 * i] += 40 + (double)(st >> 40) / (1 << 24) * 100, x[2 * i + 1] -= 30; /* outliers */
    }
    double R[9] = {-1, 0, 0, 0, cos(a), sin(a), 0, sin(a), -cos(a)}, t[3] = {-tt[0], -tt[1], tt[2]};
    unsigned char inl[NP];
    int ninl;
    assert_int_equal(jm_cv_pnp(X, x, NP, K, 2.0, R, t, inl, &ninl), 0);
    double worst = 0;
    for (int k = 0; k < 9; k++) worst = fmax(worst, fabs(R[k] - Rt[k]));
    for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(t[k] - tt[k]));
    print_message("pnp from a half-turned guess: %d of %d inliers, worst pose difference %.2e\n", ninl, NP, worst);
    assert_int_equal(ninl, NP - NP / 5);
    for (int i = 0; i < NP; i++) assert_int_equal(inl[i], i % 5 != 0);
    assert_true(worst < 1e-5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_libpng_agrees),
        cmocka_unit_test(test_pnp_bad_guess),
        cmocka_unit_test(test_dilate_disc),
        cmocka_unit_test(test_mask_runs),
        cmocka_unit_test(test_flow_pyramids),
        cmocka_unit_test(test_write_error),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
