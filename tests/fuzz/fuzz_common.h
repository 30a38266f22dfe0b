/* Shared by the libFuzzer harnesses: a private folder per process, and writing inputs there. */
#ifndef JM_FUZZ_COMMON_H
#define JM_FUZZ_COMMON_H

#include <dirent.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static char fuzz_dir_path[64];

/* The folder and the inputs written there, removed when the harness exits (libFuzzer's runs end
 * with exit()): a `make fuzz` leaves nothing in /tmp. */
static void fuzz_dir_remove(void)
{
    DIR *d = opendir(fuzz_dir_path);
    for (struct dirent *e; d && (e = readdir(d));) {
        char p[512];
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) snprintf(p, sizeof p, "%s/%s", fuzz_dir_path, e->d_name), unlink(p);
    }
    if (d) closedir(d);
    rmdir(fuzz_dir_path);
}

static inline const char *fuzz_dir(void)
{
    if (!fuzz_dir_path[0]) {
        snprintf(fuzz_dir_path, sizeof fuzz_dir_path, "/tmp/jm_fuzz.XXXXXX");
        if (!mkdtemp(fuzz_dir_path)) abort();
        atexit(fuzz_dir_remove);
    }
    return fuzz_dir_path;
}

static inline void fuzz_write(const char *name, const uint8_t *data, size_t n)
{
    char p[256];
    snprintf(p, sizeof p, "%s/%s", fuzz_dir(), name);
    FILE *f = fopen(p, "wb");
    if (!f) abort();
    if (n) fwrite(data, 1, n, f);
    fclose(f);
}

/* Splits the input at the first two occurrences of the byte sep into three parts. */
static inline void fuzz_split3(const uint8_t *d, size_t n, uint8_t sep, const uint8_t **p, size_t *len)
{
    size_t a = 0, k = 0;
    for (size_t i = 0; i <= n && k < 2; i++)
        if (i == n || d[i] == sep) {
            p[k] = d + a, len[k] = i - a, a = i + 1, k++;
        }
    for (; k < 2; k++) p[k] = d + n, len[k] = 0, a = n;
    p[2] = d + (a < n ? a : n), len[2] = a < n ? n - a : 0;
}

/* libFuzzer's entry point, defined by each harness. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#endif
