/* Phone video as it comes (issue 18), made by the real ffmpeg: a variable frame rate with
 * B-frames (each frame's time is the stream's own timestamp, the last ones too, which OpenCV 4.6
 * reports as 0), a portrait clip (rotation tag: frames come out upright, pixel for pixel), a 10-bit
 * stream (decoded with a warning), HDR ones (PQ and HLG: linear light), the frames as JPEGs
 * (frames.video_images = jpg) and the lens an iPhone names in its metadata. */
#include "testutil.h"

#include "io/cv.h"
#include "io/exr.h"
#include "io/fs.h"
#include "io/image.h"
#include "io/srgb.h"
#include "io/stream.h"
#include "synth_hdr.h"

#include <jansson.h>
#include <math.h>
#include <sys/stat.h>
#include <stdlib.h>

static char tmp[256];
static char err[8192];

JM_TEST_TMPDIR_FIXTURES(tmp)

/* 20 frames of ffmpeg's test pattern at 320x240, 10 fps for 0.8 s then 25 fps, with B-frames. */
#define VFR_ARGS                                                                                                              \
    "-f lavfi -i testsrc=size=320x240:rate=100 -frames:v 20 -vf \"setpts='if(lt(N,8),N*10,80+(N-8)*4)'\" -fps_mode passthrough " \
    "-video_track_timescale 1000 -c:v libx264 -bf 3"
static double vfr_time(int i) { return i < 8 ? 0.1 * i : 0.8 + 0.04 * (i - 8); }

static void need_ffmpeg(void)
{
    if (system("command -v ffmpeg > /dev/null") != 0) jm_test_skip("ffmpeg is not installed");
}

static void ffmpeg(const char *args, const char *out)
{
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "ffmpeg -loglevel error -y %s %s", args, out);
    assert_int_equal(system(cmd), 0);
}

/* jolimas run VIDEO -o WS --until frames, every frame kept, written as format (frames.video_images);
 * returns the exit code. */
static int frames_as(const char *video, const char *ws, const char *format)
{
    char a[2048];
    snprintf(a, sizeof a, "run %s -o %s --until frames -q --set frames.duplicate_diff=0 --set frames.video_images=%s", video, ws, format);
    return jm_test_jolimas(tmp, NULL, a, err, sizeof err);
}

/* The same, as PNG: the decoded frames themselves, pixel for pixel. */
static int frames_of(const char *video, const char *ws) { return frames_as(video, ws, "png"); }

static json_t *frames_json(const char *ws)
{
    char p[1024];
    snprintf(p, sizeof p, "%s/frames.json", ws);
    json_t *j = json_load_file(p, 0, NULL);
    assert_non_null(j);
    return j;
}

