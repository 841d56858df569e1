// SPDX-License-Identifier: MIT
// Prints the Wh filter's three sections (b0 b1 b2 a0 a1 a2 per line) for a sample rate, so the
// scipy baseline of bench_replay.sh filters with exactly havreplay's coefficients.
#include <stdio.h>
#include <stdlib.h>

#include "wh_filter.h"

int main(int argc, char **argv)
{
	double fs = argc > 1 ? atof(argv[1]) : 10000;
	hav_wh_filter *f = hav_wh_filter_create(fs);
	if (!f) {
		fprintf(stderr, "bench_wh_sos: bad fs %s\n", argc > 1 ? argv[1] : "");
		return 2;
	}
	for (int k = 0; k < 3; k++) {
		double b[3], a[3];
		hav_wh_filter_section(f, k, b, a);
		printf("%.17g %.17g %.17g %.17g %.17g %.17g\n", b[0], b[1], b[2], a[0], a[1], a[2]);
	}
	hav_wh_filter_destroy(f);
	return 0;
}
