/* Shared helpers for the cmocka tests. */
#ifndef JM_TESTUTIL_H
#define JM_TESTUTIL_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* cmocka's assert_float_equal casts to float: compare doubles with this. */
#define assert_near(a, b, tol)                                                                  \
    do {                                                                                        \
        double a_ = (a), b_ = (b), t_ = (tol);                                                  \
        if (!(fabs(a_ - b_) <= t_)) fail_msg("%s = %.12g, expected %.12g (tol %g)", #a, a_, b_, t_); \
    } while (0)

/* Skips the current test saying why; under CI=true (where every component is present) a skip is
 * a failure instead. */
#define jm_test_skip(...)                                                                    \
    do {                                                                                     \
        const char *ci_ = getenv("CI");                                                      \
        if (ci_ && !strcmp(ci_, "true")) fail_msg("not skipped under CI=true: " __VA_ARGS__); \
        print_message("skipped: " __VA_ARGS__);                                              \
        print_message("\n");                                                                 \
        skip();                                                                              \
    } while (0)

/* Creates a fresh temporary folder; returns its path in a static buffer per call slot. */
static inline const char *jm_test_tmpdir(char *buf, size_t n)
{
    snprintf(buf, n, "/tmp/jmtest.XXXXXX");
    if (!mkdtemp(buf)) fail_msg("mkdtemp failed");
    return buf;
}

/* cmocka setup and teardown giving each test a fresh folder in `var` (a char array), removed
 * afterwards (the test file includes io/fs.h). */
#define JM_TEST_TMPDIR_FIXTURES(var)                                                    \
    static int setup(void **s)                                                          \
    {                                                                                   \
        (void)s;                                                                        \
        jm_test_tmpdir(var, sizeof var);                                                \
        return 0;                                                                       \
    }                                                                                   \
    static int teardown(void **s)                                                       \
    {                                                                                   \
        (void)s;                                                                        \
        jm_remove_tree(var);                                                            \
        return 0;                                                                       \
    }

/* Writes a text file (test fixture). */
static inline void jm_test_write(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f) fail_msg("cannot write %s", path);
    fputs(text, f);
    fclose(f);
}

/* Every entry below a folder (name, type, size, link target) and a 64-bit hash of every file's
 * bytes, in name order, as one malloc'ed string: two equal states mean nothing was added,
 * removed or changed. Links are listed, never followed. */
#include <ftw.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>
typedef struct {
    char *s;
    size_t n, cap;
    size_t skip;
} jm_test_tree;
static jm_test_tree jm_tree_;
static inline int jm_tree_add_(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)flag, (void)ftw;
    char line[8192], target[4096] = "";
    unsigned long long h = 0;
    if (S_ISLNK(st->st_mode)) {
        ssize_t k = readlink(path, target, sizeof target - 1);
        target[k > 0 ? k : 0] = '\0';
    } else if (S_ISREG(st->st_mode)) {
        FILE *f = fopen(path, "rb");
        char *buf = malloc((size_t)st->st_size + 1);
        size_t got = f && buf ? fread(buf, 1, (size_t)st->st_size, f) : 0;
        h = XXH64(buf, got, 0);
        free(buf);
        if (f) fclose(f);
    }
    int w = snprintf(line, sizeof line, "%s %o %lld %s %016llx\n", path + jm_tree_.skip, (unsigned)(st->st_mode & S_IFMT),
                     (long long)st->st_size, target, h);
    if (jm_tree_.n + (size_t)w + 1 > jm_tree_.cap) {
        jm_tree_.cap = 2 * (jm_tree_.cap + (size_t)w + 1);
        jm_tree_.s = realloc(jm_tree_.s, jm_tree_.cap);
    }
    memcpy(jm_tree_.s + jm_tree_.n, line, (size_t)w + 1);
    jm_tree_.n += (size_t)w;
    return 0;
}
static inline int jm_tree_cmp_(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }
static inline char *jm_test_tree_state(const char *dir)
{
    memset(&jm_tree_, 0, sizeof jm_tree_);
    jm_tree_.skip = strlen(dir);
    jm_tree_.s = calloc(1, 1);
    nftw(dir, jm_tree_add_, 16, FTW_PHYS);
    /* sort the lines: readdir order is not stable across changes */
    size_t nl = 0;
    for (char *p = jm_tree_.s; *p; p++) nl += *p == '\n';
    char **lines = malloc((nl + 1) * sizeof *lines), *save = NULL;
    size_t k = 0;
    for (char *t = strtok_r(jm_tree_.s, "\n", &save); t; t = strtok_r(NULL, "\n", &save)) lines[k++] = t;
    qsort(lines, k, sizeof *lines, jm_tree_cmp_);
    char *out = malloc(jm_tree_.n + 2);
    size_t o = 0;
    for (size_t i = 0; i < k; i++) o += (size_t)sprintf(out + o, "%s\n", lines[i]);
    out[o] = '\0';
    free(lines);
    free(jm_tree_.s);
    return out;
}

#define assert_tree_unchanged(dir, before)                                                 \
    do {                                                                                   \
        char *after_ = jm_test_tree_state(dir);                                            \
        if (strcmp(before, after_)) fail_msg("%s changed:\n%s\n---\n%s", dir, before, after_); \
        free(after_);                                                                      \
    } while (0)

#ifdef JM_BINARY_DIR
#include <sys/wait.h>
/* Runs "[env] jolimas args" from the build folder with stdout discarded; its stderr goes to
 * dir/stderr.txt and into err (n bytes). Returns the exit code (-1 if it did not exit). */
static inline int jm_test_jolimas(const char *dir, const char *env, const char *args, char *err, size_t n)
{
    char cmd[8192], ep[512];
    snprintf(ep, sizeof ep, "%s/stderr.txt", dir);
    snprintf(cmd, sizeof cmd, "%s %s/jolimas %s > /dev/null 2> %s", env ? env : "", JM_BINARY_DIR, args, ep);
    int st = system(cmd);
    FILE *f = fopen(ep, "r");
    size_t got = f ? fread(err, 1, n - 1, f) : 0;
    err[got] = '\0';
    if (f) fclose(f);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
#endif

#endif
