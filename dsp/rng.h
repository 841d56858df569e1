// SPDX-License-Identifier: MIT
// Seeded pseudo-random numbers for the twin and the drill: splitmix64 seeding, xoshiro256**,
// uniform and Gaussian deviates, parameter perturbation. Header-only, real-time safe.
#ifndef HAV_RNG_H
#define HAV_RNG_H

#include <math.h>
#include <stdint.h>

/** splitmix64 step (Vigna): seeds generators and draws independent values from one seed. */
static inline uint64_t hav_rng_splitmix(uint64_t *x)
{
	uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	return z ^ (z >> 31);
}

static inline uint64_t hav_rng_rotl(uint64_t x, int k)
{
	return (x << k) | (x >> (64 - k));
}

/** xoshiro256** step (Blackman and Vigna). */
static inline uint64_t hav_rng_next(uint64_t s[4])
{
	uint64_t r = hav_rng_rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
	s[2] ^= s[0];
	s[3] ^= s[1];
	s[1] ^= s[2];
	s[0] ^= s[3];
	s[2] ^= t;
	s[3] = hav_rng_rotl(s[3], 45);
	return r;
}

/** Fill a xoshiro256** state from a seed (any value) through splitmix64. */
static inline void hav_rng_seed(uint64_t s[4], uint64_t seed)
{
	for (int i = 0; i < 4; i++)
		s[i] = hav_rng_splitmix(&seed);
}

/** Uniform deviate in [0, 1) with 53 random bits from a 64-bit draw. */
static inline double hav_rng_unit(uint64_t bits)
{
	return (double)(bits >> 11) * 0x1.0p-53;
}

/** Uniform deviate in (0, 1), never 0 (safe for log). */
static inline double hav_rng_uniform(uint64_t s[4])
{
	return ((double)(hav_rng_next(s) >> 11) + 0.5) * 0x1.0p-53;
}

/** Standard normal deviate (Box-Muller); *spare / *have hold the second value of a pair. */
static inline double hav_rng_gauss(uint64_t s[4], double *spare, int *have)
{
	if (*have) {
		*have = 0;
		return *spare;
	}
	double u = hav_rng_uniform(s), v = hav_rng_uniform(s), r = sqrt(-2.0 * log(u));
	*spare = r * sin(2.0 * M_PI * v);
	*have = 1;
	return r * cos(2.0 * M_PI * v);
}

/** Perturbation factor 1 + amount (2u - 1), u uniform from a splitmix64 stream. */
static inline double hav_rng_perturb_factor(uint64_t *x, double amount)
{
	return 1.0 + amount * (2.0 * hav_rng_unit(hav_rng_splitmix(x)) - 1.0);
}

#endif
