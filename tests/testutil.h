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

#endif
