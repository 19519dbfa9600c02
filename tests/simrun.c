/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Test helper: records a run on the simulated rig (lib/simrig.h) as CSV
 * repetitions in DESIGN.md's exchange format, so that the command-line
 * tests make runs of their own at any frequency, rate, wing, swing and k
 * instead of fitting the golden files. Each repetition: the motor off for
 * the tare, then driven at the steady-state voltage of the frequency, then
 * settle and measurement. The built-in calibration is the golden run's
 * FT90017, so its rig.ini and .cal analyse these files.
 *
 *   simrun DIR FREQ_HZ [key=value...]
 *
 * keys: rate (2000), reps (3), seed (1), wing (wing factor, 1), amplitude
 * (45), k (1.282), tare (0.5), settle (1.0), measure (2.0), trigger_noise
 * (gaussian rms on the trigger, V, 0), ideal (1: no noise, hum, vibration,
 * drift, jitter). Writes DIR/rep01.csv ... and prints the truth over the
 * measurement windows, "mean_lift_n mean_power_w crank_hz", averaged over
 * the repetitions.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "repfile.h"
#include "simrig.h"

static double key(int argc, char **argv, const char *name, double def)
{
	size_t len = strlen(name);

	for (int i = 3; i < argc; i++)
		if (strncmp(argv[i], name, len) == 0 && argv[i][len] == '=')
			return strtod(argv[i] + len + 1, NULL);
	return def;
}

/* A cheap gaussian for the trigger noise, seeded from the run's seed. */
static double gauss(uint64_t *s)
{
	double u, v;

	*s = *s * 6364136223846793005u + 1442695040888963407u;
	u = ((double)(*s >> 11) + 1) * 0x1p-53;
	*s = *s * 6364136223846793005u + 1442695040888963407u;
	v = (double)(*s >> 11) * 0x1p-53;
	return sqrt(-2 * log(u)) * cos(2 * M_PI * v);
}

int main(int argc, char **argv)
{
	if (argc < 3) {
		fprintf(stderr, "usage: simrun DIR FREQ_HZ [key=value...]\n");
		return 2;
	}
	const char *dir = argv[1];
	double freq = strtod(argv[2], NULL);
	struct wb_simrig_config cfg = {
		.rate_hz = key(argc, argv, "rate", 2000),
		.amplitude_deg = key(argc, argv, "amplitude", 45),
		.k = key(argc, argv, "k", 1.282),
		.wing_factor = key(argc, argv, "wing", 1),
		.disable = key(argc, argv, "ideal", 0) != 0 ? WB_SIMRIG_IDEAL : 0,
	};
	unsigned reps = (unsigned)key(argc, argv, "reps", 3);
	uint64_t seed = (uint64_t)key(argc, argv, "seed", 1);
	double tare = key(argc, argv, "tare", 0.5), settle = key(argc, argv, "settle", 1.0);
	double measure = key(argc, argv, "measure", 2.0);
	double noise = key(argc, argv, "trigger_noise", 0);
	struct wb_simrig_truth steady, sum = { 0 };
	wb_error err;

	if (wb_simrig_steady_truth(&cfg, freq, &steady, &err) < 0) {
		fprintf(stderr, "simrun: %s: %s\n", err.field, err.message);
		return 2;
	}
	size_t ntare = (size_t)ceil(tare * cfg.rate_hz);
	size_t nset = (size_t)ceil(settle * cfg.rate_hz);
	size_t n = ntare + nset + (size_t)ceil(measure * cfg.rate_hz);
	double *frames = malloc(n * WB_SIMRIG_CHANNELS * sizeof(double));
	double *ch[WB_REPFILE_CHANNELS];
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		ch[c] = malloc(n * sizeof(double));
	uint64_t ns = seed ^ 0x9e3779b97f4a7c15u;

	for (unsigned r = 0; r < reps; r++) {
		char path[4096];
		struct wb_simrig_truth tr;

		cfg.seed = seed * 1000 + r;
		wb_simrig *s = wb_simrig_new(&cfg, &err);
		if (!s) {
			fprintf(stderr, "simrun: %s: %s\n", err.field, err.message);
			return 2;
		}
		wb_simrig_generate(s, frames, NULL, ntare);
		wb_simrig_set_drive(s, steady.mean_drive_v);
		wb_simrig_generate(s, frames + ntare * WB_SIMRIG_CHANNELS, NULL, nset);
		wb_simrig_truth_reset(s);
		wb_simrig_generate(s, frames + (ntare + nset) * WB_SIMRIG_CHANNELS, NULL,
		                   n - ntare - nset);
		if (wb_simrig_truth(s, &tr) < 0) {
			fprintf(stderr, "simrun: no whole cycle to measure\n");
			return 2;
		}
		sum.mean_lift_n += tr.mean_lift_n / reps;
		sum.mean_power_w += tr.mean_power_w / reps;
		sum.crank_hz += tr.crank_hz / reps;
		wb_simrig_free(s);
		for (size_t i = 0; i < n; i++)
			for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
				ch[c][i] = frames[i * WB_SIMRIG_CHANNELS + c];
		if (noise > 0)
			for (size_t i = 0; i < n; i++)
				ch[WB_SIMRIG_TRIGGER][i] += noise * gauss(&ns);
		snprintf(path, sizeof(path), "%s/rep%02u.csv", dir, r + 1);
		FILE *f = fopen(path, "w");
		if (!f || wb_repfile_write(f, cfg.rate_hz, (const double *const *)ch, n) < 0 ||
		    fclose(f) != 0) {
			fprintf(stderr, "simrun: %s: %s\n", path, strerror(errno));
			return 1;
		}
	}
	printf("%.9g %.9g %.9g\n", sum.mean_lift_n, sum.mean_power_w, sum.crank_hz);
	for (int c = 0; c < WB_REPFILE_CHANNELS; c++)
		free(ch[c]);
	free(frames);
	return 0;
}
