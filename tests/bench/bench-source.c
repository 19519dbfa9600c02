/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The simulated source in real time, as the daemon runs it: an
 * acquisition thread reads the source (speed 1, reads of up to 8192
 * frames, 100 ms timeout) and writes every frame into a lib/ring.h ring;
 * a consumer thread wakes every 10 ms and drains the ring in reads of up
 * to 8192 frames, checking that the indices follow on. The crank is
 * driven at its 20 Hz steady state. Nine channels a frame.
 *
 *   bench-source [--seconds S] [--cpu-seconds S] [--rates R1,R2,...] [--all]
 *
 * For each rate (default 50, 100, 200, 400, 800 kHz and 1 MHz, the rig
 * file's limit), S seconds (default 60) of acquisition: whether it held
 * (no -EPIPE from the source, no frame dropped by a full ring, every frame
 * handed on and consumed), the CPU time the process used per second of
 * acquisition, the fullest the ring was. Stops stepping at the first rate
 * that does not hold unless --all. Then the CPU time per second of
 * acquisition at the rig's 2 kHz over --cpu-seconds (default S).
 */
#include <errno.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "ring.h"
#include "rig.h"
#include "simrig.h"
#include "source.h"

#define READ_MAX 8192
#define CONSUMER_PERIOD_NS 10000000
#define C9 WB_SOURCE_CHANNELS

struct bench {
	wb_source *src;
	wb_ring *ring;
	atomic_bool stop;
	/* The acquisition thread's. */
	uint64_t handed;
	ssize_t read_error;
	bool index_gap;
	/* The consumer's. */
	uint64_t consumed;
	size_t ring_max;
	bool consumer_gap;
	double check;
};

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static double cpu_s(void)
{
	struct rusage ru;
	getrusage(RUSAGE_SELF, &ru);
	return (double)(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
	       (double)(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-6;
}

static void *acquire(void *arg)
{
	struct bench *b = arg;
	double *buf = malloc(READ_MAX * C9 * sizeof(double));

	if (!buf)
		abort();
	while (!atomic_load_explicit(&b->stop, memory_order_relaxed)) {
		uint64_t first;
		ssize_t n = wb_source_read(b->src, buf, READ_MAX, 100, &first);
		if (n < 0) {
			b->read_error = n;
			wb_ring_set_error(b->ring, (int)n);
			break;
		}
		if (first != b->handed)
			b->index_gap = true;
		b->handed += (uint64_t)n;
		/* What does not fit is counted as dropped by the ring. */
		wb_ring_write(b->ring, buf, (size_t)n);
	}
	free(buf);
	return NULL;
}

static void drain(struct bench *b, double *buf)
{
	size_t avail = wb_ring_available(b->ring);
	uint64_t first;
	size_t n;

	if (avail > b->ring_max)
		b->ring_max = avail;
	while ((n = wb_ring_read(b->ring, buf, READ_MAX, &first)) > 0) {
		if (first != b->consumed)
			b->consumer_gap = true;
		b->consumed += n;
		b->check += buf[(n - 1) * C9 + 2];
	}
}

static void *consume(void *arg)
{
	struct bench *b = arg;
	double *buf = malloc(READ_MAX * C9 * sizeof(double));
	struct timespec t;

	if (!buf)
		abort();
	clock_gettime(CLOCK_MONOTONIC, &t);
	while (!atomic_load_explicit(&b->stop, memory_order_relaxed)) {
		t.tv_nsec += CONSUMER_PERIOD_NS;
		if (t.tv_nsec >= 1000000000) {
			t.tv_nsec -= 1000000000;
			t.tv_sec++;
		}
		clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &t, NULL);
		drain(b, buf);
	}
	free(buf);
	return NULL;
}

struct result {
	bool held;
	double cpu_per_s;
	double frames_per_s;
	size_t ring_max;
	uint64_t dropped;
	ssize_t read_error;
};

static struct result run(double rate_hz, double seconds)
{
	char text[128];
	struct bench b;
	struct result res = { 0 };
	struct wb_simrig_config cfg = { .rate_hz = rate_hz };
	struct wb_simrig_truth steady;
	wb_error err;
	pthread_t ta, tc;

	memset(&b, 0, sizeof(b));
	snprintf(text, sizeof(text), "[daq]\nsource = sim\nrate_hz = %.17g\n", rate_hz);
	wb_rig *rig = wb_rig_parse(text, strlen(text), "bench.ini", &err);
	if (!rig || !(b.src = wb_source_new(rig, 1, &err)) ||
	    wb_simrig_steady_truth(&cfg, 20, &steady, &err) < 0) {
		fprintf(stderr, "bench-source: %s: %s\n", err.field, err.message);
		exit(1);
	}
	/* A quarter of a second of frames: 25 of the consumer's periods. */
	size_t cap = (size_t)(rate_hz / 4) > 4 * READ_MAX ? (size_t)(rate_hz / 4) : 4 * READ_MAX;
	b.ring = wb_ring_new(cap, C9);
	if (!b.ring) {
		fprintf(stderr, "bench-source: ring: %s\n", strerror(errno));
		exit(1);
	}
	if (wb_source_start(b.src, &err) < 0 ||
	    wb_source_set_drive(b.src, steady.mean_drive_v, &err) < 0) {
		fprintf(stderr, "bench-source: %s\n", err.message);
		exit(1);
	}
	const double c0 = cpu_s(), t0 = now_s();
	pthread_create(&ta, NULL, acquire, &b);
	pthread_create(&tc, NULL, consume, &b);
	while (now_s() - t0 < seconds && b.read_error == 0) {
		struct timespec ts = { 0, 50000000 };
		nanosleep(&ts, NULL);
	}
	atomic_store(&b.stop, true);
	pthread_join(ta, NULL);
	pthread_join(tc, NULL);
	const double elapsed = now_s() - t0, cpu = cpu_s() - c0;
	double *buf = malloc(READ_MAX * C9 * sizeof(double));
	drain(&b, buf);
	free(buf);
	wb_source_stop(b.src);

	res.dropped = wb_ring_dropped(b.ring);
	res.read_error = b.read_error;
	res.ring_max = b.ring_max;
	res.cpu_per_s = cpu / elapsed;
	res.frames_per_s = (double)b.consumed / elapsed;
	/* Every frame due handed on (to the period and the last read's
	 * timeout) and consumed, none lost. */
	res.held = b.read_error == 0 && res.dropped == 0 && !b.index_gap && !b.consumer_gap &&
	           b.consumed == b.handed && (double)b.handed >= (elapsed - 0.2) * rate_hz;
	wb_ring_free(b.ring);
	wb_source_free(b.src);
	wb_rig_free(rig);
	return res;
}

static void print(double rate_hz, double seconds, const struct result *r)
{
	printf("%9.0f Hz x 9 ch, %5.1f s: %-4s  %9.0f frames/s  cpu %6.3f s/s  ring max %7zu",
	       rate_hz, seconds, r->held ? "held" : "LOST", r->frames_per_s, r->cpu_per_s,
	       r->ring_max);
	if (r->read_error)
		printf("  read: %s", strerror((int)-r->read_error));
	if (r->dropped)
		printf("  dropped %" PRIu64, r->dropped);
	printf("\n");
	fflush(stdout);
}

int main(int argc, char **argv)
{
	double seconds = 60, cpu_seconds = -1;
	double rates[32] = { 50e3, 100e3, 200e3, 400e3, 800e3, 1e6 };
	size_t nrates = 6;
	bool all = false;

	for (int i = 1; i < argc; i++) {
		if (strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
			seconds = strtod(argv[++i], NULL);
		} else if (strcmp(argv[i], "--cpu-seconds") == 0 && i + 1 < argc) {
			cpu_seconds = strtod(argv[++i], NULL);
		} else if (strcmp(argv[i], "--rates") == 0 && i + 1 < argc) {
			char *p = argv[++i];
			nrates = 0;
			while (*p && nrates < 32) {
				rates[nrates++] = strtod(p, &p);
				if (*p == ',')
					p++;
				else
					break;
			}
		} else if (strcmp(argv[i], "--all") == 0) {
			all = true;
		} else {
			fprintf(stderr, "usage: bench-source [--seconds S] [--cpu-seconds S] "
			                "[--rates R1,R2,...] [--all]\n");
			return 2;
		}
	}
	if (!(seconds > 0) || (cpu_seconds != -1 && !(cpu_seconds > 0))) {
		fprintf(stderr, "bench-source: durations must be above 0 s\n");
		return 2;
	}
	if (cpu_seconds < 0)
		cpu_seconds = seconds;

	printf("simulated source in real time, through the ring (reads of %d frames, consumer "
	       "every %d ms)\n",
	       READ_MAX, CONSUMER_PERIOD_NS / 1000000);
	double best = 0;
	for (size_t i = 0; i < nrates; i++) {
		struct result r = run(rates[i], seconds);
		print(rates[i], seconds, &r);
		if (r.held && rates[i] > best)
			best = rates[i];
		if (!r.held && !all)
			break;
	}
	printf("highest rate held: %.0f Hz per channel (target 200000)\n", best);
	struct result r = run(2000, cpu_seconds);
	print(2000, cpu_seconds, &r);
	printf("at 2 kHz: %.2f ms of CPU per second of acquisition\n", r.cpu_per_s * 1e3);
	return 0;
}
