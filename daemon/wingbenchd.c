/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbenchd: parses its arguments, builds the objects (the rig, the
 * store, the source, the runs, the control socket) and runs the loop
 * (STYLE.md: a main() only does that; the logic is in lib/ and in run.c,
 * control.c, acquire.c).
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <systemd/sd-event.h>
#include <time.h>
#include <unistd.h>

#include "config.h"
#include "control.h"
#include "paths.h"
#include "rig.h"
#include "run.h"
#include "source.h"
#include "store.h"

static void usage(FILE *f)
{
	fputs("usage: wingbenchd [--rig FILE] [--state-dir DIR] [--socket PATH]\n"
	      "                  [--sim-speed N] [--seed N]\n"
	      "\n"
	      "The force test stand's daemon: runs test runs (tare, motor on, settle and lock,\n"
	      "measure, for each repetition; then the analysis), keeps every raw trace, and\n"
	      "stores the results; `wingbench start`, `status`, `watch`, `stop` talk to it.\n"
	      "\n"
	      "  --rig FILE       the rig file; its [daq] source chooses comedi, sim or replay\n"
	      "  --state-dir DIR  the database (wingbench.db) and its traces\n"
	      "  --socket PATH    the control socket, when not given one by systemd\n"
	      "  --sim-speed N    a simulated or replayed stand N times faster than real time\n"
	      "                   (0: as fast as it can); a Comedi source takes only 1\n"
	      "  --seed N         the simulated rig's noise (default: from the clock)\n",
	      f);
}

static int64_t realtime_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Our own listening socket at path: a stale one (no daemon answers) is
 * replaced, a live one refused. */
static int own_socket(const char *path)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	int fd;

	if (strlen(path) >= sizeof(sa.sun_path)) {
		fprintf(stderr, "wingbenchd: %s: the socket path is too long\n", path);
		return -ENAMETOOLONG;
	}
	strcpy(sa.sun_path, path);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (fd < 0)
		return -errno;
	if (bind(fd, (struct sockaddr *)&sa, sizeof(sa)) < 0 && errno == EADDRINUSE) {
		int probe = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
		if (probe >= 0 && connect(probe, (struct sockaddr *)&sa, sizeof(sa)) == 0) {
			close(probe);
			close(fd);
			fprintf(stderr, "wingbenchd: %s: another wingbenchd is listening there\n",
			        path);
			return -EADDRINUSE;
		}
		if (probe >= 0)
			close(probe);
		unlink(path);
		if (bind(fd, (struct sockaddr *)&sa, sizeof(sa)) < 0) {
			int e = errno;
			close(fd);
			fprintf(stderr, "wingbenchd: %s: %s\n", path, strerror(e));
			return -e;
		}
	} else if (errno && access(path, F_OK) != 0) {
		int e = errno;
		close(fd);
		fprintf(stderr, "wingbenchd: %s: %s\n", path, strerror(e));
		return -e;
	}
	/* Anyone may connect; who may change anything is decided per request. */
	if (chmod(path, 0666) < 0 || listen(fd, WBD_CLIENTS_MAX) < 0) {
		int e = errno;
		close(fd);
		fprintf(stderr, "wingbenchd: %s: %s\n", path, strerror(e));
		return -e;
	}
	return fd;
}

struct daemon {
	wbd_runs *runs;
	wbd_control *control;
	bool stopping;
};

static int on_signal(sd_event_source *es, const struct signalfd_siginfo *si, void *userdata)
{
	struct daemon *d = userdata;

	(void)si;
	if (d->stopping)
		return 0;
	d->stopping = true;
	sd_notify(0, "STOPPING=1\nSTATUS=stopping: the repetition in flight is closed as aborted");
	wbd_control_shutdown(d->control);
	return sd_event_exit(sd_event_source_get_event(es), 0);
}

