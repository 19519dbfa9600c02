/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Zero-phase Chebyshev II filter throughput: order 8 over 8 channels of
 * 2,000,000 samples, beside SciPy's sosfiltfilt on the same data in the
 * same invocation (Debian's /usr/bin/python3 with python3-scipy).
 *
 *   build/tests/bench/bench-filtfilt [SAMPLES]
 *
 * Prints samples per second of each (wingbench on one thread and on every
 * processor, SciPy on one), the ratio, and the largest difference between
 * the two outputs. Best of three runs each.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cheby2.h"
#include "sosfilt.h"
#include "../testutil.h"

#define ORDER 8
#define ATTEN_DB 40.0
#define STOPBAND_HZ 160.0
#define RATE_HZ 2000.0
#define CHANNELS 8

static double now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv)
{
	size_t n = argc > 1 ? strtoull(argv[1], NULL, 10) : 2000000;
	size_t total = n * CHANNELS;
	double *x = malloc(total * sizeof(double)), *y = malloc(total * sizeof(double));
	double *ref = malloc(total * sizeof(double));
	const double *xp[CHANNELS];
	double *yp[CHANNELS];
	char in[] = "/tmp/wb-bench-XXXXXX", out[64], cmd[1024];
	wb_cheby2 *f;
	wb_filtfilt *z;
	double best = HUGE_VAL, scipy_s;
	FILE *p;
	int fd;

	if (!x || !y || !ref || n < 100) {
		fprintf(stderr, "bench-filtfilt: bad size or out of memory\n");
		return 1;
	}
	/* Gaussian noise, the same on every run: a fixed seed, not WB_SEED. */
	tu_seed_fixed(42);
	for (size_t i = 0; i < total; i++)
		x[i] = tu_gauss();
	for (int c = 0; c < CHANNELS; c++) {
		xp[c] = x + c * n;
		yp[c] = y + c * n;
	}
	f = wb_cheby2_new(ORDER, ATTEN_DB, STOPBAND_HZ, RATE_HZ);
	z = wb_filtfilt_new(f, n);
	long cpus = sysconf(_SC_NPROCESSORS_ONLN);
	unsigned threads = cpus < 1                         ? 1
	                   : cpus > WB_FILTFILT_MAX_THREADS ? WB_FILTFILT_MAX_THREADS
	                                                    : (unsigned)cpus;
	if (!z || wb_filtfilt_set_threads(z, threads) < 0) {
		perror("bench-filtfilt");
		return 1;
	}
	/* One thread, then every processor. */
	double best1 = HUGE_VAL;
	for (int pass = 0; pass < 2; pass++) {
		wb_filtfilt_set_threads(z, pass ? threads : 1);
		for (int r = 0; r < 3; r++) {
			double t = now();
			wb_filtfilt_run_multi(z, xp, yp, CHANNELS, n);
			t = now() - t;
			if (pass == 0 && t < best1)
				best1 = t;
			if (pass == 1 && t < best)
				best = t;
		}
	}

	fd = mkstemp(in);
	if (fd < 0 || write(fd, x, total * sizeof(double)) != (ssize_t)(total * sizeof(double))) {
		perror("bench-filtfilt: temporary file");
		return 1;
	}
	close(fd);
	snprintf(out, sizeof(out), "%s.out", in);
	snprintf(cmd, sizeof(cmd), "/usr/bin/python3 %s/filtfilt_scipy.py %d %g %g %g %d %zu %s %s",
	         WB_BENCH_DIR, ORDER, ATTEN_DB, STOPBAND_HZ, RATE_HZ, CHANNELS, n, in, out);
	p = popen(cmd, "r");
	if (!p || fscanf(p, "%lf", &scipy_s) != 1 || pclose(p) != 0) {
		fprintf(stderr, "bench-filtfilt: SciPy run failed: %s\n", cmd);
		unlink(in);
		unlink(out);
		return 1;
	}
	p = fopen(out, "rb");
	if (!p || fread(ref, sizeof(double), total, p) != total) {
		fprintf(stderr, "bench-filtfilt: cannot read %s\n", out);
		return 1;
	}
	fclose(p);
	unlink(in);
	unlink(out);

	double err = 0, peak = 0;
	for (size_t i = 0; i < total; i++) {
		err = fmax(err, fabs(y[i] - ref[i]));
		peak = fmax(peak, fabs(ref[i]));
	}
	printf("zero-phase Chebyshev II, order %d, As %g dB, edge %g Hz at %g Hz; %d channels x %zu samples\n",
	       ORDER, ATTEN_DB, STOPBAND_HZ, RATE_HZ, CHANNELS, n);
	printf("wingbench  %8.4f s  %8.2f Msamples/s  (1 thread)\n", best1, total / best1 / 1e6);
	printf("wingbench  %8.4f s  %8.2f Msamples/s  (%u threads)\n", best, total / best / 1e6,
	       threads);
	printf("scipy      %8.4f s  %8.2f Msamples/s\n", scipy_s, total / scipy_s / 1e6);
	printf("ratio      %8.2f x   (target >= 5)\n", scipy_s / best);
	printf("max |wingbench - scipy| = %.3g of peak\n", err / peak);
	wb_filtfilt_free(z);
	wb_cheby2_free(f);
	free(x);
	free(y);
	free(ref);
	return 0;
}
