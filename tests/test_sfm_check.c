/* The reconstruction check's two measures on constructed data with known answers: the share of
 * matches that agree with the plane's homographies (some matches slipped by a period), and the
 * focal length the inter-image homographies imply. */
#include "testutil.h"

#include "core/rng.h"
#include "core/status.h"
#include "io/cv.h"
#include "sfm/check.h"
#include "synth.h"

#define NV 12   /* views */
#define NP 300  /* plane points */
#define F0 600.0

/* A model of NV cameras on an arc looking at the plane z = 0, focal f (the truth is F0). Height,
 * radius and target vary from view to view: cameras on a horizontal circle all looking at its
 * centre move by rotations about the plane's normal, which leave the focal length unobservable
 * from the plane alone. They vary `vary` times as much (1: as described; near 0 the cameras nearly
 * turn about the plane's normal and the focal length is barely observable). */
static void make_model_varied(jm_colmap_model *m, double f, double vary)
{
    memset(m, 0, sizeof *m);
    m->ncameras = 1;
    m->cameras = calloc(1, sizeof(jm_camera));
    m->cameras[0] = (jm_camera){1, JM_CAM_SIMPLE_RADIAL, 800, 600, 4, {f, 400, 300, 0}};
    m->nimages = NV;
    m->images = calloc(NV, sizeof(jm_colmap_image));
    for (int i = 0; i < NV; i++) {
        double R[9], t[3], target[3] = {vary * 0.1 * sin(i), vary * 0.08 * cos(1.7 * i), 0};
        jm_synth_camera(i, NV, 110, 1.0 + vary * 0.1 * cos(2.0 * i), 0.8 + vary * 0.15 * sin(1.3 * i), target, R, t);
        char name[32];
        snprintf(name, sizeof name, "v%d.png", i);
        m->images[i] = (jm_colmap_image){.id = (unsigned)i + 1, .camera_id = 1, .name = strdup(name)};
        jm_R_to_quat(R, m->images[i].q);
        memcpy(m->images[i].t, t, sizeof t);
    }
}

static void make_model(jm_colmap_model *m, double f) { make_model_varied(m, f, 1); }

static void project(const jm_colmap_model *truth, int v, const double X[3], float *xy)
{
    double R[9], K[9], P[12];
    jm_quat_to_R(truth->images[v].q, R);
    jm_camera_K(&truth->cameras[0], K);
    jm_camera_P(K, R, truth->images[v].t, P);
    double w = P[8] * X[0] + P[9] * X[1] + P[10] * X[2] + P[11];
    xy[0] = (float)((P[0] * X[0] + P[1] * X[1] + P[2] * X[2] + P[3]) / w);
    xy[1] = (float)((P[4] * X[0] + P[5] * X[1] + P[6] * X[2] + P[7]) / w);
}

/* Keypoints of the NP plane points in every view (pixel noise sigma) and matches of every pair
 * at most 5 views apart; in the pairs of view 0 the matches of the first `slipped` points go to
 * the keypoint of the next point instead (5 cm away, some 25 px: a slip by a period). */
static void make_db(jm_colmap_db *db, const jm_colmap_model *truth, double sigma, int slipped)
{
    memset(db, 0, sizeof *db);
    jm_rng r;
    jm_rng_seed(&r, 5);
    db->nimages = NV;
    db->images = calloc(NV, sizeof(jm_db_image));
    double X[NP][3];
    for (int k = 0; k < NP; k++) X[k][0] = -0.5 + 0.05 * (k % 20), X[k][1] = -0.35 + 0.05 * (k / 20), X[k][2] = 0;
    for (int v = 0; v < NV; v++) {
        jm_db_image *im = &db->images[v];
        im->id = (unsigned)v + 1, im->name = strdup(truth->images[v].name), im->nkp = NP, im->xy = malloc(2 * NP * sizeof(float));
        for (int k = 0; k < NP; k++) {
            project(truth, v, X[k], im->xy + 2 * k);
            im->xy[2 * k] += (float)(sigma * jm_rng_normal(&r)), im->xy[2 * k + 1] += (float)(sigma * jm_rng_normal(&r));
        }
    }
    db->pairs = calloc(NV * NV, sizeof(jm_db_pair));
    for (int a = 0; a < NV; a++)
        for (int b = a + 1; b < NV && b <= a + 5; b++) {
            jm_db_pair *p = &db->pairs[db->npairs++];
            p->a = (unsigned)a + 1, p->b = (unsigned)b + 1, p->n = NP, p->idx = malloc(2 * NP * sizeof(uint32_t));
            for (int k = 0; k < NP; k++) p->idx[2 * k] = (uint32_t)k, p->idx[2 * k + 1] = (uint32_t)(a == 0 && k < slipped ? k + 1 : k);
        }
}

