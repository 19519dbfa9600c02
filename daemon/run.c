/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The daemon's test runs: see run.h. */
#include "run.h"
#include "clock.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/eventfd.h>
#include <time.h>
#include <unistd.h>

#include "acquire.h"
#include "atical.h"
#include "cheby2.h"
#include "json.h"
#include "edges.h"
#include "live.h"
#include "lock.h"
#include "pipeline.h"
#include "repfile.h"
#include "results-json.h"
#include "ring.h"
#include "sha256.h"
#include "storedrun.h"
#include "trace.h"

/* The ring holds 4 s of frames at any rate, at least 64 Ki frames. */
#define RING_SECONDS 4
/* Without a drive, the technician runs the motor: the frequency need only
 * be within what the analysis accepts. */
#define UNDRIVEN_TOLERANCE 0.10
/* The live view: points a second, sent in blocks this often. */
#define LIVE_RATE_HZ 100
#define LIVE_BLOCK_NS 100000000
/* Progress notifications at most this often. */
#define PROGRESS_NS 250000000
#define TICK_RUN_US 100000
#define TICK_IDLE_US 1000000
/* The loop's longest wait for another writer's lock on the database (an
 * import): past it, what was to be written waits in memory and is tried
 * again, after RETRY_FIRST_MS, doubling to RETRY_MAX_MS. */
#define STORE_BUSY_MS 20
#define RETRY_FIRST_MS 100
#define RETRY_MAX_MS 2000

enum phase { PH_IDLE, PH_TARE, PH_SETTLE, PH_MEASURE, PH_ANALYSE };

/* The repetition in flight. */
struct rep {
	unsigned index; /* 1-based */
	uint64_t tare_n, settle_n, total_n;
	enum phase phase;
	wb_trace_writer *w;
	char *rel, *abs;
	double bias_sum[WB_SOURCE_CHANNELS];
	double bias[6];
	/* Crank trigger edges, as filters/edges.c finds them. */
	struct wb_edge_detector edges_det;
	double last_edge; /* fractional frame index; < 0: none yet */
	uint64_t edges;
	double freq_hz; /* the last cycle's */
	/* The measurement window's first edge and how many: its mean
	 * frequency is what the repetition's row records, as import does. */
	double meas_first_edge;
	uint64_t meas_edges;
	wb_lock *lock;
	bool locked;
	double drive_v;
	uint64_t saturated;
	/* The live view. */
	wb_live *live;
	size_t live_every, live_count;
	double *live_t, *live_lift;
	size_t live_n, live_cap;
	int64_t live_sent_ns, progress_ns;
};

/* A run, queued or in progress. */
struct run {
	int64_t id;
	struct wbd_run_request req;
	char *wing, *operator_name;
	unsigned reps;
	double tare_s, settle_s, measure_s;
	wb_rig *rig; /* the rig as the run records it (its times) */
	wb_pipeline *p;
	double lift_row[6]; /* calibration's lift row, signed */
	struct wb_store_rep *done_reps;
	size_t ndone;
	/* What the database has of it: its rows are written in order, and
	 * what a locked database refused waits here (save_pending()). */
	bool started, started_saved;
	size_t reps_saved; /* of done_reps */
	bool ended;        /* its end state to record: no longer r->cur */
	enum wb_store_run_state end;
	char why[WB_ERROR_MESSAGE_MAX + 64]; /* "": none */
	bool analysed;                       /* fs and res to record */
	struct wb_filter_settings fs;
	struct wb_result res; /* pointing into p */
	json_t *results;      /* run.results's, "analysis" added once stored */
	struct run *next;
};

struct analysis_job {
	pthread_t thread;
	bool started;
	struct run *run;
	const wb_store *store;
	int efd;
	int r;
	wb_error err;
	struct wb_result res;
	struct wb_filter_settings fs;
};

struct wbd_runs {
	sd_event *e;
	wb_store *store;
	const wb_rig *rig;
	wb_source *src;
	uint64_t seed;
	wbd_notify_fn notify;
	void *userdata;
	wb_ring *ring;
	double *chunk;
	wbd_acquire *acq;
	int efd; /* the acquisition thread's wake-ups */
	sd_event_source *io, *timer;
	struct run *queue; /* first is the one in progress once started */
	struct run *cur;
	/* Ended runs whose rows wait to be written, oldest first. */
	struct run *unsaved;
	sd_event_source *retry;
	unsigned retry_ms;  /* 0: nothing waits */
	bool stopping;      /* wbd_runs_free(): one last try, at its end */
	int64_t pending_ns; /* since when rows wait */
	int save_err;
	wb_error save_e; /* why the last try failed */
	struct rep rep;
	struct analysis_job job;
	int aefd; /* the analysis worker's wake-up */
	sd_event_source *aio;
};

/* A notification to the clients: msg is a whole one (lib/rpc.h's
 * wb_rpc_notify_*()), taken. */
static void notify_msg(wbd_runs *r, const char *method, json_t *msg)
{
	if (r->notify && msg)
		r->notify(method, msg, r->userdata);
	json_decref(msg);
}

static void run_free(struct run *run)
{
	if (!run)
		return;
	free(run->wing);
	free(run->operator_name);
	wb_pipeline_free(run->p);
	wb_rig_free(run->rig);
	wb_store_reps_free(run->done_reps, run->ndone);
	json_decref(run->results);
	free(run);
}

static void notify_state(wbd_runs *r, int64_t id, enum wb_store_run_state st, const char *why)
{
	const struct wb_rpc_run_state s = { .run = id, .state = st, .reason = why };

	notify_msg(r, "run.state", wb_rpc_notify_run_state(&s));
}

static void start_next(wbd_runs *r);

/* ---- saving: what waits for the database ------------------------------------ */

/* Whether run has what the database has not. */
static bool run_unsaved(const struct run *run)
{
	return run->ended || (run->started && !run->started_saved) || run->reps_saved < run->ndone;
}

/* Writes what the database has not of run, as one transaction: its start,
 * its repetitions' rows, its analysis and its end state. */
static int run_save(wbd_runs *r, struct run *run, int64_t *ret_analysis_id, wb_error *e)
{
	int64_t aid = 0;
	int ret = wb_store_begin(r->store, e);

	if (ret < 0)
		return ret;
	if (run->started && !run->started_saved)
		ret = wb_store_run_set_state(r->store, run->id, WB_STORE_RUN_RUNNING, NULL, e);
	for (size_t i = run->reps_saved; ret == 0 && i < run->ndone; i++)
		ret = wb_store_rep_add(r->store, run->id, &run->done_reps[i], e);
	if (ret == 0 && run->ended && run->analysed)
		ret = wb_pipeline_save(run->p, r->store, run->id, &run->fs, &run->res, &aid, e);
	if (ret == 0 && run->ended)
		ret = wb_store_run_set_state(r->store, run->id, run->end,
		                             run->why[0] ? run->why : NULL, e);
	if (ret == 0)
		ret = wb_store_commit(r->store, e);
	else
		wb_store_rollback(r->store, NULL);
	if (ret < 0)
		return ret;
	run->started_saved = run->started;
	run->reps_saved = run->ndone;
	*ret_analysis_id = aid;
	return 0;
}

