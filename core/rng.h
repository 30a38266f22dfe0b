/* Seeded random numbers (splitmix64): same seed, same sequence, on every machine. */
#ifndef JM_RNG_H
#define JM_RNG_H

#include <stdint.h>

typedef struct { uint64_t s; } jm_rng;

static inline void jm_rng_seed(jm_rng *r, uint64_t seed) { r->s = seed * 0x9E3779B97F4A7C15ull + 1; }

static inline uint64_t jm_rng_next(jm_rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* Uniform integer in [0, n). */
static inline uint64_t jm_rng_below(jm_rng *r, uint64_t n) { return n ? jm_rng_next(r) % n : 0; }

/* Uniform double in [0, 1). */
static inline double jm_rng_uniform(jm_rng *r) { return (double)(jm_rng_next(r) >> 11) * (1.0 / 9007199254740992.0); }

/* Standard normal (Box-Muller). */
double jm_rng_normal(jm_rng *r);

#endif
