// SPDX-License-Identifier: MIT
// Numerical assertions for the Criterion tests: every comparison fails on NaN. The optional
// trailing arguments are a printf format and its arguments, logged when the check fails.
#ifndef HAV_TEST_CHECK_H
#define HAV_TEST_CHECK_H
#include <math.h>
#include <criterion/criterion.h>
#include <criterion/logging.h>

/** |a - b| <= tol, and both finite. */
#define HAV_CHECK_DELTA(a, b, tol, ...)                                                    \
	do {                                                                               \
		double hav_a_ = (double)(a), hav_b_ = (double)(b), hav_t_ = (double)(tol); \
		int hav_ok_ = isfinite(hav_a_) && isfinite(hav_b_) &&                      \
			      fabs(hav_a_ - hav_b_) <= hav_t_;                             \
		if (!hav_ok_)                                                              \
			cr_log_error(" " __VA_ARGS__);                                     \
		cr_assert(hav_ok_, "%s = %.9g, expected %.9g +- %.3g", #a, hav_a_, hav_b_, \
			  hav_t_);                                                         \
	} while (0)
/** |a/b - 1| <= rel, and both finite. */
#define HAV_CHECK_REL(a, b, rel, ...)                                                      \
	do {                                                                               \
		double hav_a_ = (double)(a), hav_b_ = (double)(b), hav_r_ = (double)(rel); \
		int hav_ok_ = isfinite(hav_a_) && isfinite(hav_b_) &&                      \
			      fabs(hav_a_ - hav_b_) <= hav_r_ * fabs(hav_b_);              \
		if (!hav_ok_)                                                              \
			cr_log_error(" " __VA_ARGS__);                                     \
		cr_assert(hav_ok_, "%s = %.9g, expected %.9g within %.3g%%", #a, hav_a_,   \
			  hav_b_, 100.0 * hav_r_);                                         \
	} while (0)
#endif