/* An ended run is in the database: the clients told, as the protocol
 * says, only now. */
static void run_saved(wbd_runs *r, struct run *run, int64_t analysis_id)
{
	if (run->results) {
		json_object_set_new(run->results, "analysis",
		                    json_integer((json_int_t)analysis_id));
		notify_msg(r, "run.results", wb_rpc_notify_run_results(run->id, run->results));
		run->results = NULL;
	}
	notify_state(r, run->id, run->end, run->why[0] ? run->why : NULL);
}

/*
 * Writes what waits, oldest first: the ended runs', then the run in
 * progress's. Where the database refuses (another writer holds its lock
 * past STORE_BUSY_MS), the rest stays in memory, in order, and the retry
 * timer tries again, backing off; nothing is dropped. Logs once when the
 * rows begin to wait (and when the cause changes), once when they are in.
 */
static void save_pending(wbd_runs *r)
{
	int64_t aid, id = 0;
	uint64_t now;
	int ret = 0;

	if (r->stopping)
		return;
	while (ret == 0 && r->unsaved) {
		struct run *run = r->unsaved;
		id = run->id;
		ret = run_save(r, run, &aid, &r->save_e);
		if (ret == 0) {
			r->unsaved = run->next;
			run_saved(r, run, aid);
			run_free(run);
		}
	}
	if (ret == 0 && r->cur && run_unsaved(r->cur)) {
		id = r->cur->id;
		ret = run_save(r, r->cur, &aid, &r->save_e);
	}
	if (ret == 0) {
		if (r->retry_ms) {
			fprintf(stderr, "wingbenchd: the rows that waited %.1f s are written\n",
			        (double)(wb_clock_ns() - r->pending_ns) / 1e9);
			sd_event_source_set_enabled(r->retry, SD_EVENT_OFF);
		}
		r->retry_ms = 0;
		r->save_err = 0;
		return;
	}
	if (!r->retry_ms)
		r->pending_ns = wb_clock_ns();
	if (!r->retry_ms || ret != r->save_err)
		fprintf(stderr,
		        "wingbenchd: run %" PRId64 ": %s: its rows wait in memory (status: "
		        "results_pending) and are tried again until written\n",
		        id, r->save_e.message);
	r->save_err = ret;
	r->retry_ms = !r->retry_ms                      ? RETRY_FIRST_MS
	              : r->retry_ms >= RETRY_MAX_MS / 2 ? RETRY_MAX_MS
	                                                : 2 * r->retry_ms;
	if (sd_event_now(r->e, CLOCK_MONOTONIC, &now) >= 0)
		sd_event_source_set_time(r->retry, now + (uint64_t)r->retry_ms * 1000);
	sd_event_source_set_enabled(r->retry, SD_EVENT_ONESHOT);
}

static int on_retry(sd_event_source *es, uint64_t usec, void *userdata)
{
	(void)es;
	(void)usec;
	save_pending(userdata);
	return 0;
}

/* Run, no longer r->cur nor queued, ended as st (why: its reason, or
 * NULL): recorded after what waits before it, the clients told then. */
static void run_ended(wbd_runs *r, struct run *run, enum wb_store_run_state st, const char *why)
{
	struct run **tail = &r->unsaved;

	run->ended = true;
	run->end = st;
	snprintf(run->why, sizeof(run->why), "%s", why ? why : "");
	run->next = NULL;
	while (*tail)
		tail = &(*tail)->next;
	*tail = run;
	save_pending(r);
}

/* wbd_runs_free(): what still waits, tried once more with the store's
 * usual busy timeout, then what could not be written said in the log. The
 * traces stay; the next start records them (wbd_runs_recover()). */
static void save_last(wbd_runs *r)
{
	r->stopping = false;
	wb_store_set_busy_timeout(r->store, WB_STORE_BUSY_TIMEOUT_MS);
	save_pending(r);
	while (r->unsaved) {
		struct run *run = r->unsaved;
		fprintf(stderr,
		        "wingbenchd: run %" PRId64 ": not written to the database (%s): %s%zu "
		        "repetition row(s)%s and its state %s; its traces are kept (%s%s%s), "
		        "recorded at the next start, the run aborted, for `wingbench replay`\n",
		        run->id, r->save_e.message,
		        run->started && !run->started_saved ? "its start, " : "",
		        run->ndone - run->reps_saved, run->analysed ? ", its analysis" : "",
		        wb_store_run_state_name(run->end), wb_store_trace_dir(r->store),
		        run->ndone ? "/" : "", run->ndone ? run->done_reps[0].trace_path : "");
		r->unsaved = run->next;
		run_free(run);
	}
}

/* ---- queueing ------------------------------------------------------------ */

static char *format_number(double x)
{
	char *s;
	return asprintf(&s, "%.17g", x) < 0 ? NULL : s;
}

/* The run's rig: the daemon's with the run's times, as text and parsed;
 * and its pipeline, which checks the frequency against the rate, the tare
 * against a sample. */
static int make_run_rig(wbd_runs *r, struct run *run, char **ret_text, wb_error *ret_err)
{
	const char *names[] = { "run.tare_s", "run.settle_s", "run.measure_s", "run.repetitions" };
	char *values[4] = { format_number(run->tare_s), format_number(run->settle_s),
		            format_number(run->measure_s), NULL };
	char *text = NULL;
	int ret = 0;

	if (asprintf(&values[3], "%u", run->reps) < 0)
		values[3] = NULL;
	if (values[0] && values[1] && values[2] && values[3])
		text = wb_rig_text_with(r->rig, names, (const char *const *)values, 4);
	for (int i = 0; i < 4; i++)
		free(values[i]);
	if (!text)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	/* Parsed as the rig file it came from, so relative paths (the
	 * calibration) resolve the same. */
	run->rig = wb_rig_parse(text, strlen(text), r->rig->path, ret_err);
	if (!run->rig) {
		ret = -errno;
		free(text);
		return ret;
	}
	run->p = wb_pipeline_new_from_rig(run->rig, run->req.params.freq_hz, ret_err);
	if (!run->p) {
		ret = -errno;
		free(text);
		return ret;
	}
	*ret_text = text;
	return 0;
}

