/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Test helper for scipy-cheby2.py: prints the sections of a design, one
 * row "b0 b1 b2 a0 a1 a2" a line, each number so it reads back exactly.
 *
 *   cheby2-dump ORDER ATTEN_DB STOPBAND_HZ RATE_HZ
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cheby2.h"

int main(int argc, char **argv)
{
	wb_cheby2 *f;
	const char *why;

	if (argc != 5) {
		fprintf(stderr, "usage: cheby2-dump ORDER ATTEN_DB STOPBAND_HZ RATE_HZ\n");
		return 2;
	}
	if (wb_cheby2_check((unsigned)atoi(argv[1]), atof(argv[2]), atof(argv[3]), atof(argv[4]),
	                    NULL, &why) < 0) {
		fprintf(stderr, "cheby2-dump: %s\n", why);
		return 2;
	}
	f = wb_cheby2_new((unsigned)atoi(argv[1]), atof(argv[2]), atof(argv[3]), atof(argv[4]));
	if (!f) {
		fprintf(stderr, "cheby2-dump: %s\n", strerror(errno));
		return 1;
	}
	for (unsigned s = 0; s < wb_cheby2_sections(f); s++) {
		const double *c = wb_cheby2_sos(f) + 6 * s;
		printf("%.17g %.17g %.17g %.17g %.17g %.17g\n", c[0], c[1], c[2], c[3], c[4], c[5]);
	}
	wb_cheby2_free(f);
	return 0;
}
