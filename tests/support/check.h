// SPDX-License-Identifier: MIT
// Numerical assertions for the Criterion tests: every comparison fails on NaN.
#ifndef HAV_TEST_CHECK_H
#define HAV_TEST_CHECK_H
#include <math.h>
#include <criterion/criterion.h>

/** |a - b| <= tol, and both finite. */
#define HAV_CHECK_DELTA(a, b, tol, ...)                                                    \
	do {                                                                               \
		double hav_a_ = (double)(a), hav_b_ = (double)(b), hav_t_ = (double)(tol); \
		cr_assert(isfinite(hav_a_) && isfinite(hav_b_) &&                          \
				  fabs(hav_a_ - hav_b_) <= hav_t_,                         \
			  "%s = %.9g, expected %.9g +- %.3g " __VA_ARGS__, #a, hav_a_, hav_b_,     \
			  hav_t_);                                                         \
	} while (0)
/** |a/b - 1| <= rel, and both finite. */
#define HAV_CHECK_REL(a, b, rel, ...)                                                      \
	do {                                                                               \
		double hav_a_ = (double)(a), hav_b_ = (double)(b), hav_r_ = (double)(rel); \
		cr_assert(isfinite(hav_a_) && isfinite(hav_b_) &&                          \
				  fabs(hav_a_ - hav_b_) <= hav_r_ * fabs(hav_b_),          \
			  "%s = %.9g, expected %.9g within %.3g%% " __VA_ARGS__, #a, hav_a_,   \
			  hav_b_, 100.0 * hav_r_);                                         \
	} while (0)
#endif