static void test_variable_frame_rate(void **s)
{
    (void)s;
    need_ffmpeg();
    char v[512], ws[512];
    snprintf(v, sizeof v, "%s/vfr.mp4", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    ffmpeg(VFR_ARGS " -pix_fmt yuv420p", v);
    assert_int_equal(frames_of(v, ws), 0);
    assert_string_equal(err, "");
    json_t *j = frames_json(ws), *fr = json_object_get(j, "frames");
    assert_string_equal(json_string_value(json_object_get(j, "times")), "stream");
    assert_int_equal(json_array_size(fr), 20);
    for (size_t i = 0; i < 20; i++) {
        const json_t *o = json_array_get(fr, i);
        const int si = (int)json_integer_value(json_object_get(o, "source_index"));
        assert_int_equal(si, (int)i);
        assert_near(json_real_value(json_object_get(o, "time")), vfr_time(si), 1e-9);
    }
    json_decref(j);
}

/* frames.stride = 3: every third frame of the 20 (source frames 0, 3, ... 18) with its own time,
 * keyframes among them marked; frames that are not keyframes are frames all the same. */
static void test_stride(void **s)
{
    (void)s;
    need_ffmpeg();
    char v[512], ws[512], a[2048];
    snprintf(v, sizeof v, "%s/vfr.mp4", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    ffmpeg(VFR_ARGS " -pix_fmt yuv420p", v);
    snprintf(a, sizeof a, "run %s -o %s --until frames -q --set frames.duplicate_diff=0 --set frames.stride=3 --set frames.target_count=3", v, ws);
    assert_int_equal(jm_test_jolimas(tmp, NULL, a, err, sizeof err), 0);
    json_t *j = frames_json(ws), *fr = json_object_get(j, "frames");
    assert_int_equal(json_array_size(fr), 7);
    int keys = 0;
    for (size_t i = 0; i < 7; i++) {
        const json_t *o = json_array_get(fr, i);
        const int si = (int)json_integer_value(json_object_get(o, "source_index"));
        assert_int_equal(si, 3 * (int)i);
        assert_near(json_real_value(json_object_get(o, "time")), vfr_time(si), 1e-9);
        assert_true(json_is_boolean(json_object_get(o, "key")));
        keys += json_is_true(json_object_get(o, "key"));
    }
    assert_int_equal(keys, 4); /* target_count 3 over 7 frames: windows of 2, the sharpest of each of the 4 */
    json_decref(j);
}

/* images/name of workspace wr is that of ws (w x h) turned 90 degrees clockwise, pixel for pixel:
 * turned(x, y) = up(y, h - 1 - x). */
static void assert_turned(const char *ws, const char *wr, const char *name, int w, int h)
{
    char p[1024], q[1024];
    jm_image up, turned;
    snprintf(p, sizeof p, "%s/images/%s", ws, name);
    snprintf(q, sizeof q, "%s/images/%s", wr, name);
    assert_int_equal(jm_image_read(p, 3, 0, &up), 0);
    assert_int_equal(jm_image_read(q, 3, 0, &turned), 0);
    assert_int_equal(up.width, w);
    assert_int_equal(up.height, h);
    assert_int_equal(turned.width, h);
    assert_int_equal(turned.height, w);
    long bad = 0;
    for (int y = 0; y < turned.height; y++)
        for (int x = 0; x < turned.width; x++)
            for (int c = 0; c < 3; c++)
                bad += turned.data[(size_t)y * turned.stride + 3 * x + c] != up.data[(size_t)(up.height - 1 - x) * up.stride + 3 * y + c];
    assert_int_equal(bad, 0);
    jm_image_free(&up), jm_image_free(&turned);
}

/* The same stream with a rotation tag (a remux: the same coded frames): the frames are the
 * untagged ones turned 90 degrees clockwise, exactly, with the same times. */
static void test_rotated(void **s)
{
    (void)s;
    need_ffmpeg();
    char v[512], r[512], ws[512], wr[512], a[2048];
    snprintf(v, sizeof v, "%s/vfr.mp4", tmp);
    snprintf(r, sizeof r, "%s/portrait.mp4", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(wr, sizeof wr, "%s/wr", tmp);
    ffmpeg(VFR_ARGS " -pix_fmt yuv420p", v);
    snprintf(a, sizeof a, "-i %s -c copy -metadata:s:v:0 rotate=90", v);
    ffmpeg(a, r);
    assert_int_equal(frames_of(v, ws), 0);
    assert_int_equal(frames_of(r, wr), 0);
    json_t *j = frames_json(wr), *fr = json_object_get(j, "frames");
    assert_int_equal((int)json_integer_value(json_object_get(j, "rotation")), 90);
    assert_int_equal(json_array_size(fr), 20);
    for (size_t i = 0; i < 20; i++) {
        const json_t *o = json_array_get(fr, i);
        assert_near(json_real_value(json_object_get(o, "time")), vfr_time((int)i), 1e-9);
        assert_turned(ws, wr, json_string_value(json_object_get(o, "name")), 320, 240);
    }
    json_decref(j);
}

/* Issue 38: with frames.video_images = jpg a video's frames are JPEG files named .jpg, the
 * decoded frames' size, on average within 3 levels of them (ffmpeg's test pattern: sharp coloured
 * edges, the worst case; 0.6 on the generator's walk) and smaller than the PNGs of the default
 * (87 % of them on this clip, 24 % on bench_video's 1920 x 1080 walk). */
static void test_jpeg_frames(void **s)
{
    (void)s;
    need_ffmpeg();
    char v[512], wj[512], wp[512];
    snprintf(v, sizeof v, "%s/vfr.mp4", tmp);
    snprintf(wj, sizeof wj, "%s/wj", tmp);
    snprintf(wp, sizeof wp, "%s/wp", tmp);
    ffmpeg(VFR_ARGS " -pix_fmt yuv420p", v);
    assert_int_equal(frames_as(v, wj, "jpg"), 0);
    assert_int_equal(frames_of(v, wp), 0);
    json_t *jj = frames_json(wj), *jp = frames_json(wp);
    const json_t *fj = json_object_get(jj, "frames"), *fp = json_object_get(jp, "frames");
    assert_int_equal(json_array_size(fj), 20);
    assert_int_equal(json_array_size(fp), 20);
    double sum = 0, n = 0, bytes[2] = {0, 0};
    for (size_t i = 0; i < 20; i++) {
        char pj[1024], pp[1024];
        const char *nj = json_string_value(json_object_get(json_array_get(fj, i), "name"));
        const char *np = json_string_value(json_object_get(json_array_get(fp, i), "name"));
        assert_non_null(strstr(nj, ".jpg"));
        assert_non_null(strstr(np, ".png"));
        snprintf(pj, sizeof pj, "%s/images/%s", wj, nj);
        snprintf(pp, sizeof pp, "%s/images/%s", wp, np);
        unsigned char magic[2] = {0, 0};
        FILE *f = fopen(pj, "rb");
        assert_non_null(f);
        assert_int_equal(fread(magic, 1, 2, f), 2);
        fclose(f);
        assert_true(magic[0] == 0xFF && magic[1] == 0xD8); /* a JPEG's start of image */
        jm_image ij, ip;
        assert_int_equal(jm_image_read(pj, 3, 0, &ij), 0);
        assert_int_equal(jm_image_read(pp, 3, 0, &ip), 0);
        assert_int_equal(ij.width, ip.width);
        assert_int_equal(ij.height, ip.height);
        for (int y = 0; y < ij.height; y++)
            for (int x = 0; x < 3 * ij.width; x++) sum += fabs((double)ij.data[(size_t)y * ij.stride + x] - ip.data[(size_t)y * ip.stride + x]), n++;
        struct stat sj, sp;
        assert_int_equal(stat(pj, &sj), 0);
        assert_int_equal(stat(pp, &sp), 0);
        bytes[0] += (double)sj.st_size, bytes[1] += (double)sp.st_size;
        jm_image_free(&ij), jm_image_free(&ip);
    }
    print_message("JPEG frames: %.2f levels from the PNG's on average; %.0f%% of their size\n", sum / n, 100 * bytes[0] / bytes[1]);
    assert_true(sum / n < 3.0);
    assert_true(bytes[0] < bytes[1]);
    json_decref(jj), json_decref(jp);
}

static void test_ten_bit(void **s)
{
    (void)s;
    need_ffmpeg();
    char v[512], ws[512], want[2048];
    snprintf(v, sizeof v, "%s/ten.mp4", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    ffmpeg(VFR_ARGS " -pix_fmt yuv420p10le", v);
    assert_int_equal(frames_of(v, ws), 0);
    snprintf(want, sizeof want, "jolimas: warning: frames: %s is 10-bit video (yuv420p10le): its frames are decoded to 8 bits per channel\n", v);
    assert_string_equal(err, want);
    json_t *j = frames_json(ws);
    assert_int_equal(json_array_size(json_object_get(j, "frames")), 20);
    assert_string_equal(json_string_value(json_object_get(j, "pix_fmt")), "yuv420p10le");
    assert_null(json_object_get(j, "hdr"));
    json_decref(j);
}

/* HDR test clips (issue 36), made from radiances we know rather than by another decoder
 * (tests/synth_hdr.h): 64x48 frames of 8x8 patches, each a flat BT.709 colour in reference whites,
 * up to 3 of them, above what SDR can hold. */
#define HW 64
#define HH 48
static void patch_radiance(int px, int py, int f, int pq, double L[3])
{
    static const double grey[6] = {0.02, 0.1, 0.3, 0.7, 1.5, 3.0};
    if (px == 7 && py == 5) { /* a lamp's core: far above the frames' clip (HLG's signal ends at 3.77) */
        L[0] = L[1] = L[2] = pq ? 20 : 3.7;
    } else if (py < 3) { /* rows of greys, shifting with the frame */
        const double g = grey[(px + py + f) % 6];
        L[0] = L[1] = L[2] = g;
    } else { /* colours well inside BT.709 */
        static const double c[8][3] = {{0.8, 0.2, 0.1}, {0.1, 0.6, 0.2}, {0.15, 0.2, 0.9}, {1.2, 1.1, 0.3}, {0.4, 0.05, 0.5}, {0.05, 0.4, 0.45}, {2.0, 0.6, 0.3}, {0.25, 0.25, 0.25}};
        for (int k = 0; k < 3; k++) L[k] = c[(px + f) % 8][k];
    }
}

/* frames of the patches, encoded losslessly with the transfer's tags */
static void hdr_clip(const char *path, int pq, int frames)
{
    char raw[512], a[2048];
    snprintf(raw, sizeof raw, "%s/hdr.yuv", tmp);
    FILE *out = fopen(raw, "wb");
    assert_non_null(out);
    for (int f = 0; f < frames; f++) {
        static double rgb[HH * HW * 3];
        static uint16_t yuv[HH * HW * 3 / 2];
        for (int y = 0; y < HH; y++)
            for (int x = 0; x < HW; x++) patch_radiance(x / 8, y / 8, f, pq, rgb + 3 * (y * HW + x));
        jm_synth_hdr_yuv(rgb, HW, HH, pq, yuv);
        assert_int_equal(fwrite(yuv, sizeof yuv, 1, out), 1);
    }
    fclose(out);
    snprintf(a, sizeof a,
             "-f rawvideo -pix_fmt yuv420p10le -s %dx%d -r 10 -i %s -c:v libx265 -x265-params lossless=1:log-level=error -pix_fmt yuv420p10le "
             "-color_trc %s -color_primaries bt2020 -colorspace bt2020nc -color_range tv",
             HW, HH, raw, pq ? "smpte2084" : "arib-std-b67");
    ffmpeg(a, path);
}

/* HDR video is decoded to linear light, not refused: every patch's radiance (away from patch edges,
 * where 4:2:0 chroma mixes two patches) comes back within 1.5 % + 0.002 reference whites (the 8-bit
 * frames' steps) after the frames' exposure, which keeps a highlight's outline on the brightest
 * surfaces (3 reference whites here, 1/6 of the pixels) below white: the patches at 1.5 and 3
 * reference whites that SDR would clip keep their radiance. A lamp's core beyond that clips in the
 * 8-bit frames at 1 / exposure, and with export.exr_plate images_linear/ keeps it whole, 20
 * reference whites (PQ) too, every patch within 2 % + 0.002 (a 10-bit PQ code is 1.1 % of
 * radiance, and a channel adds chroma's step to luma's; HALF is within 0.05 %). A portrait tag
 * turns the frames as for SDR. */
static void test_hdr(void **s)
{
    (void)s;
    need_ffmpeg();
    for (int pq = 0; pq <= 1; pq++) {
        char v[512], r[512], ws[512], wr[512], a[1024];
        snprintf(v, sizeof v, "%s/%s.mp4", tmp, pq ? "pq" : "hlg");
        snprintf(r, sizeof r, "%s/%s_portrait.mp4", tmp, pq ? "pq" : "hlg");
        snprintf(ws, sizeof ws, "%s/w%d", tmp, pq);
        snprintf(wr, sizeof wr, "%s/wr%d", tmp, pq);
        hdr_clip(v, pq, 6);
        snprintf(a, sizeof a, "run %s -o %s --until frames -q --set frames.duplicate_diff=0 --set export.exr_plate=true", v, ws);
        assert_int_equal(jm_test_jolimas(tmp, NULL, a, err, sizeof err), 0);
        assert_string_equal(err, "");
        json_t *j = frames_json(ws), *h = json_object_get(j, "hdr"), *fr = json_object_get(j, "frames");
        assert_non_null(h);
        assert_string_equal(json_string_value(json_object_get(h, "transfer")), pq ? "smpte2084" : "arib-std-b67");
        const double level = json_real_value(json_object_get(h, "bright_level")), e = json_real_value(json_object_get(h, "exposure"));
        assert_true(fabs(level - 3.0) < 0.01 * 3.0);
        assert_true(fabs(e * (level + 0.5) - 0.95) < 1e-9); /* a highlight's outline on the brightest patches at 0.95 of white */
        assert_int_equal(json_array_size(fr), 6);
        double worst = 0, worst_lin = 0;
        for (int f = 0; f < 6; f++) {
            char p[1024], q[1024];
            const char *name = json_string_value(json_object_get(json_array_get(fr, f), "name"));
            jm_image im;
            jm_exr_image lin;
            snprintf(p, sizeof p, "%s/images/%s", ws, name);
            snprintf(q, sizeof q, "%s/images_linear/%.*s.exr", ws, (int)(strrchr(name, '.') - name), name);
            assert_int_equal(jm_image_read(p, 3, 0, &im), 0);
            assert_int_equal(jm_exr_read(q, 0, &lin), 0);
            assert_int_equal(im.width, HW);
            assert_int_equal(im.height, HH);
            assert_int_equal(lin.width, HW);
            assert_int_equal(lin.height, HH);
            const float *ch[3] = {jm_exr_channel(&lin, "R"), jm_exr_channel(&lin, "G"), jm_exr_channel(&lin, "B")};
            assert_true(ch[0] && ch[1] && ch[2]);
            for (int y = 0; y < HH; y++)
                for (int x = 0; x < HW; x++) {
                    if (x % 8 < 2 || x % 8 > 5 || y % 8 < 2 || y % 8 > 5) continue;
                    double L[3];
                    patch_radiance(x / 8, y / 8, f, pq, L);
                    for (int k = 0; k < 3; k++) { /* the 8-bit frame clips at 1 / e, the linear one does not */
                        const double got = jm_srgb_to_linear(im.data[(size_t)y * im.stride + 3 * x + 2 - k]) / e, want = fmin(L[k], 1 / e);
                        const double bad = fabs(got - want) / (0.015 * want + 0.002 / e), bl = fabs(ch[k][y * HW + x] - L[k]) / (0.02 * L[k] + 0.002);
                        if (bad > worst) worst = bad;
                        if (bl > worst_lin) worst_lin = bl;
                    }
                }
            jm_image_free(&im);
            jm_exr_free(&lin);
        }
        print_message("%s: exposure %.4f, worst patch error %.2f of its tolerance (%.2f in images_linear/, the %g patch too)\n", pq ? "PQ" : "HLG", e,
                      worst, worst_lin, pq ? 20 : 3.7);
        assert_true(worst <= 1);
        assert_true(worst_lin <= 1);
        json_decref(j);
        /* the portrait copy: the same frames turned 90 degrees clockwise */
        snprintf(a, sizeof a, "-i %s -c copy -metadata:s:v:0 rotate=90", v);
        ffmpeg(a, r);
        assert_int_equal(frames_of(r, wr), 0);
        j = frames_json(wr);
        assert_int_equal((int)json_integer_value(json_object_get(j, "rotation")), 90);
        assert_turned(ws, wr, "frame_000003.png", HW, HH);
        json_decref(j);
    }
}

/* Issue 36: the 35 mm equivalent focal length an iPhone records (QuickTime key, "26" or
 * "50.00mm") is read into frames.json; a value that is no length is ignored, as is a clip without. */
static void test_lens_metadata(void **s)
{
    (void)s;
    need_ffmpeg();
    const char *vals[] = {"26", "50.00mm", "wide", "0", NULL};
    const double want[] = {26, 50, 0, 0, 0};
    for (int k = 0; k < 5; k++) {
        char v[512], ws[512], a[1024];
        snprintf(v, sizeof v, "%s/lens%d.mp4", tmp, k);
        snprintf(ws, sizeof ws, "%s/wl%d", tmp, k);
        if (vals[k])
            snprintf(a, sizeof a, "-f lavfi -i testsrc=size=320x240:rate=10 -frames:v 5 -c:v libx264 -movflags use_metadata_tags -metadata " JM_FOCAL_35MM_KEY "=%s", vals[k]);
        else
            snprintf(a, sizeof a, "-f lavfi -i testsrc=size=320x240:rate=10 -frames:v 5 -c:v libx264");
        ffmpeg(a, v);
        jm_stream_info st;
        assert_int_equal(jm_stream_probe(v, &st), 0);
        assert_true(st.focal_35mm == want[k]);
        jm_stream_info_free(&st);
        assert_int_equal(frames_of(v, ws), 0);
        json_t *j = frames_json(ws), *f = json_object_get(j, "focal_35mm");
        if (want[k] > 0) assert_true(json_real_value(f) == want[k]);
        else assert_null(f);
        json_decref(j);
    }
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test_setup_teardown(test_variable_frame_rate, setup, teardown),
                                       cmocka_unit_test_setup_teardown(test_rotated, setup, teardown),
                                       cmocka_unit_test_setup_teardown(test_stride, setup, teardown),
                                       cmocka_unit_test_setup_teardown(test_jpeg_frames, setup, teardown),
                                       cmocka_unit_test_setup_teardown(test_ten_bit, setup, teardown),
                                       cmocka_unit_test_setup_teardown(test_hdr, setup, teardown),
                                       cmocka_unit_test_setup_teardown(test_lens_metadata, setup, teardown)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
