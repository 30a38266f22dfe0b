/* Workspaces through the real jolimas executable and real COLMAP, run with argv (no shell):
 * a capture path with every awkward character class; a second run on a busy workspace refused
 * with the holder's pid; SIGINT to jolimas alone during COLMAP stops COLMAP too and the next run
 * resumes; a symlinked image folder whose photos stay intact through forced re-runs. */
#include "testutil.h"

#include "io/fs.h"
#include "io/json.h"
#include "core/log.h"
#include "core/status.h"
#include "synth_scene.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static char tmp[256];

/* Starts jolimas with argv[] (after the program name) in folder cwd, stdout discarded, stderr
 * into errpath. */
static pid_t spawn(const char *cwd, const char *errpath, const char *const *args)
{
    const char *argv[32];
    char exe[600];
    snprintf(exe, sizeof exe, "%s/jolimas", JM_BINARY_DIR);
    int n = 0;
    argv[n++] = exe;
    for (; args[n - 1] && n < 31; n++) argv[n] = args[n - 1];
    argv[n] = NULL;
    pid_t pid = fork();
    if (pid == 0) {
        if (chdir(cwd) != 0) _exit(126);
        int o = open("/dev/null", O_WRONLY), e = open(errpath, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(o, 1), dup2(e, 2);
        execv(exe, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

static int wait_status(pid_t pid)
{
    int st;
    while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
    }
    return st;
}

static int run_code(const char *cwd, const char *errpath, const char *const *args)
{
    int st = wait_status(spawn(cwd, errpath, args));
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static char *slurp(const char *path)
{
    char *t = NULL;
    if (jm_read_file(path, &t, NULL)) fail_msg("%s", jm_last_error());
    return t;
}

/* pid of a child of `parent` running `colmap <cmd> ...`, or 0 */
static pid_t colmap_child(pid_t parent, const char *cmd)
{
    DIR *d = opendir("/proc");
    struct dirent *e;
    pid_t found = 0;
    while (d && !found && (e = readdir(d))) {
        char p[300], buf[512];
        snprintf(p, sizeof p, "/proc/%s/stat", e->d_name);
        FILE *f = fopen(p, "r");
        if (!f) continue;
        size_t n = fread(buf, 1, sizeof buf - 1, f);
        fclose(f);
        buf[n] = '\0';
        char *close_paren = strrchr(buf, ')');
        long ppid = 0;
        char state;
        if (!strstr(buf, "(colmap)") || !close_paren || sscanf(close_paren + 2, "%c %ld", &state, &ppid) != 2 || ppid != parent) continue;
        /* argv: "colmap\0<cmd>\0..." */
        snprintf(p, sizeof p, "/proc/%s/cmdline", e->d_name);
        if (!(f = fopen(p, "r"))) continue;
        n = fread(buf, 1, sizeof buf - 1, f);
        fclose(f);
        buf[n] = '\0';
        if (n > 7 && !strcmp(buf + 7, cmd)) found = (pid_t)atol(e->d_name);
    }
    if (d) closedir(d);
    return found;
}

static int exists_pid(pid_t pid)
{
    char p[64], buf[512];
    snprintf(p, sizeof p, "/proc/%ld/stat", (long)pid);
    FILE *f = fopen(p, "r");
    if (!f) return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    char *cp = strrchr(buf, ')');
    return cp && cp[2] != 'Z'; /* a zombie has stopped */
}

static const char *stage_status(const char *ws, const char *stage, char *out, size_t n)
{
    char p[4200];
    json_t *m;
    snprintf(p, sizeof p, "%s/manifest.json", ws);
    if (jm_json_load(p, &m)) return "(no manifest)";
    const char *v = json_string_value(json_object_get(json_object_get(json_object_get(m, "stages"), stage), "status"));
    snprintf(out, n, "%s", v ? v : "(none)");
    json_decref(m);
    return out;
}

static int count_files(const char *dir, const char *ext)
{
    static const char *exts[2];
    exts[0] = ext, exts[1] = NULL;
    char **names;
    size_t n;
    if (jm_list_files(dir, exts, &names, &n)) return -1;
    jm_free_list(names, n);
    return (int)n;
}

/* The capture folder's name has a leading '-', spaces, both quotes, $( ), ; and non-ASCII:
 * COLMAP gets it through argv, JSON and HTML escape it, and no shell ever sees it (the $( )
 * would create PWNED). */
#define ODD "-lead q'uote \"dq\" $(touch PWNED) ; semi \xc3\xa9t\xc3\xa9"

static void test_interrupt_lock_and_odd_paths(void **s)
{
    (void)s;
    if (system("command -v colmap > /dev/null") != 0) jm_test_skip("colmap is not installed");
    jm_test_tmpdir(tmp, sizeof tmp);
    char root[1024], cap[1200], ws[1200], err1[1200], err2[1200], err3[1200], p[1500], st[64];
    snprintf(root, sizeof root, "%s/%s", tmp, ODD);
    snprintf(cap, sizeof cap, "%s/cap", root);
    snprintf(ws, sizeof ws, "%s/ws", root);
    snprintf(err1, sizeof err1, "%s/err1.txt", tmp);
    snprintf(err2, sizeof err2, "%s/err2.txt", tmp);
    snprintf(err3, sizeof err3, "%s/err3.txt", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 16;
    if (jm_synth_render(&o, cap)) fail_msg("%s", jm_last_error());
    snprintf(p, sizeof p, "%s/images", cap);
    char *photos = jm_test_tree_state(p);
    /* relative paths from tmp, so the leading '-' reaches the command line as it is */
    const char *const args[] = {"run", "-o", ODD "/ws", "--set", "export.formats=colmap,nerfstudio", "--", ODD "/cap/images", NULL};
    pid_t a = spawn(tmp, err1, args);
    pid_t c = 0;
    for (int i = 0; i < 1200 && !(c = colmap_child(a, "feature_extractor")); i++) {
        struct timespec d = {0, 50000000};
        nanosleep(&d, NULL);
    }
    if (!c) fail_msg("no colmap feature_extractor under jolimas in 60 s: %s", slurp(err1));

    /* a second run on the same workspace is refused at once, naming the first */
    char want[2048];
    char wsr[4096];
    assert_non_null(realpath(ws, wsr));
    assert_int_equal(run_code(tmp, err2, args), 2);
    snprintf(want, sizeof want, "jolimas: error: %s: in use by another jolimas process (pid %ld); wait for it to end or give -o another folder\n",
             wsr, (long)a);
    char *e2 = slurp(err2);
    assert_string_equal(e2, want);
    free(e2);
    assert_true(exists_pid(c)); /* the first run goes on */

    /* SIGINT to jolimas alone: COLMAP stops with it, the lock is released, the stage is left to resume */
    assert_int_equal(kill(a, SIGINT), 0);
    int status = wait_status(a);
    assert_true(WIFSIGNALED(status) && WTERMSIG(status) == SIGINT);
    assert_false(exists_pid(c));
    char *e1 = slurp(err1);
    assert_non_null(strstr(e1, "jolimas: interrupted (SIGINT); stopping the child process; the workspace resumes on the next run\n"));
    free(e1);
    assert_string_equal(stage_status(ws, "frames", st, sizeof st), "done");
    assert_string_equal(stage_status(ws, "sfm", st, sizeof st), "running");

    /* the next run resumes and finishes */
    int rc = run_code(tmp, err3, args);
    if (rc != 0) fail_msg("resumed run: exit %d: %s", rc, slurp(err3));
    assert_string_equal(stage_status(ws, "export", st, sizeof st), "done");
    snprintf(p, sizeof p, "%s/masks", ws);
    assert_int_equal(count_files(p, ".png"), 16);
    snprintf(p, sizeof p, "%s/colmap_masks", ws);
    assert_int_equal(count_files(p, ".png"), 16);
    /* the exact path survives JSON */
    json_t *fj;
    snprintf(p, sizeof p, "%s/frames.json", ws);
    assert_int_equal(jm_json_load(p, &fj), 0);
    char src[4096];
    snprintf(p, sizeof p, "%s/images", cap);
    assert_non_null(realpath(p, src));
    assert_string_equal(json_string_value(json_object_get(fj, "source")), src);
    json_decref(fj);
    snprintf(p, sizeof p, "%s/nerfstudio/transforms.json", ws);
    assert_int_equal(jm_json_load(p, &fj), 0);
    assert_int_equal(json_array_size(json_object_get(fj, "frames")), 16);
    json_decref(fj);
    /* ... and HTML */
    snprintf(p, sizeof p, "%s/report.html", ws);
    char *html = slurp(p);
    assert_non_null(strstr(html, "Input: "));
    assert_non_null(strstr(html, "/-lead q&#39;uote &quot;dq&quot; $(touch PWNED) ; semi \xc3\xa9t\xc3\xa9/cap/images. Workspace: "));
    assert_null(strstr(html, "\"dq\""));
    free(html);
    /* no shell ran the name, and the photos are untouched */
    char cmd[600];
    snprintf(cmd, sizeof cmd, "test -z \"$(find %s -name PWNED)\" && test ! -e PWNED", tmp);
    assert_int_equal(system(cmd), 0);
    snprintf(p, sizeof p, "%s/images", cap);
    assert_tree_unchanged(p, photos);
    free(photos);
    jm_remove_tree(tmp);
}

/* An image folder reached through a link: the workspace's images/ holds links to the photos,
 * and forced re-runs and --from frames remove those links, never the photos. */
static void test_symlinked_image_folder(void **s)
{
    (void)s;
    jm_test_tmpdir(tmp, sizeof tmp);
    char cap[600], link[600], ws[600], gt[700], errp[600], p[1200];
    snprintf(cap, sizeof cap, "%s/cap", tmp);
    snprintf(link, sizeof link, "%s/photos-link", tmp);
    snprintf(ws, sizeof ws, "%s/ws", tmp);
    snprintf(gt, sizeof gt, "%s/gt", cap);
    snprintf(errp, sizeof errp, "%s/err.txt", tmp);
    jm_synth_opts o;
    jm_synth_opts_init(&o);
    o.frames = 8, o.width = 320, o.height = 240, o.focal = 250;
    if (jm_synth_render(&o, cap)) fail_msg("%s", jm_last_error());
    snprintf(p, sizeof p, "%s/images", cap);
    assert_int_equal(symlink(p, link), 0);
    char *photos = jm_test_tree_state(p);
    const char *const first[] = {"run", link, "--colmap", gt, "-o", ws, "-q", NULL};
    const char *const force[] = {"run", link, "--colmap", gt, "-o", ws, "-q", "--force", NULL};
    const char *const from[] = {"run", link, "--colmap", gt, "-o", ws, "-q", "--from", "frames", "--until", "detect", NULL};
    assert_int_equal(run_code(tmp, errp, first), 0);
    struct stat st;
    snprintf(p, sizeof p, "%s/images/frame_0001.png", ws);
    assert_int_equal(lstat(p, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    assert_int_equal(run_code(tmp, errp, force), 0);
    assert_int_equal(run_code(tmp, errp, from), 0);
    snprintf(p, sizeof p, "%s/images", cap);
    assert_tree_unchanged(p, photos);
    /* removing the workspace's own links leaves the photos too */
    snprintf(p, sizeof p, "%s/images", ws);
    assert_int_equal(jm_remove_tree(p), 0);
    snprintf(p, sizeof p, "%s/images", cap);
    assert_tree_unchanged(p, photos);
    free(photos);
    jm_remove_tree(tmp);
}

int main(void)
{
    jm_log_set_level(JM_LOG_WARN);
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_symlinked_image_folder),
        cmocka_unit_test(test_interrupt_lock_and_odd_paths),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
