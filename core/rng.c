#include "rng.h"

#include <math.h>

double jm_rng_normal(jm_rng *r)
{
    double u = jm_rng_uniform(r), v = jm_rng_uniform(r);
    if (u < 1e-300) u = 1e-300;
    return sqrt(-2 * log(u)) * cos(6.283185307179586 * v);
}
