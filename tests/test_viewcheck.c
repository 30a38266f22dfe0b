/* sfm/viewcheck on the generator's brick floor (2 boxes, 30 frames): the true model passes; the
 * same model with one period slip injected (every camera from frame 16 on moved by one brick,
 * 14 cm, along the bricks' rows: each of those frames sees the bricks where the model expects
 * them, the boxes, the shading and the highlight 70 px off) fails it, at the pair that spans the
 * slip; and jolimas run, given either model (--colmap), passes on the first and stops with exit 4
 * and one line naming the check on the second. No COLMAP is run. */
#include "testutil.h"

#include "core/numeric.h"
#include "core/status.h"
#include "io/fs.h"
#include "sfm/colmap_model.h"
#include "sfm/viewcheck.h"
#include "synth_scene.h"

static char tmp[256], cap[512], slipped[512];

#define SLIP_FROM 16 /* 1-based: the first frame of the slipped part */

static int setup(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    snprintf(cap, sizeof cap, "%s/bricks", tmp);
    snprintf(slipped, sizeof slipped, "%s/slipped", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.bricks = 1, o.boxes = 2;
    if (jm_synth_render(&o, cap)) return -1;
    /* the slip: camera centres of frames SLIP_FROM.. moved by one brick along x, t' = t - R d */
    char gt[600];
    snprintf(gt, sizeof gt, "%s/gt", cap);
    jm_colmap_model m;
    if (jm_colmap_read(gt, &m)) return -1;
    const double d[3] = {0.14, 0, 0};
    for (size_t i = 0; i < m.nimages; i++) {
        int f;
        if (sscanf(m.images[i].name, "frame_%d", &f) != 1 || f < SLIP_FROM) continue;
        double R[9];
        jm_quat_to_R(m.images[i].q, R);
        for (int r = 0; r < 3; r++) m.images[i].t[r] -= R[3 * r] * d[0] + R[3 * r + 1] * d[1] + R[3 * r + 2] * d[2];
    }
    int rc = jm_mkdir_p(slipped) || jm_colmap_write_text(slipped, &m);
    jm_colmap_free(&m);
    return rc ? -1 : 0;
}

static int teardown(void **s)
{
    (void)s;
    jm_remove_tree(tmp);
    return 0;
}

static void check(const char *model, jm_view_check *c)
{
    char images[600];
    snprintf(images, sizeof images, "%s/images", cap);
    jm_colmap_model m;
    assert_int_equal(jm_colmap_read(model, &m), 0);
    jm_plane z0 = {{0, 0, 1}, 0, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0, 0, 0};
    assert_int_equal(jm_view_check_run(&m, &z0, images, c), 0);
    jm_colmap_free(&m);
    print_message("%s: %zu of %zu pairs disagree; the worst %s and %s: (%.0f, %.0f) px, median difference %.3f against %.3f, better over %.0f%%\n",
                  model, c->disagree, c->pairs, c->worst.a, c->worst.b, c->worst.offset_px[0], c->worst.offset_px[1], c->worst.mad, c->worst.mad0,
                  100 * c->worst.better_share);
}

static void test_truth_passes_slip_fails(void **s)
{
    (void)s;
    char gt[600];
    snprintf(gt, sizeof gt, "%s/gt", cap);
    jm_view_check c;
    check(gt, &c);
    assert_true(c.pairs >= 20);
    assert_int_equal(c.disagree, 0);
    check(slipped, &c);
    assert_true(c.disagree >= 1);
    /* the worst pair spans the slip, and the true alignment is about a brick (70 px) away */
    int fa, fb;
    assert_int_equal(sscanf(c.worst.a, "frame_%d", &fa), 1);
    assert_int_equal(sscanf(c.worst.b, "frame_%d", &fb), 1);
    assert_true((fa < SLIP_FROM) != (fb < SLIP_FROM));
    double off = hypot(c.worst.offset_px[0], c.worst.offset_px[1]);
    assert_true(off > 40 && off < 100);
    assert_true(c.worst.mad < 0.5 * c.worst.mad0);
}

static void test_run_refuses_slipped_model(void **s)
{
    (void)s;
    char args[2048], err[4096], ws[600], gt[600];
    snprintf(gt, sizeof gt, "%s/gt", cap);
    snprintf(ws, sizeof ws, "%s/ws_true", tmp);
    snprintf(args, sizeof args, "run %s/images --colmap %s -o %s --until plane -q", cap, gt, ws);
    int ec = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (ec != 0) fail_msg("the true model: exit %d: %s", ec, err);
    snprintf(ws, sizeof ws, "%s/ws_slipped", tmp);
    snprintf(args, sizeof args, "run %s/images --colmap %s -o %s --until plane -q", cap, slipped, ws);
    ec = jm_test_jolimas(tmp, NULL, args, err, sizeof err);
    if (ec != 4) fail_msg("the slipped model: exit %d, want 4: %s", ec, err);
    const char *line = strstr(err, "jolimas: error: ");
    if (!line || !strstr(line, "the reconstruction fails its view check: in ")) fail_msg("%s", err);
    assert_ptr_equal(strchr(line, '\n'), err + strlen(err) - 1); /* one line, the last */
    char p[700];
    snprintf(p, sizeof p, "%s/sparse", ws);
    assert_false(jm_is_dir(p)); /* no partial output: the failed stage removed what it wrote */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_truth_passes_slip_fails),
        cmocka_unit_test(test_run_refuses_slipped_model),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
