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

/* Creates a fresh temporary folder; returns its path in a static buffer per call slot. */
static inline const char *jm_test_tmpdir(char *buf, size_t n)
{
    snprintf(buf, n, "/tmp/jmtest.XXXXXX");
    if (!mkdtemp(buf)) fail_msg("mkdtemp failed");
    return buf;
}

/* Writes a text file (test fixture). */
static inline void jm_test_write(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (!f) fail_msg("cannot write %s", path);
    fputs(text, f);
    fclose(f);
}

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