/* The times: the request's, or the rig's. */
static int resolve_times(const wbd_runs *r, const struct wbd_run_request *req, struct run *run,
                         wb_error *ret_err)
{
	run->reps = req->reps ? req->reps : r->rig->run.repetitions;
	run->tare_s = isnan(req->tare_s) ? r->rig->run.tare_s : req->tare_s;
	run->settle_s = isnan(req->settle_s) ? r->rig->run.settle_s : req->settle_s;
	run->measure_s = isnan(req->measure_s) ? r->rig->run.measure_s : req->measure_s;
	if (run->reps < 1 || run->reps > 1000)
		return wb_error_invalid(ret_err, "reps", "expected 1 to 1000 repetitions, got %u",
		                        run->reps);
	if (!(run->tare_s > 0 && run->tare_s <= 60))
		return wb_error_invalid(ret_err, "tare_s",
		                        "expected a tare above 0 s, at most 60 s");
	if (!(run->settle_s >= 0 && run->settle_s <= 600))
		return wb_error_invalid(ret_err, "settle_s",
		                        "expected a settle time of 0 to 600 s");
	if (!(run->measure_s > 0 && run->measure_s <= 3600))
		return wb_error_invalid(ret_err, "measure_s",
		                        "expected a measurement above 0 s, at most 3600 s");
	/* The controller sees a lock after so many cycles at the least; from
	 * rest the motor takes longer (lib/lock.h), which the time-out tells. */
	if (run->settle_s * req->params.freq_hz < WB_LOCK_MIN_CYCLES)
		return wb_error_invalid(ret_err, "settle_s",
		                        "%g s at %g Hz is less than the %d crank cycles the motor "
		                        "controller needs to see a lock",
		                        run->settle_s, req->params.freq_hz, WB_LOCK_MIN_CYCLES);
	/* Two whole cycles at least in the measurement window. */
	if (run->measure_s * req->params.freq_hz < 2)
		return wb_error_invalid(ret_err, "measure_s",
		                        "%g s at %g Hz is less than two crank cycles",
		                        run->measure_s, req->params.freq_hz);
	return 0;
}

/* The run req asks for, checked against the rig and set up (its rig,
 * its pipeline) but not recorded: 0 with *ret_run and its rig file's
 * text, or a negative errno. */
static int run_new(wbd_runs *r, const struct wbd_run_request *req, struct run **ret_run,
                   char **ret_rig_text, wb_error *ret_err)
{
	struct run *run = calloc(1, sizeof(*run));
	int ret;

	*ret_rig_text = NULL;
	if (!run)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	ret = wb_run_params_check(&req->params, ret_err);
	if (ret == 0)
		ret = resolve_times(r, req, run, ret_err);
	if (ret < 0)
		goto fail;
	run->req = *req;
	run->wing = strdup(req->params.wing);
	run->operator_name = req->params.operator_name ? strdup(req->params.operator_name) : NULL;
	if (!run->wing || (req->params.operator_name && !run->operator_name)) {
		ret = wb_error_errno(ret_err, ENOMEM, NULL);
		goto fail;
	}
	run->req.params.wing = run->wing;
	run->req.params.operator_name = run->operator_name;
	ret = make_run_rig(r, run, ret_rig_text, ret_err);
	if (ret < 0)
		goto fail;
	*ret_run = run;
	return 0;
fail:
	free(*ret_rig_text);
	*ret_rig_text = NULL;
	run_free(run);
	return ret;
}

int wbd_runs_check(wbd_runs *r, const struct wbd_run_request *req, wb_error *ret_err)
{
	struct run *run;
	char *rig_text;
	int ret = run_new(r, req, &run, &rig_text, ret_err);

	if (ret == 0) {
		free(rig_text);
		run_free(run);
	}
	return ret;
}

int wbd_runs_queue(wbd_runs *r, const struct wbd_run_request *req, int64_t *ret_run_id,
                   wb_error *ret_err)
{
	struct run *run;
	char *rig_text;
	int ret = run_new(r, req, &run, &rig_text, ret_err);

	if (ret < 0)
		return ret;
	{
		const wb_atical *cal = wb_pipeline_calibration(run->p);
		const wb_atical_info *ci = wb_atical_get_info(cal);
		double m[6][6];
		size_t cal_len;
		struct wb_store_calibration scal = {
			.contents = wb_pipeline_calibration_text(run->p, &cal_len),
			.serial = ci->serial,
			.force_units = ci->force_units,
			.torque_units = ci->torque_units,
		};
		const char *kind = wb_source_get_info(r->src)->kind;
		struct wb_store_run sr = {
			.freq_hz = req->params.freq_hz,
			.amplitude_deg = req->params.amplitude_deg,
			.k = req->params.k,
			.reps_planned = run->reps,
			.tare_s = run->tare_s,
			.settle_s = run->settle_s,
			.measure_s = run->measure_s,
			.operator_name = req->params.operator_name,
			.state = WB_STORE_RUN_QUEUED,
			.source = strcmp(kind, "comedi") == 0   ? WB_STORE_SOURCE_COMEDI
			          : strcmp(kind, "replay") == 0 ? WB_STORE_SOURCE_REPLAY
			                                        : WB_STORE_SOURCE_SIM,
		};
		wb_pipeline_file_matrix(run->p, scal.matrix);
		wb_atical_matrix(cal, m);
		for (int g = 0; g < 6; g++)
			run->lift_row[g] = run->rig->sensor.lift_sign *
			                   m[run->rig->sensor.lift_axis][g];
		ret = wb_store_begin(r->store, ret_err);
		if (ret == 0)
			ret = wb_store_wing_get_or_add(r->store, req->params.wing,
			                               req->params.inner_mm, req->params.outer_mm,
			                               req->params.mass_g, &sr.wing_id, ret_err);
		if (ret == 0)
			ret = wb_store_calibration_get_or_add(r->store, &scal, &sr.calibration_id,
			                                      ret_err);
		if (ret == 0)
			ret = wb_store_rig_get_or_add(r->store, rig_text, &sr.rig_id, ret_err);
		if (ret == 0)
			ret = wb_store_run_add(r->store, &sr, &run->id, ret_err);
		if (ret == 0)
			ret = wb_store_commit(r->store, ret_err);
		else
			wb_store_rollback(r->store, NULL);
		if (ret < 0)
			goto fail;
	}
	free(rig_text);
	/* At the end of the queue. */
	struct run **tail = &r->queue;
	while (*tail)
		tail = &(*tail)->next;
	*tail = run;
	*ret_run_id = run->id;
	notify_state(r, run->id, WB_STORE_RUN_QUEUED, NULL);
	start_next(r);
	return 0;

fail:
	free(rig_text);
	run_free(run);
	return ret;
}

/* ---- a repetition -------------------------------------------------------- */

static void rep_clear(struct rep *rep)
{
	wb_trace_writer_free(rep->w);
	wb_live_free(rep->live);
	wb_lock_free(rep->lock);
	free(rep->rel);
	free(rep->abs);
	free(rep->live_t);
	free(rep->live_lift);
	memset(rep, 0, sizeof(*rep));
}

static void start_next(wbd_runs *r);
static int rep_start(wbd_runs *r, wb_error *ret_err);

/* The JSON of the run's parameters, as a trace header records them. */
static char *params_text(const struct run *run, unsigned rep)
{
	json_t *o = wb_run_params_json(&run->req.params);
	char *t;

	if (!o || json_object_set_new(o, "run", json_integer((json_int_t)run->id)) < 0 ||
	    json_object_set_new(o, "repetition", json_integer(rep)) < 0 ||
	    json_object_set_new(o, "repetitions", json_integer(run->reps)) < 0) {
		json_decref(o);
		return NULL;
	}
	t = wb_json_encode(o, 0, NULL);
	json_decref(o);
	return t;
}

/* Stops acquiring: the thread joined, the source stopped, the drive off. */
static void acquisition_end(wbd_runs *r)
{
	r->acq = wbd_acquire_stop(r->acq);
	if (wb_source_get_info(r->src)->has_drive)
		wb_source_set_drive(r->src, 0, NULL);
	wb_source_stop(r->src);
}

