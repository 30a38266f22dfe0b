/* COLMAP's own feature extraction with our colmap_masks/: no keypoint may land on a masked
 * (0) pixel, while without the masks some do (so the test can fail). */
#include "testutil.h"

#include "io/cv.h"
#include "io/fs.h"
#include "core/status.h"
#include "sfm/colmap_db.h"
#include "synth_scene.h"

#include <sys/wait.h>

static char tmp[256];

static int sh(const char *cmd)
{
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Keypoints of every image in db that fall on a 0 pixel of its mask (masks/<name>.png). */
static long keypoints_on_masked(const char *db, const char *masks, long *total)
{
    jm_colmap_db d;
    if (jm_colmap_db_read(db, 0, &d)) fail_msg("%s", jm_last_error());
    long bad = 0;
    *total = 0;
    for (size_t i = 0; i < d.nimages; i++) {
        const jm_db_image *im = &d.images[i];
        char p[1024];
        snprintf(p, sizeof p, "%s/%s.png", masks, im->name);
        jm_image m;
        if (jm_image_read(p, 1, 0, &m)) fail_msg("%s", jm_last_error());
        for (size_t r = 0; r < im->nkp; r++) {
            int x = (int)floor(im->xy[2 * r]), y = (int)floor(im->xy[2 * r + 1]);
            if (x >= 0 && y >= 0 && x < m.width && y < m.height && m.data[(size_t)y * m.width + x] == 0) bad++;
        }
        *total += (long)im->nkp;
        jm_image_free(&m);
    }
    jm_colmap_db_free(&d);
    return bad;
}

static void test_colmap_respects_masks(void **s)
{
    (void)s;
    if (sh("command -v colmap > /dev/null") != 0) jm_test_skip("colmap is not installed");
    jm_test_tmpdir(tmp, sizeof tmp);
    char cap[512], ws[512], cmd[4096];
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 5;
    assert_int_equal(jm_synth_render(&o, cap), 0);
    /* masks grown by 12 px so that the masked area holds texture (and keypoints) */
    snprintf(cmd, sizeof cmd, "%s/jolimas run %s/images --colmap %s/gt -o %s --set predict.dilate_px=12 --set export.exr=false -q",
             JM_BINARY_DIR, cap, cap, ws);
    assert_int_equal(sh(cmd), 0);
    for (int with = 0; with <= 1; with++) {
        char db[600], masks[600];
        snprintf(db, sizeof db, "%s/db%d.db", tmp, with);
        snprintf(masks, sizeof masks, "%s/colmap_masks", ws);
        snprintf(cmd, sizeof cmd, "colmap feature_extractor --database_path %s --image_path %s/images --SiftExtraction.use_gpu 0 %s%s > %s/fx%d.log 2>&1",
                 db, ws, with ? "--ImageReader.mask_path " : "", with ? masks : "", tmp, with);
        assert_int_equal(sh(cmd), 0);
        long total, bad = keypoints_on_masked(db, masks, &total);
        print_message("%s masks: %ld keypoints, %ld on masked pixels\n", with ? "with" : "without", total, bad);
        assert_true(total > 1000);
        if (with) assert_int_equal(bad, 0);
        else assert_true(bad > 0);
    }
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_colmap_respects_masks)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
