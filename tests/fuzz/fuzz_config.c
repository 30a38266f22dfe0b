/* INI configs and --set assignments. */
#include "fuzz_common.h"
#include "pipeline/run/config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_write("c.ini", data, size);
    jm_config c;
    jm_config_init(&c);
    char p[256];
    snprintf(p, sizeof p, "%s/c.ini", fuzz_dir());
    jm_config_load(&c, p);
    char *s = malloc(size + 1);
    memcpy(s, data, size);
    s[size] = '\0';
    jm_config_set(&c, s);
    free(s);
    char buf[65536];
    jm_config_format(&c, NULL, buf, sizeof buf);
    return 0;
}
