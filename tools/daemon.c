/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * What the daemon's commands (start, status, watch, stop, demo) share:
 * reaching the daemon, saying why it could not be reached or what it
 * refused, and following runs to their end with their progress on the
 * terminal (tools/commands.h).
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include "client.h"
#include "clock.h"
#include "commands.h"
#include "json.h"
#include "paths.h"
#include "results-json.h"
#include "rpc.h"

/* How long a call may take: the daemon answers within its loop's 50 ms. */
#define CALL_TIMEOUT_MS 10000
/* The live strip chart: seconds shown, rows. */
#define STRIP_SECONDS 4.0
#define STRIP_ROWS 8
#define STRIP_POINTS 1024
/* The terminal is redrawn at most this often, and plain lines written at
 * most once this often (ms). */
#define REDRAW_MS 100
#define PLAIN_MS 1000

wb_client *wb_cmd_connect(const struct wb_globals *g, int *ret_rc)
{
	wb_error e;
	wb_client *c = wb_client_connect(g->socket_path, &e);

	if (c)
		return c;
	*ret_rc = WB_EXIT_FAILURE;
	if (e.code == ENOENT || e.code == ECONNREFUSED) {
		wb_errorf("no daemon answers at %s (%s)", e.file, strerror(e.code));
		fprintf(stderr,
		        "  start one: systemctl start wingbenchd.socket (installed), or\n"
		        "  wingbenchd --rig FILE --state-dir DIR --socket PATH, then\n"
		        "  wingbench --socket PATH ...; wingbench demo runs one of its own\n");
		return NULL;
	}
	wb_fail(&e);
	return NULL;
}

int wb_cmd_daemon_fail(wb_error *e)
{
	if (e->code == EPERM || e->code == EACCES) {
		wb_errorf("not permitted: %s (only root and the group wingbench may start and "
		          "stop runs)",
		          e->message);
		return WB_EXIT_FAILURE;
	}
	return wb_fail(e);
}

int wb_cmd_call(wb_client *c, enum wb_rpc_method method, json_t *params, json_t **ret_result)
{
	wb_error e;

	if (wb_client_call(c, method, params, CALL_TIMEOUT_MS, ret_result, &e) < 0)
		return wb_cmd_daemon_fail(&e);
	return WB_EXIT_OK;
}

/* ---- following runs ----------------------------------------------------- */

struct strip {
	double t[STRIP_POINTS], y[STRIP_POINTS];
	size_t first, n;
	int64_t run;
	unsigned rep;
};

struct follow {
	wb_client *c;
	struct wb_followed *runs;
	size_t n, cap;
	bool until_idle;
	enum wb_follow_view view;
	bool tty;
	volatile sig_atomic_t *interrupted;
	/* What is shown. */
	bool have_progress;
	struct wb_rpc_progress p;
	int64_t shown_run;
	unsigned shown_rep;
	enum wb_rpc_phase shown_phase;
	char header[256]; /* the run in progress, from run.get */
	int64_t header_run;
	struct strip strip;
	unsigned drawn_lines; /* the watch view's, to redraw over */
	bool line_open;       /* a progress line waits for its end */
	int64_t drawn_ms, plain_ms;
	uint64_t dropped;
};

static struct wb_followed *find(struct follow *f, int64_t run)
{
	for (size_t i = 0; i < f->n; i++)
		if (f->runs[i].run == run)
			return &f->runs[i];
	return NULL;
}

static struct wb_followed *add(struct follow *f, int64_t run)
{
	struct wb_followed *r = find(f, run);

	if (r)
		return r;
	if (f->n == f->cap) {
		size_t cap = f->cap ? f->cap * 2 : 8;
		struct wb_followed *p = realloc(f->runs, cap * sizeof(*p));
		if (!p)
			return NULL;
		f->runs = p;
		f->cap = cap;
	}
	r = &f->runs[f->n++];
	*r = (struct wb_followed){ .run = run, .state = WB_STORE_RUN_QUEUED };
	return r;
}