/* The repetition's crank frequency over the whole cycles of its
 * measurement window (what the analysis finds, and import records); the
 * last cycle's before there are two edges there; NaN before a cycle. */
static double rep_freq_hz(const wbd_runs *r)
{
	const struct rep *rep = &r->rep;

	if (rep->meas_edges >= 2 && rep->last_edge > rep->meas_first_edge)
		return wb_source_get_info(r->src)->rate_hz * (double)(rep->meas_edges - 1) /
		       (rep->last_edge - rep->meas_first_edge);
	return rep->freq_hz > 0 ? rep->freq_hz : (double)NAN;
}

/* The repetition's overruns: the frames the ring dropped, or one for an
 * overrun of the source, which cannot say how many frames it lost. The
 * ring is reset at the next start only: this repetition's. */
static uint64_t rep_overruns(const wbd_runs *r)
{
	uint64_t dropped = wb_ring_dropped(r->ring);
	int err = wb_ring_error(r->ring);

	return dropped ? dropped : (uint64_t)(err == -EPIPE || err == -ENOBUFS);
}

/* What a reader finds in the trace at path: the frames of its whole
 * blocks, and the SHA-256 of all its bytes (read once). */
static int trace_on_disk(const char *path, uint64_t *ret_frames,
                         uint8_t ret_sha256[WB_SHA256_DIGEST_SIZE], wb_error *ret_err)
{
	wb_trace *t = wb_trace_open(path, WB_TRACE_SALVAGE, ret_err);
	struct wb_trace_status st;

	if (!t)
		return -errno;
	wb_trace_get_status(t, &st);
	*ret_frames = wb_trace_frames(t);
	memcpy(ret_sha256, st.sha256, WB_SHA256_DIGEST_SIZE);
	wb_trace_free(t);
	return 0;
}

/* Closes the repetition's trace and records its row (also for a failed or
 * stopped repetition: every trace is kept, also one whose writer failed,
 * a full disk: the row then says what the file holds, and the writer's
 * error is returned after it is recorded). */
static int rep_record(wbd_runs *r, struct run *run, wb_error *ret_err)
{
	struct rep *rep = &r->rep;
	uint8_t sha[WB_SHA256_DIGEST_SIZE];
	struct wb_trace_writer_stats st;
	int closed;

	if (!rep->w)
		return 0;
	closed = wb_trace_close(rep->w, sha);
	/* After the close: it writes the frames of the last, shorter block. */
	wb_trace_writer_get_stats(rep->w, &st);
	rep->w = wb_trace_writer_free(rep->w);
	uint64_t frames = st.frames_written;
	if (closed < 0 && trace_on_disk(rep->abs, &frames, sha, NULL) < 0)
		return wb_error_errno(ret_err, -closed, rep->abs);
	struct wb_store_rep sr = {
		.rep = rep->index,
		.trace_path = rep->rel,
		.samples = frames,
		.measured_freq_hz = rep_freq_hz(r),
		.saturated_samples = rep->saturated,
		.overruns = rep_overruns(r),
	};
	wb_sha256_to_hex(sha, sr.sha256_hex);
	for (int g = 0; g < 6; g++)
		sr.bias_v[g] = rep->phase > PH_TARE ? rep->bias[g] : (double)NAN;
	/* Kept for the analysis, which reads the traces back, and for the
	 * database, which may be locked (save_pending()). */
	struct wb_store_rep *v = realloc(run->done_reps, (run->ndone + 1) * sizeof(*v));
	if (!v)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	run->done_reps = v;
	v[run->ndone] = sr;
	v[run->ndone].trace_path = strdup(rep->rel);
	v[run->ndone].source_name = NULL;
	if (!v[run->ndone].trace_path)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	run->ndone++;
	save_pending(r);
	return closed < 0 ? wb_error_errno(ret_err, -closed, rep->abs) : 0;
}

/* Ends the run in progress as st (failed or aborted) with why, its
 * repetition in flight closed and kept; then the next. */
static void run_end(wbd_runs *r, enum wb_store_run_state st, const char *why)
{
	struct run *run = r->cur;
	wb_error e;

	if (!run)
		return;
	if (r->acq || r->rep.w)
		acquisition_end(r);
	if (rep_record(r, run, &e) < 0) {
		char msg[WB_ERROR_MESSAGE_MAX + WB_ERROR_FILE_MAX + 32];
		wb_error_format(&e, msg, sizeof(msg));
		fprintf(stderr, "wingbenchd: run %" PRId64 ": %s\n", run->id, msg);
	}
	rep_clear(&r->rep);
	r->queue = run->next;
	r->cur = NULL;
	run_ended(r, run, st, why);
	start_next(r);
}

