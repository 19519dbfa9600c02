/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Simulated rig throughput: frames (nine channels each) per second that
 * wb_simrig_generate() makes on one thread, the crank held at 20 Hz, at a
 * few sample rates, with every imperfection on (the daemon's case), with
 * none of them (WB_SIMRIG_IDEAL) and with the noise-free loads asked for
 * too (what the tests do).
 *
 *   bench-simrig [SECONDS_OF_SIGNAL]
 *
 * Each figure is the best of three runs over blocks of 1024 frames (an
 * acquisition thread's buffer), after a second of spin-up; it is then
 * compared with the 200,000 frames/s the daemon needs in real time.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "simrig.h"

#define BLOCK 1024
#define NEEDED_FRAMES_PER_S 200000.0

static double now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Frames per second making seconds_of_signal of signal at rate_hz. */
static double run(double rate_hz, unsigned disable, int with_loads, double seconds_of_signal,
                  double *ret_check)
{
	struct wb_simrig_config cfg = { .rate_hz = rate_hz, .disable = disable, .seed = 1 };
	struct wb_simrig_truth steady;
	static double frames[BLOCK * WB_SIMRIG_CHANNELS], loads[BLOCK * WB_SIMRIG_LOADS];
	wb_error err;
	double best = 0, check = 0;

	if (wb_simrig_steady_truth(&cfg, 20, &steady, &err) < 0) {
		fprintf(stderr, "bench-simrig: %s\n", err.message);
		exit(1);
	}
	for (int rep = 0; rep < 3; rep++) {
		wb_simrig *s = wb_simrig_new(&cfg, &err);
		if (!s) {
			fprintf(stderr, "bench-simrig: %s\n", err.message);
			exit(1);
		}
		wb_simrig_set_drive(s, steady.mean_drive_v);
		for (size_t done = 0; done < (size_t)rate_hz; done += BLOCK)
			wb_simrig_generate(s, frames, with_loads ? loads : NULL, BLOCK);
		const size_t n = (size_t)(seconds_of_signal * rate_hz);
		const double t0 = now();
		size_t done;
		for (done = 0; done < n; done += BLOCK) {
			wb_simrig_generate(s, frames, with_loads ? loads : NULL, BLOCK);
			check += frames[WB_SIMRIG_SG0];
		}
		const double fps = (double)done / (now() - t0);
		if (fps > best)
			best = fps;
		s = wb_simrig_free(s);
	}
	*ret_check = check;
	return best;
}

int main(int argc, char **argv)
{
	const double seconds = argc > 1 ? atof(argv[1]) : 0;
	static const double rates[] = { 2000, 20000, 200000 };
	static const struct {
		const char *name;
		unsigned disable;
		int loads;
	} modes[] = {
		{ "everything on", 0, 0 },
		{ "ideal", WB_SIMRIG_IDEAL, 0 },
		{ "everything on + loads", 0, 1 },
	};
	double check = 0;

	printf("# simulated rig, crank at 20 Hz, blocks of %d frames of %d channels, one thread\n",
	       BLOCK, WB_SIMRIG_CHANNELS);
	printf("%-24s %10s %14s %12s\n", "mode", "rate_hz", "frames/s", "x needed");
	for (size_t mi = 0; mi < sizeof(modes) / sizeof(modes[0]); mi++)
		for (size_t ri = 0; ri < sizeof(rates) / sizeof(rates[0]); ri++) {
			/* Enough signal for about half a second of work at a few
			 * million frames a second, unless told. */
			const double secs = seconds > 0 ? seconds : 2e6 / rates[ri];
			double c;
			const double fps = run(rates[ri], modes[mi].disable, modes[mi].loads, secs,
			                       &c);
			check += c;
			printf("%-24s %10.0f %14.0f %12.1f\n", modes[mi].name, rates[ri], fps,
			       fps / NEEDED_FRAMES_PER_S);
		}
	/* Keeps the work from being optimised away. */
	printf("# checksum %.6g\n", check);
	return 0;
}