static bool ended(enum wb_store_run_state s)
{
	return s == WB_STORE_RUN_DONE || s == WB_STORE_RUN_ABORTED || s == WB_STORE_RUN_FAILED;
}

static bool all_ended(const struct follow *f)
{
	for (size_t i = 0; i < f->n; i++)
		if (!ended(f->runs[i].state))
			return false;
	return true;
}

static void set_end(struct wb_followed *r, enum wb_store_run_state state, const char *reason)
{
	r->state = state;
	snprintf(r->reason, sizeof(r->reason), "%s", reason ? reason : "");
}

/* The run's wing and mechanism, for the watch view's first line. */
static void fetch_header(struct follow *f, int64_t run)
{
	json_t *res = NULL;
	wb_error e;

	f->header_run = run;
	snprintf(f->header, sizeof(f->header), "run %" PRId64, run);
	if (wb_client_call(f->c, WB_RPC_RUN_GET, json_pack("{s:I}", "run", (json_int_t)run),
	                   CALL_TIMEOUT_MS, &res, &e) < 0)
		return;
	const json_t *veins = json_object_get(res, "veins_mm");
	char safe[128];
	snprintf(f->header, sizeof(f->header),
	         "run %" PRId64 "  %s [%g, %g] mm  %g Hz  %g deg  k %g  %" JSON_INTEGER_FORMAT
	         " repetitions  (%s)",
	         run,
	         wb_report_safe(json_string_value(json_object_get(res, "wing")), safe,
	                        sizeof(safe)),
	         json_number_value(json_array_get(veins, 0)),
	         json_number_value(json_array_get(veins, 1)),
	         json_number_value(json_object_get(res, "freq_hz")),
	         json_number_value(json_object_get(res, "amplitude_deg")),
	         json_number_value(json_object_get(res, "k")),
	         json_integer_value(json_object_get(res, "reps_planned")),
	         json_string_value(json_object_get(res, "source")));
	json_decref(res);
}

