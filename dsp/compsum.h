// SPDX-License-Identifier: MIT
// Compensated summation (Kahan-Babuska / Neumaier) for the dose and partial-exposure sums.
// Header-only, real-time safe.
#ifndef HAV_COMPSUM_H
#define HAV_COMPSUM_H

#include <math.h>

/**
 * Add v to the compensated sum (*sum, *c); the value is *sum + *c. A day of samples or spans
 * adds terms of very different size: the compensation keeps the low bits a plain sum loses.
 */
static inline void hav_comp_add(double *sum, double *c, double v)
{
	double t = *sum + v;
	if (fabs(*sum) >= fabs(v))
		*c += (*sum - t) + v;
	else
		*c += (v - t) + *sum;
	*sum = t;
}

#endif