static void test_agreement_counts_slipped_matches(void **s)
{
    (void)s;
    jm_colmap_model m;
    jm_colmap_db db;
    make_model(&m, F0);
    make_db(&db, &m, 0.2, 60);
    jm_plane z0 = {{0, 0, 1}, 0, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0, 0, 0};
    jm_plane_agreement a;
    assert_int_equal(jm_plane_agreement_measure(&db, &m, &z0, 3, &a), JM_OK);
    /* the 5 pairs of view 0 have 60 slipped matches each; 45 pairs in all */
    assert_int_equal(a.pairs, 45);
    assert_int_equal(a.matches, 45 * NP);
    assert_int_equal(a.agree, 45 * NP - 5 * 60);
    assert_near(a.pair_median, 1.0, 1e-12);
    /* a model whose plane is 5 cm off: most matches disagree */
    z0.d = -0.05, z0.origin[2] = 0.05;
    assert_int_equal(jm_plane_agreement_measure(&db, &m, &z0, 3, &a), JM_OK);
    print_message("plane 5 cm off: %.3f agree\n", a.fraction);
    assert_true(a.fraction < 0.2);
    jm_colmap_db_free(&db);
    jm_colmap_free(&m);
}

static void test_focal_from_homographies(void **s)
{
    (void)s;
    jm_colmap_model truth, wrong;
    jm_colmap_db db;
    make_model(&truth, F0);
    make_db(&db, &truth, 0.3, 0);
    make_model(&wrong, 0.7 * F0); /* the estimate must not depend on the model's focal */
    double f, se;
    size_t refs;
    assert_int_equal(jm_focal_from_homographies(&db, &wrong, &f, &se, &refs), JM_OK);
    print_message("focal %.2f +- %.2f px from %zu reference views (truth %.0f)\n", f, se, refs, F0);
    assert_true(se > 0 && se < 0.01 * F0);
    assert_true(jm_focal_disagrees(0.7 * F0, f, se, 0.1));
    assert_false(jm_focal_disagrees(F0, f, se, 0.1));
    assert_true(jm_focal_disagrees(F0, f, se, 0)); /* 0: always */
    assert_false(jm_focal_disagrees(F0, 0, se, 0)); /* no estimate */
    assert_true(jm_focal_confirms(f, se, 0.1));
    assert_false(jm_focal_confirms(0, se, 0.1)); /* no estimate */
    assert_int_equal(refs, NV - 3); /* views with at least 3 later partners */
    assert_near(f / F0, 1, 0.01);
    jm_colmap_db_free(&db);
    jm_colmap_free(&truth);
    jm_colmap_free(&wrong);
}

/* Issue 36: where the views barely constrain it (cameras that nearly turn about the plane's
 * normal, matches +-0.4 px) the homographies' focal is known only roughly, and such an estimate
 * "agrees" with a focal 30 % off within three standard errors: it must not confirm one. Nearer a
 * pure turn every reference's search ended at its bound, 4 f, all alike: "2484.6 +- 0.0 px",
 * confirmed; now no reference qualifies, and the homographies cannot say. */
static void test_imprecise_focal_confirms_nothing(void **s)
{
    (void)s;
    const double vary[3] = {1, 0.03, 0.02}, sig[3] = {0.3, 0.4, 0.3};
    double f[3], se[3];
    for (int k = 0; k < 3; k++) {
        jm_colmap_model truth;
        jm_colmap_db db;
        size_t refs;
        make_model_varied(&truth, F0, vary[k]);
        make_db(&db, &truth, sig[k], 0);
        assert_int_equal(jm_focal_from_homographies(&db, &truth, &f[k], &se[k], &refs), JM_OK);
        print_message("views varied %.2f, matches +-%.1f px: focal %.1f +- %.1f px from %zu references (truth %.0f)\n", vary[k], sig[k], f[k], se[k], refs,
                      F0);
        jm_colmap_db_free(&db);
        jm_colmap_free(&truth);
    }
    assert_true(jm_focal_confirms(f[0], se[0], 0.1));
    assert_true(f[1] > 0 && se[1] > 0.1 * f[1]);
    assert_false(jm_focal_disagrees(0.7 * F0, f[1], se[1], 0.1)); /* what let a wrong focal through */
    assert_false(jm_focal_confirms(f[1], se[1], 0.1));
    assert_true(f[2] == 0 && !jm_focal_confirms(f[2], se[2], 0.1));
}

int main(void)
{
    jm_cv_quiet();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_agreement_counts_slipped_matches),
        cmocka_unit_test(test_focal_from_homographies),
        cmocka_unit_test(test_imprecise_focal_confirms_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