static int term_width(void)
{
	struct winsize ws;

	if (ioctl(STDERR_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col >= 40)
		return ws.ws_col > 200 ? 200 : ws.ws_col;
	return 80;
}

/* "[#####.....]" of width w for x in 0..1. */
static void bar(char *buf, int w, double x)
{
	int full = (int)lround((x < 0 ? 0 : x > 1 ? 1 : x) * w);

	buf[0] = '[';
	for (int i = 0; i < w; i++)
		buf[1 + i] = i < full ? '#' : '.';
	buf[w + 1] = ']';
	buf[w + 2] = '\0';
}

static double run_fraction(const struct wb_rpc_progress *p)
{
	return p->reps ? ((double)(p->rep - 1) + p->progress) / p->reps : 0;
}

/* Ends a progress line left open on the terminal, before other output. */
static void close_line(struct follow *f)
{
	if (f->line_open)
		fputc('\n', stderr);
	f->line_open = false;
	f->drawn_lines = 0;
}

static void say(struct follow *f, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void say(struct follow *f, const char *fmt, ...)
{
	va_list ap;

	close_line(f);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputc('\n', stderr);
}

static void progress_text(const struct wb_rpc_progress *p, char *buf, size_t size)
{
	char freq[32] = "-";

	if (isfinite(p->measured_freq_hz))
		snprintf(freq, sizeof(freq), "%.3f Hz", p->measured_freq_hz);
	snprintf(buf, size, "run %" PRId64 "  repetition %u/%u  %-7s %3.0f %%  %s", p->run, p->rep,
	         p->reps, wb_rpc_phase_name(p->phase), 100 * p->progress, freq);
}

/* The strip chart of the live lift, rows lines into out (each width
 * columns wide, the scale included). */
static void strip_draw(const struct strip *s, int width, char out[STRIP_ROWS][256])
{
	int cols = width - 10;
	double lo = HUGE_VAL, hi = -HUGE_VAL, tmax = -HUGE_VAL;
	double cmin[256], cmax[256];

	if (cols > 240)
		cols = 240;
	for (size_t i = 0; i < s->n; i++) {
		size_t k = (s->first + i) % STRIP_POINTS;
		tmax = fmax(tmax, s->t[k]);
	}
	for (int c = 0; c < cols; c++) {
		cmin[c] = HUGE_VAL;
		cmax[c] = -HUGE_VAL;
	}
	for (size_t i = 0; i < s->n; i++) {
		size_t k = (s->first + i) % STRIP_POINTS;
		double age = tmax - s->t[k];
		if (age >= STRIP_SECONDS)
			continue;
		int c = cols - 1 - (int)(age / STRIP_SECONDS * cols);
		cmin[c] = fmin(cmin[c], s->y[k]);
		cmax[c] = fmax(cmax[c], s->y[k]);
		lo = fmin(lo, s->y[k]);
		hi = fmax(hi, s->y[k]);
	}
	if (!(hi > lo)) {
		lo = isfinite(lo) ? lo - 0.5 : -0.5;
		hi = lo + 1;
	}
	for (int r = 0; r < STRIP_ROWS; r++) {
		/* Row r covers [top - (r+1) step, top - r step]. */
		double step = (hi - lo) / STRIP_ROWS, top = hi - r * step, bottom = top - step;
		int n = r == 0                ? snprintf(out[r], 256, "%8.3f |", hi)
		        : r == STRIP_ROWS - 1 ? snprintf(out[r], 256, "%8.3f |", lo)
		        : r == STRIP_ROWS / 2 ? snprintf(out[r], 256, "  lift N |")
		                              : snprintf(out[r], 256, "         |");
		for (int c = 0; c < cols && n < 255; c++)
			out[r][n++] = cmax[c] >= bottom && cmin[c] <= top && cmin[c] <= cmax[c]
			                      ? '*'
			                      : ' ';
		out[r][n] = '\0';
	}
}

/* Redraws the watch view in place. */
static void draw_watch(struct follow *f)
{
	const struct wb_rpc_progress *p = &f->p;
	int w = term_width();
	char b1[256], b2[256], strip[STRIP_ROWS][256], freq[32] = "-";
	int bw = w - 34 > 50 ? 50 : w - 34;

	if (!f->have_progress)
		return;
	if (f->header_run != p->run)
		fetch_header(f, p->run);
	bar(b1, bw, p->progress);
	bar(b2, bw, run_fraction(p));
	if (isfinite(p->measured_freq_hz))
		snprintf(freq, sizeof(freq), "%.3f Hz", p->measured_freq_hz);
	if (f->line_open)
		fputc('\n', stderr);
	f->line_open = false;
	if (f->drawn_lines)
		fprintf(stderr, "\033[%uA", f->drawn_lines);
	fprintf(stderr, "\r\033[K%.*s\n", w - 1, f->header);
	fprintf(stderr, "\033[Krepetition %3u/%-3u %-7s %s %3.0f %%\n", p->rep, p->reps,
	        wb_rpc_phase_name(p->phase), b1, 100 * p->progress);
	fprintf(stderr, "\033[Krun                         %s %3.0f %%\n", b2,
	        100 * run_fraction(p));
	fprintf(stderr,
	        "\033[Kfrequency %s   saturated %" PRIu64 "   overruns %" PRIu64
	        "   notifications dropped %" PRIu64 "\n",
	        freq, p->saturated_samples, p->overruns, f->dropped);
	strip_draw(&f->strip, w, strip);
	for (int r = 0; r < STRIP_ROWS; r++)
		fprintf(stderr, "\033[K%s\n", strip[r]);
	fprintf(stderr, "\033[K         +-- the last %g s of live lift (causal filter)\n",
	        STRIP_SECONDS);
	f->drawn_lines = 5 + STRIP_ROWS;
	fflush(stderr);
}

/* A plain line now and then: what the watch view shows, off a terminal. */
static void plain_watch(struct follow *f)
{
	const struct wb_rpc_progress *p = &f->p;
	char text[160];
	double lo = HUGE_VAL, hi = -HUGE_VAL, sum = 0;
	size_t n = 0;

	progress_text(p, text, sizeof(text));
	for (size_t i = 0; i < f->strip.n; i++) {
		size_t k = (f->strip.first + i) % STRIP_POINTS;
		lo = fmin(lo, f->strip.y[k]);
		hi = fmax(hi, f->strip.y[k]);
		sum += f->strip.y[k];
		n++;
	}
	if (n)
		fprintf(stderr,
		        "%s  run %3.0f %%  saturated %" PRIu64 "  overruns %" PRIu64
		        "  live lift %.4f N (%.4f .. %.4f)\n",
		        text, 100 * run_fraction(p), p->saturated_samples, p->overruns, sum / n, lo,
		        hi);
	else
		fprintf(stderr, "%s  run %3.0f %%  saturated %" PRIu64 "  overruns %" PRIu64 "\n",
		        text, 100 * run_fraction(p), p->saturated_samples, p->overruns);
	f->strip.n = 0;
}

static void show(struct follow *f, bool force)
{
	int64_t t = wb_clock_ms();

	if (!f->have_progress)
		return;
	if (f->view == WB_FOLLOW_WATCH) {
		if (f->tty && (force || t - f->drawn_ms >= REDRAW_MS)) {
			draw_watch(f);
			f->drawn_ms = t;
		} else if (!f->tty && (force || t - f->plain_ms >= PLAIN_MS)) {
			plain_watch(f);
			f->plain_ms = t;
		}
		return;
	}
	char text[160];
	progress_text(&f->p, text, sizeof(text));
	if (f->tty) {
		if (!force && t - f->drawn_ms < REDRAW_MS)
			return;
		char b[64];
		bar(b, 20, run_fraction(&f->p));
		fprintf(stderr, "\r\033[K%s  %s", text, b);
		fflush(stderr);
		f->line_open = true;
		f->drawn_ms = t;
	} else if (f->p.run != f->shown_run || f->p.rep != f->shown_rep ||
	           f->p.phase != f->shown_phase) {
		fprintf(stderr, "%s\n", text);
	}
	f->shown_run = f->p.run;
	f->shown_rep = f->p.rep;
	f->shown_phase = f->p.phase;
}

/* After a run ended, with until_idle: the next one, if any. */
static int next_run(struct follow *f)
{
	json_t *res = NULL;
	struct wb_rpc_status st;
	int64_t queue[1];
	wb_error e;

	if (wb_client_call(f->c, WB_RPC_STATUS, NULL, CALL_TIMEOUT_MS, &res, &e) < 0)
		return wb_cmd_daemon_fail(&e);
	if (wb_rpc_status_decode(res, &st, queue, 1, &e) < 0) {
		json_decref(res);
		return wb_fail(&e);
	}
	if (st.has_run && !add(f, st.run.run))
		goto nomem;
	if (st.queue_len > 0 && !add(f, queue[0]))
		goto nomem;
	json_decref(res);
	return WB_EXIT_OK;
nomem:
	json_decref(res);
	wb_errorf("%s", strerror(ENOMEM));
	return WB_EXIT_FAILURE;
}

static void on_notification(struct follow *f, const struct wb_rpc_reply *m)
{
	wb_error e;

	if (m->notify == WB_RPC_NOTIFY_REP_PROGRESS) {
		struct wb_rpc_progress p;
		if (wb_rpc_rep_progress_decode(m->params, &p, &e) == 0 &&
		    (f->until_idle || find(f, p.run))) {
			if (f->until_idle)
				add(f, p.run);
			bool changed = !f->have_progress || p.run != f->p.run ||
			               p.rep != f->p.rep || p.phase != f->p.phase;
			f->p = p;
			f->have_progress = true;
			show(f, changed);
		}
	} else if (m->notify == WB_RPC_NOTIFY_RUN_STATE) {
		struct wb_rpc_run_state s;
		if (wb_rpc_run_state_decode(m->params, &s, &e) < 0)
			return;
		struct wb_followed *r = f->until_idle && !ended(s.state) ? add(f, s.run)
		                                                         : find(f, s.run);
		if (!r)
			return;
		if (ended(s.state)) {
			set_end(r, s.state, s.reason);
			if (s.reason)
				say(f, "run %" PRId64 ": %s: %s", s.run,
				    wb_store_run_state_name(s.state), s.reason);
			else
				say(f, "run %" PRId64 ": %s", s.run,
				    wb_store_run_state_name(s.state));
			f->have_progress = false;
		} else {
			r->state = s.state;
		}
	} else if (m->notify == WB_RPC_NOTIFY_LIVE) {
		struct wb_rpc_live *l = malloc(sizeof(*l));
		if (l && wb_rpc_live_decode(m->params, l, &e) == 0 && find(f, l->run)) {
			struct strip *s = &f->strip;
			if (s->run != l->run || s->rep != l->rep) {
				s->n = 0;
				s->run = l->run;
				s->rep = l->rep;
			}
			for (size_t i = 0; i < l->n; i++) {
				size_t k = (s->first + s->n) % STRIP_POINTS;
				s->t[k] = l->t_s[i];
				s->y[k] = l->lift_n[i];
				if (s->n < STRIP_POINTS)
					s->n++;
				else
					s->first = (s->first + 1) % STRIP_POINTS;
			}
		}
		free(l);
	} else if (m->notify == WB_RPC_NOTIFY_DROPPED) {
		uint64_t n;
		if (wb_rpc_dropped_decode(m->params, &n, &e) == 0)
			f->dropped += n;
	} else if (m->notify == WB_RPC_NOTIFY_RUN_RESULTS) {
		int64_t run;
		const json_t *res;
		struct wb_followed *r = wb_rpc_run_results_decode(m->params, &run, &res, &e) == 0
		                                ? find(f, run)
		                                : NULL;
		if (r) {
			json_decref(r->results);
			r->results = json_incref((json_t *)res);
		}
	} else if (m->notify == WB_RPC_NOTIFY_RUN_MESSAGE) {
		int64_t run;
		const char *text;
		char safe[512];
		if (wb_rpc_run_message_decode(m->params, &run, &text, &e) == 0 &&
		    (f->until_idle || find(f, run)))
			say(f, "run %" PRId64 ": %s", run,
			    wb_report_safe(text, safe, sizeof(safe)));
	} else if (m->notify == WB_RPC_NOTIFY_REP_DONE && !f->tty) {
		struct wb_rpc_rep_done d;
		if (wb_rpc_rep_done_decode(m->params, &d, &e) == 0 && find(f, d.run))
			fprintf(stderr, "run %" PRId64 ": repetition %u/%u recorded\n", d.run,
			        d.rep, d.reps);
	}
}

/* The followed runs that had ended before the subscription. */
static int check_ended(struct follow *f)
{
	for (size_t i = 0; i < f->n; i++) {
		json_t *res = NULL;
		wb_error e;
		enum wb_store_run_state st;
		if (wb_client_call(f->c, WB_RPC_RUN_GET,
		                   json_pack("{s:I}", "run", (json_int_t)f->runs[i].run),
		                   CALL_TIMEOUT_MS, &res, &e) < 0)
			return wb_cmd_daemon_fail(&e);
		if (wb_store_run_state_from_name(json_string_value(json_object_get(res, "state")),
		                                 &st) == 0 &&
		    ended(st) && !ended(f->runs[i].state))
			set_end(&f->runs[i], st,
			        json_string_value(json_object_get(res, "state_reason")));
		json_decref(res);
	}
	return WB_EXIT_OK;
}

int wb_follow(wb_client *c, struct wb_followed **runs, size_t *n, bool until_idle,
              enum wb_follow_view view, volatile sig_atomic_t *interrupted)
{
	struct follow f = {
		.c = c,
		.runs = *runs,
		.n = *n,
		.cap = *n,
		.until_idle = until_idle,
		.view = view,
		.tty = isatty(STDERR_FILENO),
		.interrupted = interrupted,
		.shown_run = -1,
	};
	int rc = WB_EXIT_OK;

	if (until_idle && (rc = next_run(&f)) != WB_EXIT_OK)
		goto out;
	if (f.n == 0) {
		wb_errorf("no run is in progress or queued");
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	if ((rc = check_ended(&f)) != WB_EXIT_OK)
		goto out;
	for (;;) {
		struct wb_rpc_reply m;
		wb_error e;
		if (all_ended(&f)) {
			size_t before = f.n;
			if (!until_idle)
				break;
			if ((rc = next_run(&f)) != WB_EXIT_OK)
				goto out;
			if (f.n == before)
				break; /* idle */
			continue;
		}
		if (interrupted && *interrupted) {
			close_line(&f);
			rc = WB_EXIT_FAILURE;
			goto out;
		}
		int r = wb_client_next(c, 200, &m, &e);
		if (r == -ETIMEDOUT) {
			show(&f, false);
			continue;
		}
		if (r < 0) {
			close_line(&f);
			rc = wb_cmd_daemon_fail(&e);
			goto out;
		}
		on_notification(&f, &m);
		wb_rpc_reply_clear(&m);
	}
	close_line(&f);
	for (size_t i = 0; rc == WB_EXIT_OK && i < f.n; i++)
		if (f.runs[i].state != WB_STORE_RUN_DONE)
			rc = WB_EXIT_FAILURE;
out:
	*runs = f.runs;
	*n = f.n;
	return rc;
}

void wb_followed_free(struct wb_followed *runs, size_t n)
{
	for (size_t i = 0; i < n; i++)
		json_decref(runs[i].results);
	free(runs);
}

/* ---- results ------------------------------------------------------------ */

/* The daemon's source's rate, Hz; NaN when it does not say. */
static double source_rate(wb_client *c)
{
	json_t *res = NULL;
	struct wb_rpc_status st;
	double rate = (double)NAN;

	if (wb_client_call(c, WB_RPC_STATUS, NULL, CALL_TIMEOUT_MS, &res, NULL) == 0 &&
	    wb_rpc_status_decode(res, &st, NULL, 0, NULL) == 0)
		rate = st.rate_hz;
	json_decref(res);
	return rate;
}

int wb_cmd_print_results(wb_client *c, const struct wb_followed *r)
{
	json_t *res = NULL;
	struct wb_result_decoded d;
	wb_error e;
	int rc;

	if (r->state != WB_STORE_RUN_DONE) {
		if (r->reason[0])
			printf("run %" PRId64 ": %s: %s\n", r->run,
			       wb_store_run_state_name(r->state), r->reason);
		else
			printf("run %" PRId64 ": %s\n", r->run, wb_store_run_state_name(r->state));
		return WB_EXIT_OK;
	}
	rc = wb_cmd_call(c, WB_RPC_RUN_GET, json_pack("{s:I}", "run", (json_int_t)r->run), &res);
	if (rc != WB_EXIT_OK)
		return rc;
	/* The analysis's own results when they came; else the database's. */
	const json_t *j = r->results ? r->results : json_object_get(res, "results");
	if (wb_result_json_decode(j, &d, &e) < 0) {
		json_decref(res);
		wb_errorf("run %" PRId64 ": the daemon's results: %s: %s", r->run, e.field,
		          e.message);
		return WB_EXIT_FAILURE;
	}
	const json_t *reps = json_object_get(res, "repetitions");
	double rate = source_rate(c);
	const char **files = calloc(d.result.reps, sizeof(*files));
	double *rates = calloc(d.result.reps, sizeof(*rates));
	if (!files || !rates) {
		rc = WB_EXIT_FAILURE;
		wb_errorf("%s", strerror(ENOMEM));
		goto out;
	}
	for (size_t i = 0; i < d.result.reps; i++) {
		const json_t *rep = json_array_get(reps, i);
		const char *path = json_string_value(json_object_get(rep, "trace_path"));
		files[i] = path ? path : "-";
		rates[i] = rate;
	}
	printf("run %" PRId64 "\n", r->run);
	wb_report_table(&d.result, &d.settings, files, rates);
out:
	free(files);
	free(rates);
	wb_result_decoded_clear(&d);
	json_decref(res);
	return rc;
}