static void rep_fail(wbd_runs *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void rep_fail(wbd_runs *r, const char *fmt, ...)
{
	char why[WB_ERROR_MESSAGE_MAX], msg[WB_ERROR_MESSAGE_MAX + 32];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(why, sizeof(why), fmt, ap);
	va_end(ap);
	snprintf(msg, sizeof(msg), "repetition %u: %s", r->rep.index, why);
	run_end(r, WB_STORE_RUN_FAILED, msg);
}

/* rep_fail() with what e says, its file included. */
static void rep_fail_error(wbd_runs *r, const wb_error *e)
{
	char why[WB_ERROR_MESSAGE_MAX + WB_ERROR_FILE_MAX + 32];

	wb_error_format(e, why, sizeof(why));
	rep_fail(r, "%s", why);
}

/* The protocol's phase of the repetition in flight. */
static enum wb_rpc_phase rpc_phase(const struct rep *rep)
{
	switch (rep->phase) {
	case PH_SETTLE:
		/* Locked, the measurement not yet begun: holding. */
		return rep->locked ? WB_RPC_PHASE_LOCK : WB_RPC_PHASE_SETTLE;
	case PH_MEASURE:
		return WB_RPC_PHASE_MEASURE;
	case PH_ANALYSE:
		return WB_RPC_PHASE_ANALYSE;
	default:
		return WB_RPC_PHASE_TARE;
	}
}

bool wbd_runs_progress(const wbd_runs *r, struct wb_rpc_progress *ret)
{
	const struct rep *rep = &r->rep;

	if (!r->cur)
		return false;
	double done = rep->total_n ? (double)wb_ring_read_index(r->ring) / (double)rep->total_n : 1;
	*ret = (struct wb_rpc_progress){
		.run = r->cur->id,
		.state = WB_STORE_RUN_RUNNING,
		.rep = rep->index,
		.reps = r->cur->reps,
		.phase = rpc_phase(rep),
		.progress = rep->phase == PH_ANALYSE ? 1
		            : done > 1               ? 1
		                                     : done,
		.measured_freq_hz = rep->freq_hz > 0 ? rep->freq_hz : (double)NAN,
		.saturated_samples = rep->saturated,
		.overruns = rep_overruns(r),
	};
	return true;
}

static void notify_progress(wbd_runs *r, bool force)
{
	struct rep *rep = &r->rep;
	struct wb_rpc_progress p;
	int64_t t = wb_clock_ns();

	if (!force && t - rep->progress_ns < PROGRESS_NS)
		return;
	rep->progress_ns = t;
	if (wbd_runs_progress(r, &p))
		notify_msg(r, "rep.progress", wb_rpc_notify_rep_progress(&p));
}

/* The live points so far, as one notification. */
static void live_flush(wbd_runs *r)
{
	struct rep *rep = &r->rep;
	struct wb_rpc_live *l;

	if (!rep->live_n || !r->cur)
		return;
	l = malloc(sizeof(*l));
	if (!l)
		return;
	l->run = r->cur->id;
	l->rep = rep->index;
	l->n = rep->live_n;
	memcpy(l->t_s, rep->live_t, rep->live_n * sizeof(double));
	memcpy(l->lift_n, rep->live_lift, rep->live_n * sizeof(double));
	uint64_t idx;
	int64_t ns;
	wbd_acquire_last(r->acq, &idx, &ns);
	/* When the newest point's frame left the source (CLOCK_MONOTONIC):
	 * a client on this machine gets its latency from it. */
	double rate = wb_source_get_info(r->src)->rate_hz;
	uint64_t newest = (uint64_t)llround(rep->live_t[rep->live_n - 1] * rate);
	int64_t src_ns = ns - (int64_t)((double)(idx > newest ? idx - newest : 0) / rate * 1e9);
	l->source_ns = src_ns;
	json_t *msg = wb_rpc_notify_live(l);
	free(l);
	notify_msg(r, "live", msg);
	rep->live_n = 0;
	/* A block every LIVE_BLOCK_NS on average, whatever the loop's
	 * wake-ups: the next is due a block after this one was. */
	int64_t t = wb_clock_ns();
	rep->live_sent_ns += LIVE_BLOCK_NS;
	if (rep->live_sent_ns < t - LIVE_BLOCK_NS)
		rep->live_sent_ns = t;
}

/* Sets the drive, within 0 and the rig's limit. */
static void drive(wbd_runs *r, double v)
{
	struct rep *rep = &r->rep;

	if (!wb_source_get_info(r->src)->has_drive)
		return;
	if (v < 0)
		v = 0;
	if (v > r->cur->rig->motor.max_v)
		v = r->cur->rig->motor.max_v;
	rep->drive_v = v;
	wb_source_set_drive(r->src, v, NULL);
}

/* A crank cycle ended at edge position pos (fractional frame index): the
 * controller steers the motor through the settle time and the measurement. */
static void on_edge(wbd_runs *r, double pos)
{
	struct rep *rep = &r->rep;
	double rate = wb_source_get_info(r->src)->rate_hz;

	rep->edges++;
	if (rep->last_edge >= 0 && pos > rep->last_edge)
		rep->freq_hz = rate / (pos - rep->last_edge);
	rep->last_edge = pos;
	/* The measurement's edges as the analysis counts them (edges.h). */
	if (pos >= (r->cur->tare_s + r->cur->settle_s) * rate && rep->meas_edges++ == 0)
		rep->meas_first_edge = pos;
	double v = wb_lock_edge(rep->lock, pos);
	if (v != rep->drive_v)
		drive(r, v);
	rep->locked = wb_lock_locked(rep->lock);
}

/* One frame, of index idx, through the repetition's logic. */
static void frame(wbd_runs *r, const double *fr, uint64_t idx)
{
	struct rep *rep = &r->rep;
	struct run *run = r->cur;
	const wb_rig *rig = run->rig;
	double trig = fr[8];

	for (int g = 0; g < 6; g++)
		if (!(fabs(fr[g]) < rig->daq.range_v))
			rep->saturated++;
	if (idx < rep->tare_n) {
		for (int g = 0; g < 6; g++)
			rep->bias_sum[g] += fr[g];
	}
	/* Rising edges, as the analysis finds them (filters/edges.h): after
	 * the tare, to the controller. */
	double pos = wb_edge_detector_step(&rep->edges_det, trig);
	if (pos >= 0 && idx > rep->tare_n)
		on_edge(r, pos);

	/* The live lift, after the tare, calibrated, filtered, decimated. */
	if (idx >= rep->tare_n && rep->live) {
		double lift = 0;
		for (int g = 0; g < 6; g++)
			lift += run->lift_row[g] * (fr[g] - rep->bias[g]);
		float y = wb_live_step(rep->live, (float)lift);
		if (++rep->live_count >= rep->live_every) {
			rep->live_count = 0;
			if (rep->live_n < rep->live_cap) {
				double rate = wb_source_get_info(r->src)->rate_hz;
				rep->live_t[rep->live_n] = (double)idx / rate;
				rep->live_lift[rep->live_n++] = (double)y;
			}
		}
	}
}

static void tare_done(wbd_runs *r)
{
	struct rep *rep = &r->rep;
	struct run *run = r->cur;

	for (int g = 0; g < 6; g++)
		rep->bias[g] = rep->bias_sum[g] / (double)rep->tare_n;
	rep->phase = PH_SETTLE;
	rep->last_edge = -1;
	double v = wb_lock_start(rep->lock);
	if (wb_source_get_info(r->src)->has_drive)
		drive(r, v);
	else
		notify_msg(r, "run.message",
		           wb_rpc_notify_run_message(run->id, "no motor drive: start the motor now "
		                                              "at the run's frequency"));
	notify_progress(r, true);
}

static void analysis_begin(wbd_runs *r);

/* The frames the ring has, through the repetition. */
static void drain(wbd_runs *r)
{
	struct rep *rep = &r->rep;

	while (r->cur && rep->phase >= PH_TARE && rep->phase <= PH_MEASURE) {
		const double *fr;
		uint64_t first;
		size_t n = wb_ring_peek(r->ring, &fr, &first);
		if (n == 0)
			break;
		/* Up to the end of the repetition, and phase by phase. */
		if (first + n > rep->total_n)
			n = (size_t)(rep->total_n - first);
		int ret = wb_trace_append(rep->w, fr, n);
		if (ret < 0) {
			rep_fail(r, "%s: %s", rep->abs, strerror(-ret));
			return;
		}
		for (size_t i = 0; i < n; i++) {
			uint64_t idx = first + i;
			if (idx == rep->tare_n)
				tare_done(r);
			if (idx == rep->tare_n + rep->settle_n && rep->phase == PH_SETTLE) {
				if (!rep->locked) {
					wb_ring_advance(r->ring, i);
					if (rep->edges < 2)
						rep_fail(r,
						         "no crank trigger edges in the settle time of "
						         "%g s: is the motor running?",
						         r->cur->settle_s);
					else
						rep_fail(r,
						         "the motor did not lock onto %g Hz within +-%g %% "
						         "in the settle time of %g s (last cycle at "
						         "%.4g Hz, drive %.3g V): a longer --settle or "
						         "[run] settle_s gives it time",
						         r->cur->req.params.freq_hz,
						         wb_source_get_info(r->src)->has_drive
						                 ? 100 * WB_LOCK_TOLERANCE
						                 : 100 * UNDRIVEN_TOLERANCE,
						         r->cur->settle_s, rep->freq_hz,
						         rep->drive_v);
					return;
				}
				rep->phase = PH_MEASURE;
				notify_progress(r, true);
			}
			frame(r, fr + i * WB_SOURCE_CHANNELS, idx);
		}
		wb_ring_advance(r->ring, n);
		if (first + n >= rep->total_n) {
			/* The repetition is whole. */
			wb_error e;
			struct run *run = r->cur;
			live_flush(r);
			acquisition_end(r);
			if (rep_record(r, run, &e) < 0) {
				rep_fail_error(r, &e);
				return;
			}
			struct wb_rpc_rep_done done = {
				.run = run->id,
				.rep = rep->index,
				.reps = run->reps,
				.measured_freq_hz = rep_freq_hz(r),
				.saturated = rep->saturated,
			};
			notify_msg(r, "rep.done", wb_rpc_notify_rep_done(&done));
			unsigned next = rep->index + 1;
			rep_clear(rep);
			if (next > run->reps) {
				/* The analysis is reported as the last repetition's
				 * phase. */
				rep->index = run->reps;
				analysis_begin(r);
				return;
			}
			rep->index = next;
			if (rep_start(r, &e) < 0)
				rep_fail_error(r, &e);
			return;
		}
	}
	if (!r->cur || rep->phase < PH_TARE || rep->phase > PH_MEASURE)
		return;
	/* What the producer said: an overrun, the end of a replay, an error;
	 * or frames it had to drop. */
	int err = wb_ring_error(r->ring);
	if (err && wb_ring_available(r->ring) == 0) {
		if (err == -EPIPE || err == -ENOBUFS)
			rep_fail(r,
			         "an overrun: frames were lost after frame %" PRIu64
			         " (the acquisition fell behind the device)",
			         wb_ring_read_index(r->ring));
		else if (err == -ENODATA)
			rep_fail(r,
			         "the replayed trace ended after %" PRIu64
			         " frames; a repetition needs %" PRIu64,
			         wb_ring_read_index(r->ring), rep->total_n);
		else
			rep_fail(r, "the source: %s", strerror(-err));
		return;
	}
	if (rep->live && wb_clock_ns() - rep->live_sent_ns >= LIVE_BLOCK_NS)
		live_flush(r);
	notify_progress(r, false);
}

static int rep_start(wbd_runs *r, wb_error *ret_err)
{
	struct rep *rep = &r->rep;
	struct run *run = r->cur;
	const struct wb_source_info *si = wb_source_get_info(r->src);
	struct wb_trace_channel chans[WB_REPFILE_CHANNELS];
	struct wb_trace_info info;
	char *params = NULL;
	int ret;

	rep->tare_n = (uint64_t)wb_analysis_tare_samples(run->tare_s, si->rate_hz);
	rep->settle_n = (uint64_t)llround(run->settle_s * si->rate_hz);
	rep->total_n = (uint64_t)ceil((run->tare_s + run->settle_s + run->measure_s) * si->rate_hz);
	if (rep->tare_n + rep->settle_n >= rep->total_n)
		return wb_error_invalid(ret_err, "measure_s", "the repetition has no measurement");
	rep->last_edge = -1;
	rep->phase = PH_TARE;
	wb_edge_detector_init(&rep->edges_det, run->rig->trigger.threshold_v,
	                      run->rig->trigger.hysteresis_v,
	                      run->rig->trigger.min_pulse_s * si->rate_hz);
	struct wb_lock_config lc = {
		.rate_hz = si->rate_hz,
		.freq_hz = run->req.params.freq_hz,
		.volts_per_hz = run->rig->motor.volts_per_hz,
		.max_v = run->rig->motor.max_v,
		.tolerance = si->has_drive ? WB_LOCK_TOLERANCE : UNDRIVEN_TOLERANCE,
		.driven = si->has_drive,
	};
	rep->lock = wb_lock_new(&lc, ret_err);
	if (!rep->lock)
		return -errno;
	ret = wb_store_rep_trace_path(r->store, run->id, rep->index, &rep->rel, &rep->abs, ret_err);
	if (ret < 0)
		return ret;
	params = params_text(run, rep->index);
	if (!params)
		return wb_error_errno(ret_err, ENOMEM, NULL);
	wb_repfile_trace_info(run->rig, si->rate_hz, run->rig->daq.oversample,
	                      wb_atical_get_info(wb_pipeline_calibration(run->p))->serial,
	                      wb_pipeline_calibration_sha256(run->p), params, chans, &info);
	rep->w = wb_trace_create(rep->abs, &info, NULL);
	free(params);
	if (!rep->w)
		return wb_error_errno(ret_err, errno, rep->abs);
	/* The live view: a causal Chebyshev II at 8 f (or what the rig's
	 * filter asks), 100 points a second. */
	{
		double f = run->req.params.freq_hz;
		double edge = run->rig->filter.cutoff_hz > 0 ? run->rig->filter.cutoff_hz
		                                             : run->rig->filter.cutoff_mult * f;
		if (edge >= si->rate_hz / 2)
			edge = si->rate_hz / 4;
		wb_cheby2 *c = wb_cheby2_new(run->rig->filter.order, run->rig->filter.atten_db,
		                             edge, si->rate_hz);
		rep->live = c ? wb_live_new(c) : NULL;
		wb_cheby2_free(c);
		rep->live_every = (size_t)fmax(1, si->rate_hz / LIVE_RATE_HZ);
		rep->live_cap = WB_RPC_LIVE_MAX;
		rep->live_t = malloc(rep->live_cap * sizeof(double));
		rep->live_lift = malloc(rep->live_cap * sizeof(double));
		if (!rep->live_t || !rep->live_lift)
			return wb_error_errno(ret_err, ENOMEM, NULL);
	}
	wb_source_sim_truth_from(r->src, rep->tare_n + rep->settle_n);
	ret = wb_source_start(r->src, ret_err);
	if (ret < 0)
		return ret;
	r->acq = wbd_acquire_start(r->src, r->ring, r->efd);
	if (!r->acq) {
		ret = -errno;
		wb_source_stop(r->src);
		return wb_error_errno(ret_err, -ret, NULL);
	}
	rep->live_sent_ns = rep->progress_ns = wb_clock_ns();
	notify_progress(r, true);
	return 0;
}

/* ---- the analysis, off the loop ------------------------------------------- */

static int load_rep(size_t i, struct wb_repfile *ret, wb_error *ret_err, void *user)
{
	struct analysis_job *j = user;

	return wb_stored_rep_load(j->store, &j->run->done_reps[i], wb_pipeline_rate_hz(j->run->p),
	                          0, ret, ret_err);
}

static void *analysis_worker(void *p)
{
	struct analysis_job *j = p;
	char **names = calloc(j->run->ndone, sizeof(char *));
	uint64_t one = 1;

	memset(&j->err, 0, sizeof(j->err));
	if (!names) {
		j->r = wb_error_errno(&j->err, ENOMEM, NULL);
	} else {
		for (size_t i = 0; i < j->run->ndone; i++)
			names[i] = (char *)j->run->done_reps[i].trace_path;
		wb_pipeline_default_filter(j->run->p, &j->fs);
		j->r = wb_pipeline_add_loaded(j->run->p, j->run->ndone, load_rep, j,
		                              (const char *const *)names, &j->err);
		if (j->r == 0)
			j->r = wb_pipeline_run(j->run->p, &j->fs, &j->res, &j->err);
	}
	free(names);
	(void)!write(j->efd, &one, sizeof(one));
	return NULL;
}

static int on_analysis(sd_event_source *es, int fd, uint32_t revents, void *userdata)
{
	wbd_runs *r = userdata;
	struct analysis_job *j = &r->job;
	uint64_t v;

	(void)es;
	(void)revents;
	(void)!read(fd, &v, sizeof(v));
	if (!j->started)
		return 0;
	pthread_join(j->thread, NULL);
	j->started = false;
	if (!r->cur || r->cur != j->run)
		return 0;
	if (j->r < 0) {
		char why[WB_ERROR_MESSAGE_MAX + 32];
		wb_error_format(&j->err, why, sizeof(why));
		run_end(r, WB_STORE_RUN_FAILED, why);
		return 0;
	}
	/* Done once its results are written, run.results sent then (the
	 * simulated rig's truth is this run's now, not then). */
	struct run *run = r->cur;
	run->analysed = true;
	run->fs = j->fs;
	run->res = j->res;
	run->results = wb_result_json(&j->res);
	struct wb_source_truth truth;
	if (run->results && wb_source_sim_truth(r->src, &truth) == 0)
		json_object_set_new(run->results, "sim_truth",
		                    json_pack("{s:o, s:o, s:o}", "mean_lift_n",
		                              wb_json_real(truth.mean_lift_n), "mean_power_w",
		                              wb_json_real(truth.mean_power_w), "crank_hz",
		                              wb_json_real(truth.crank_hz)));
	r->queue = run->next;
	r->cur = NULL;
	run_ended(r, run, WB_STORE_RUN_DONE, NULL);
	start_next(r);
	return 0;
}

static void analysis_begin(wbd_runs *r)
{
	struct analysis_job *j = &r->job;
	int ret;

	r->rep.phase = PH_ANALYSE;
	memset(j, 0, sizeof(*j));
	j->run = r->cur;
	j->store = r->store;
	j->efd = r->aefd;
	notify_progress(r, true);
	ret = pthread_create(&j->thread, NULL, analysis_worker, j);
	if (ret != 0) {
		run_end(r, WB_STORE_RUN_FAILED, strerror(ret));
		return;
	}
	j->started = true;
}

/* ---- the queue ------------------------------------------------------------- */

static void start_next(wbd_runs *r)
{
	while (!r->cur && r->queue) {
		struct run *run = r->queue;
		wb_error e;
		struct wb_source_run sr = {
			.wing = run->req.params.wing,
			.inner_mm = run->req.params.inner_mm,
			.outer_mm = run->req.params.outer_mm,
			.mass_g = run->req.params.mass_g,
			.amplitude_deg = run->req.params.amplitude_deg,
			.k = run->req.params.k,
			.seed = r->seed ? r->seed + (uint64_t)run->id : 0,
		};
		r->cur = run;
		memset(&r->rep, 0, sizeof(r->rep));
		r->rep.index = 1;
		int ret = wb_source_prepare(r->src, &sr, &e);
		if (ret == 0) {
			/* Its row says so once the database allows. */
			run->started = true;
			save_pending(r);
			notify_state(r, run->id, WB_STORE_RUN_RUNNING, NULL);
			ret = rep_start(r, &e);
		}
		if (ret < 0) {
			char why[WB_ERROR_MESSAGE_MAX + 32];
			wb_error_format(&e, why, sizeof(why));
			run_end(r, WB_STORE_RUN_FAILED, why);
		}
	}
}

static int on_frames(sd_event_source *es, int fd, uint32_t revents, void *userdata)
{
	wbd_runs *r = userdata;
	uint64_t v;

	(void)es;
	(void)revents;
	(void)!read(fd, &v, sizeof(v));
	drain(r);
	/* Frames came: the tick waits a while longer. */
	if (sd_event_now(r->e, CLOCK_MONOTONIC, &v) >= 0)
		sd_event_source_set_time(r->timer, v + TICK_RUN_US);
	return 0;
}

/* When the acquisition has not woken the loop for TICK_RUN_US while a
 * run goes on (TICK_IDLE_US when none does): the live view and the
 * trace's sync deadline keep their times when frames come slowly. */
static int on_tick(sd_event_source *es, uint64_t usec, void *userdata)
{
	wbd_runs *r = userdata;

	drain(r);
	if (r->rep.w && wb_trace_writer_sync_deadline_ns(r->rep.w) <= wb_clock_ns())
		wb_trace_flush(r->rep.w);
	sd_event_source_set_time(es, usec + (r->cur ? TICK_RUN_US : TICK_IDLE_US));
	sd_event_source_set_enabled(es, SD_EVENT_ON);
	return 0;
}

wbd_runs *wbd_runs_new(sd_event *e, wb_store *store, const wb_rig *rig, wb_source *src,
                       uint64_t seed, wbd_notify_fn notify_fn, void *userdata, wb_error *ret_err)
{
	wbd_runs *r = calloc(1, sizeof(*r));
	double rate = wb_source_get_info(src)->rate_hz;
	size_t cap = (size_t)fmax(65536, rate * RING_SECONDS);
	uint64_t now;
	int ret;

	if (!r) {
		wb_error_errno(ret_err, ENOMEM, NULL);
		return NULL;
	}
	r->e = e;
	r->store = store;
	r->rig = rig;
	r->src = src;
	r->seed = seed;
	r->notify = notify_fn;
	r->userdata = userdata;
	r->efd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	r->aefd = eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
	r->ring = wb_ring_new(cap, WB_SOURCE_CHANNELS);
	if (r->efd < 0 || r->aefd < 0 || !r->ring) {
		wb_error_errno(ret_err, errno ? errno : ENOMEM, NULL);
		goto fail;
	}
	ret = sd_event_add_io(e, &r->io, r->efd, EPOLLIN, on_frames, r);
	if (ret >= 0)
		ret = sd_event_add_io(e, &r->aio, r->aefd, EPOLLIN, on_analysis, r);
	if (ret >= 0)
		ret = sd_event_now(e, CLOCK_MONOTONIC, &now);
	if (ret >= 0)
		ret = sd_event_add_time(e, &r->timer, CLOCK_MONOTONIC, now + 20000, 5000, on_tick,
		                        r);
	if (ret >= 0)
		ret = sd_event_add_time(e, &r->retry, CLOCK_MONOTONIC, now, 10000, on_retry, r);
	if (ret >= 0)
		ret = sd_event_source_set_enabled(r->retry, SD_EVENT_OFF);
	if (ret < 0) {
		wb_error_errno(ret_err, -ret, NULL);
		goto fail;
	}
	/* The loop never waits long for the database (the ring holds 4 s). */
	wb_store_set_busy_timeout(store, STORE_BUSY_MS);
	return r;

fail:
	wbd_runs_free(r, NULL);
	errno = ret_err ? ret_err->code : EIO;
	return NULL;
}

wbd_runs *wbd_runs_free(wbd_runs *r, const char *why)
{
	if (!r)
		return NULL;
	/* The analysis in flight finishes first: it reads the traces. */
	if (r->job.started) {
		pthread_join(r->job.thread, NULL);
		r->job.started = false;
	}
	/* Everything ends, then is written at once (save_last()); the queue
	 * taken first, so that no run starts. */
	r->stopping = true;
	struct run *waiting = r->cur ? r->cur->next : r->queue;
	if (r->cur) {
		r->cur->next = NULL;
		run_end(r, WB_STORE_RUN_ABORTED, why ? why : "wingbenchd stopped");
	}
	r->queue = NULL;
	while (waiting) {
		struct run *run = waiting;
		waiting = run->next;
		run_ended(r, run, WB_STORE_RUN_ABORTED,
		          why ? why : "wingbenchd stopped before the run began");
	}
	save_last(r);
	sd_event_source_unref(r->io);
	sd_event_source_unref(r->aio);
	sd_event_source_unref(r->timer);
	sd_event_source_unref(r->retry);
	if (r->efd >= 0)
		close(r->efd);
	if (r->aefd >= 0)
		close(r->aefd);
	wb_ring_free(r->ring);
	free(r);
	return NULL;
}

int wbd_runs_stop(wbd_runs *r, int64_t run_id, const char *why, wb_error *ret_err)
{
	if (run_id == 0 || (r->cur && r->cur->id == run_id)) {
		if (!r->cur)
			return wb_error_set(ret_err, ENOENT, NULL, 0, "run", "no run in progress");
		if (r->job.started) {
			/* The analysis ends on its own: its run is whole. */
			return wb_error_set(ret_err, EBUSY, NULL, 0, "run",
			                    "run %" PRId64 " is being analysed: it is whole",
			                    r->cur->id);
		}
		run_end(r, WB_STORE_RUN_ABORTED, why);
		return 0;
	}
	for (struct run **p = &r->queue; *p; p = &(*p)->next)
		if ((*p)->id == run_id) {
			struct run *run = *p;
			*p = run->next;
			run_ended(r, run, WB_STORE_RUN_ABORTED, why);
			return 0;
		}
	return wb_error_set(ret_err, ENOENT, NULL, 0, "run",
	                    "run %" PRId64 ": no such run waiting or running", run_id);
}

size_t wbd_runs_queue_ids(const wbd_runs *r, int64_t *ids, size_t max)
{
	size_t n = 0;

	for (const struct run *run = r->queue; run && n < max; run = run->next)
		if (run != r->cur)
			ids[n++] = run->id;
	return n;
}

size_t wbd_runs_pending(const wbd_runs *r)
{
	size_t n = r->cur && run_unsaved(r->cur);

	for (const struct run *run = r->unsaved; run; run = run->next)
		n++;
	return n;
}

/* ---- after a crash ----------------------------------------------------------- */

struct stale {
	int64_t *ids;
	enum wb_store_run_state *states;
	size_t n;
};

static int collect_stale(const struct wb_store_run *run, void *userdata)
{
	struct stale *st = userdata;
	int64_t *ids = realloc(st->ids, (st->n + 1) * sizeof(*ids));
	enum wb_store_run_state *s2 = realloc(st->states, (st->n + 1) * sizeof(*s2));

	if (ids)
		st->ids = ids;
	if (s2)
		st->states = s2;
	if (!ids || !s2)
		return -ENOMEM;
	st->ids[st->n] = run->id;
	st->states[st->n++] = run->state;
	return 0;
}

/* The repetition files of run id that have no row: the one in flight, or
 * those whose rows a locked database kept out when the daemon stopped
 * (the run still queued there if its start was kept out too). A file
 * whose header does not read (killed as it was created) is not a trace:
 * no row, moved to the quarantine. How many were adopted. */
static int adopt_traces(wb_store *store, int64_t id, unsigned *ret_adopted, wb_error *ret_err)
{
	struct wb_store_rep *reps = NULL;
	size_t n = 0;
	unsigned adopted = 0;
	int ret = wb_store_reps_get(store, id, &reps, &n, ret_err);

	if (ret < 0)
		return ret;
	for (unsigned k = (unsigned)n + 1; ret == 0 && k <= 1000; k++) {
		char *rel = NULL, *abs = NULL;
		uint8_t sha[WB_SHA256_DIGEST_SIZE];
		ret = wb_store_rep_trace_path(store, id, k, &rel, &abs, ret_err);
		if (ret == 0 && access(abs, F_OK) == 0) {
			wb_error te = { 0 };
			uint64_t frames;
			if (trace_on_disk(abs, &frames, sha, &te) < 0) {
				struct wb_store_recovery rec = { 0 };
				ret = wb_store_rep_quarantine(store, id, k, &rec, ret_err);
				if (ret == 0)
					fprintf(stderr,
					        "wingbenchd: %s: not a trace (%s), no row: moved to "
					        "%s\n",
					        abs, te.message, rec.last);
				free(rel);
				free(abs);
				break;
			}
			struct wb_store_rep sr = {
				.rep = k,
				.trace_path = rel,
				.samples = frames,
				.measured_freq_hz = (double)NAN,
			};
			for (int g = 0; g < 6; g++)
				sr.bias_v[g] = (double)NAN;
			wb_sha256_to_hex(sha, sr.sha256_hex);
			ret = wb_store_rep_add(store, id, &sr, ret_err);
			adopted += ret == 0;
			free(rel);
			free(abs);
			continue;
		}
		/* A run never begun: the folder the path made goes again. */
		if (ret == 0 && k == 1 && strrchr(abs, '/')) {
			*strrchr(abs, '/') = '\0';
			rmdir(abs);
		}
		free(rel);
		free(abs);
		break;
	}
	wb_store_reps_free(reps, n);
	*ret_adopted = adopted;
	return ret;
}

int wbd_runs_recover(wb_store *store, unsigned *ret_aborted, wb_error *ret_err)
{
	struct wb_store_run_filter f = {
		.states = (1u << WB_STORE_RUN_RUNNING) | (1u << WB_STORE_RUN_QUEUED),
	};
	struct stale st = { 0 };
	unsigned n = 0;
	int ret = wb_store_runs_list(store, &f, collect_stale, &st, ret_err);

	for (size_t i = 0; ret == 0 && i < st.n; i++) {
		unsigned adopted = 0;
		ret = adopt_traces(store, st.ids[i], &adopted, ret_err);
		bool began = st.states[i] == WB_STORE_RUN_RUNNING || adopted;
		if (ret == 0)
			ret = wb_store_run_set_state(store, st.ids[i], WB_STORE_RUN_ABORTED,
			                             began ? "wingbenchd stopped during the run (killed "
			                                     "or crashed) or before its rows were "
			                                     "written; its traces are kept"
			                                   : "wingbenchd stopped before the run began",
			                             ret_err);
		if (ret == 0)
			n++;
	}
	free(st.ids);
	free(st.states);
	if (ret_aborted)
		*ret_aborted = n;
	return ret;
}