int main(int argc, char **argv)
{
	enum { O_RIG = 256, O_STATE, O_SOCKET, O_SPEED, O_SEED, O_VERSION };
	static const struct option options[] = {
		{ "rig", required_argument, NULL, O_RIG },
		{ "state-dir", required_argument, NULL, O_STATE },
		{ "socket", required_argument, NULL, O_SOCKET },
		{ "sim-speed", required_argument, NULL, O_SPEED },
		{ "seed", required_argument, NULL, O_SEED },
		{ "version", no_argument, NULL, O_VERSION },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	const char *rig_path = wb_default_rig_path(), *state_dir = wb_default_state_dir();
	const char *socket_path = wb_default_socket_path();
	double speed = 1;
	unsigned long long seed = 0;
	struct daemon d = { 0 };
	wb_rig *rig = NULL;
	wb_store *store = NULL;
	wb_source *src = NULL;
	sd_event *e = NULL;
	char *db_path = NULL, *end;
	wb_error err;
	int c, fd = -1, rc = 1, r;

	while ((c = getopt_long(argc, argv, "h", options, NULL)) != -1) {
		switch (c) {
		case O_RIG:
			rig_path = optarg;
			break;
		case O_STATE:
			state_dir = optarg;
			break;
		case O_SOCKET:
			socket_path = optarg;
			break;
		case O_SPEED:
			speed = strtod(optarg, &end);
			if (*end || !(speed >= 0 && speed <= 1000)) {
				fprintf(stderr,
				        "wingbenchd: --sim-speed: expected 0 to 1000, got \"%s\"\n",
				        optarg);
				return 2;
			}
			break;
		case O_SEED:
			seed = strtoull(optarg, &end, 10);
			if (*end || !*optarg) {
				fprintf(stderr,
				        "wingbenchd: --seed: expected a whole number, got \"%s\"\n",
				        optarg);
				return 2;
			}
			break;
		case O_VERSION:
			puts("wingbenchd " WB_VERSION);
			return 0;
		case 'h':
			usage(stdout);
			return 0;
		default:
			usage(stderr);
			return 2;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "wingbenchd: unexpected argument \"%s\"\n", argv[optind]);
		return 2;
	}

	/* The rig, its source given (no silent fallback to the simulated rig). */
	rig = wb_rig_read_file(rig_path, &err);
	if (!rig || wb_rig_require_source(rig, &err) < 0) {
		wb_error_print(stderr, "wingbenchd", &err);
		rc = 2;
		goto out;
	}
	/* The state folder: there, and ours to write. */
	struct stat st;
	if (stat(state_dir, &st) < 0 || !S_ISDIR(st.st_mode) ||
	    access(state_dir, W_OK | X_OK) < 0) {
		fprintf(stderr,
		        "wingbenchd: %s: %s: the state folder must be a folder wingbenchd may "
		        "write\n",
		        state_dir, errno ? strerror(errno) : "not a folder");
		goto out;
	}
	if (asprintf(&db_path, "%s/wingbench.db", state_dir) < 0)
		goto out;
	store = wb_store_open(db_path, WB_STORE_CREATE, &err);
	if (!store) {
		wb_error_print(stderr, "wingbenchd", &err);
		goto out;
	}
	{
		struct wb_store_recovery rec;
		unsigned aborted = 0;
		if (wb_store_recover(store, &rec, &err) < 0 ||
		    wbd_runs_recover(store, &aborted, &err) < 0) {
			wb_error_print(stderr, "wingbenchd", &err);
			goto out;
		}
		if (rec.removed || rec.quarantined || aborted)
			fprintf(stderr,
			        "wingbenchd: after an unclean stop: %u run%s marked aborted (traces "
			        "kept), %u staging folder%s removed, %u run folder%s quarantined\n",
			        aborted, aborted == 1 ? "" : "s", rec.removed,
			        rec.removed == 1 ? "" : "s", rec.quarantined,
			        rec.quarantined == 1 ? "" : "s");
	}
	src = wb_source_new(rig, speed, &err);
	if (!src) {
		wb_error_print(stderr, "wingbenchd", &err);
		rc = wb_error_is_input(&err) ? 2 : 1;
		goto out;
	}

	/* The loop: signals as its sources, the watchdog it keeps. */
	sigset_t ss;
	sigemptyset(&ss);
	sigaddset(&ss, SIGTERM);
	sigaddset(&ss, SIGINT);
	sigprocmask(SIG_BLOCK, &ss, NULL);
	signal(SIGPIPE, SIG_IGN);
	r = sd_event_default(&e);
	if (r >= 0)
		r = sd_event_add_signal(e, NULL, SIGTERM, on_signal, &d);
	if (r >= 0)
		r = sd_event_add_signal(e, NULL, SIGINT, on_signal, &d);
	if (r >= 0)
		r = sd_event_set_watchdog(e, true);
	if (r < 0) {
		fprintf(stderr, "wingbenchd: the event loop: %s\n", strerror(-r));
		goto out;
	}
	/* The socket systemd gives (wingbenchd.socket), else our own. */
	r = sd_listen_fds(1);
	if (r == 1) {
		fd = SD_LISTEN_FDS_START;
		int fl = fcntl(fd, F_GETFL);
		if (fl >= 0)
			fcntl(fd, F_SETFL, fl | O_NONBLOCK);
	} else {
		fd = own_socket(socket_path);
		if (fd < 0)
			goto out;
	}
	const struct wbd_info info = {
		.version = WB_VERSION,
		.rig_path = rig->path,
		.source_kind = wb_source_get_info(src)->kind,
		.rate_hz = wb_source_get_info(src)->rate_hz,
		.started_at_ns = realtime_ns(),
	};
	d.control = wbd_control_new(e, fd, store, &info);
	if (!d.control) {
		fprintf(stderr, "wingbenchd: the control socket: %s\n", strerror(errno));
		goto out;
	}
	fd = -1;
	d.runs = wbd_runs_new(e, store, rig, src, seed, wbd_control_notify, d.control, &err);
	if (!d.runs) {
		wb_error_print(stderr, "wingbenchd", &err);
		goto out;
	}
	wbd_control_set_runs(d.control, d.runs);

	sd_notifyf(0, "READY=1\nSTATUS=ready: %s source at %g Hz, database %s",
	           wb_source_get_info(src)->kind, wb_source_get_info(src)->rate_hz, db_path);
	fprintf(stderr, "wingbenchd: ready: %s source at %g Hz, database %s\n",
	        wb_source_get_info(src)->kind, wb_source_get_info(src)->rate_hz, db_path);
	r = sd_event_loop(e);
	rc = r < 0 ? 1 : 0;
	if (r < 0)
		fprintf(stderr, "wingbenchd: the event loop: %s\n", strerror(-r));
out:
	/* The run in flight closed as aborted, its trace kept. */
	d.runs = wbd_runs_free(d.runs, "wingbenchd was stopped (SIGTERM) during the run");
	d.control = wbd_control_free(d.control);
	if (fd >= 0)
		close(fd);
	wb_source_free(src);
	wb_store_close(store);
	wb_rig_free(rig);
	sd_event_unref(e);
	free(db_path);
	return rc;
}
