/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "crashpoint.h"

#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

static pthread_once_t once = PTHREAD_ONCE_INIT;
static unsigned long crash_at;
static const char *log_path;
static atomic_ulong count;

static void read_env(void)
{
	const char *at = getenv("WB_CRASH_AT");

	crash_at = at && *at ? strtoul(at, NULL, 10) : 0;
	log_path = getenv("WB_CRASH_LOG");
	if (log_path && !*log_path)
		log_path = NULL;
}

void wb_crash_point(const char *where)
{
	unsigned long n;

	pthread_once(&once, read_env);
	if (!crash_at && !log_path)
		return;
	n = atomic_fetch_add(&count, 1) + 1;
	if (log_path) {
		FILE *f = fopen(log_path, "a");
		if (f) {
			fprintf(f, "%lu %s\n", n, where);
			fclose(f);
		}
	}
	if (n == crash_at)
		raise(SIGKILL);
}
