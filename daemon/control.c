/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The control socket: see control.h. */
#include "control.h"
#include "clock.h"

#include <errno.h>
#include <fcntl.h>
#include <grp.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "linebuf.h"
#include "rpc.h"

/* How long a client may leave its answers unread before it is closed: its
 * queue full of answers, not notifications (those are dropped instead). */
#define ANSWER_QUEUE_MAX (4u << 20)
/* Runs waiting behind the one in progress (schemas/protocol.md, -32003):
 * status lists every one of them. */
#define QUEUE_MAX 64

struct client {
	wbd_control *c;
	int fd;
	unsigned serial; /* in the log: the pid may be shared */
	sd_event_source *io;
	uid_t uid;
	pid_t pid;
	bool privileged;
	/* What came in, up to a line; since when the line not yet whole
	 * has waited for its end (0: none). */
	struct wb_linebuf in;
	int64_t line_since_ns;
	/* What waits to go out; since when none of it was taken (0: none
	 * waits). */
	char *out;
	size_t out_len, out_cap;
	int64_t out_since_ns;
	bool closing; /* close once out is written */
	/* Subscription. */
	bool subscribed, live;
	double rate_hz;
	int64_t last_progress_ns;
	/* The repetition and phase of the last rep.progress sent: a change
	 * goes out whatever the rate. */
	json_int_t last_rep;
	char last_phase[16];
	uint64_t dropped, dropped_told;
	struct client *next;
};

struct wbd_control {
	sd_event *e;
	int listen_fd;
	sd_event_source *listen_io;
	/* The time-outs' (WBD_CLIENT_TIMEOUT_S): armed at the earliest. */
	sd_event_source *timer;
	wb_store *store;
	wbd_runs *runs;
	struct wbd_info info;
	gid_t group;
	bool have_group;
	bool shutting_down;
	struct client *clients;
	unsigned nclients, serial;
	unsigned nlookers; /* of them, clients that may only look */
	/* Connections refused at the limit since it was reached. */
	uint64_t refused;
	uint64_t dropped_total;
};

#define TIMEOUT_NS ((int64_t)WBD_CLIENT_TIMEOUT_S * 1000000000)

/* The time-outs' timer at deadline_ns (wb_clock_ns()) at the latest. */
static void timer_arm(wbd_control *c, int64_t deadline_ns)
{
	int on = SD_EVENT_OFF;
	uint64_t at = 0, want = (uint64_t)(deadline_ns / 1000);

	if (!c->timer)
		return;
	sd_event_source_get_enabled(c->timer, &on);
	sd_event_source_get_time(c->timer, &at);
	if (on == SD_EVENT_OFF || want < at) {
		sd_event_source_set_time(c->timer, want);
		sd_event_source_set_enabled(c->timer, SD_EVENT_ONESHOT);
	}
}

static void client_close(struct client *cl)
{
	wbd_control *c = cl->c;

	for (struct client **p = &c->clients; *p; p = &(*p)->next)
		if (*p == cl) {
			*p = cl->next;
			break;
		}
	c->nclients--;
	c->nlookers -= !cl->privileged;
	sd_event_source_disable_unref(cl->io);
	close(cl->fd);
	wb_linebuf_clear(&cl->in);
	free(cl->out);
	free(cl);
	if (c->refused) {
		fprintf(stderr,
		        "wingbenchd: refused %" PRIu64 " connection%s at the limit of %d "
		        "clients\n",
		        c->refused, c->refused == 1 ? "" : "s", WBD_CLIENTS_MAX);
		c->refused = 0;
	}
}

/* Closes a client, saying why in the log (a printf format), and what it
 * lost. */
static void client_close_why(struct client *cl, const char *fmt, ...)
	__attribute__((format(printf, 2, 3)));
static void client_close_why(struct client *cl, const char *fmt, ...)
{
	char why[160];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(why, sizeof(why), fmt, ap);
	va_end(ap);
	if (cl->dropped)
		fprintf(stderr,
		        "wingbenchd: client %u (pid %d): %s; it lost %" PRIu64 " notifications\n",
		        cl->serial, (int)cl->pid, why, cl->dropped);
	else
		fprintf(stderr, "wingbenchd: client %u (pid %d): %s\n", cl->serial, (int)cl->pid,
		        why);
	client_close(cl);
}

/* The peer has gone: closed, said in the log when it left something
 * behind. */
static void client_gone(struct client *cl)
{
	size_t half = wb_linebuf_pending(&cl->in);

	if (cl->out_len)
		client_close_why(cl, "gone before taking %zu bytes", cl->out_len);
	else if (half && !cl->closing)
		client_close_why(cl, "gone with half a line (%zu bytes)", half);
	else if (cl->dropped)
		client_close_why(cl, "gone");
	else
		client_close(cl);
}

/* Writes what waits, as much as the socket takes now. 0, or -1 when the
 * client is gone (and closed). */
static int client_flush(struct client *cl)
{
	bool took = false;

	while (cl->out_len > 0) {
		ssize_t n = send(cl->fd, cl->out, cl->out_len, MSG_NOSIGNAL | MSG_DONTWAIT);
		if (n < 0 && errno == EINTR)
			continue;
		if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
			break;
		if (n <= 0) {
			client_gone(cl);
			return -1;
		}
		memmove(cl->out, cl->out + n, cl->out_len - (size_t)n);
		cl->out_len -= (size_t)n;
		took = true;
	}
	if (cl->out_len == 0 && cl->closing) {
		client_close(cl);
		return -1;
	}
	/* A client that takes nothing of what waits is closed in time. */
	if (cl->out_len == 0) {
		cl->out_since_ns = 0;
	} else if (took || !cl->out_since_ns) {
		cl->out_since_ns = wb_clock_ns();
		timer_arm(cl->c, cl->out_since_ns + TIMEOUT_NS);
	}
	/* Closing, nothing more is read: what it sends is not looked at. */
	sd_event_source_set_io_events(cl->io,
	                              (cl->closing ? 0 : EPOLLIN) | (cl->out_len ? EPOLLOUT : 0));
	return 0;
}

/* Queues a line. An answer always (a client that lets ANSWER_QUEUE_MAX of
 * them pile up is closed); a notification only within
 * WBD_CLIENT_QUEUE_MAX, else it is dropped and counted. 0 or -1 (closed). */
static int client_queue(struct client *cl, const char *line, size_t len, bool answer)
{
	size_t limit = answer ? ANSWER_QUEUE_MAX : WBD_CLIENT_QUEUE_MAX;

	if (cl->out_len + len > limit) {
		if (answer) {
			client_close_why(cl, "closed: %zu bytes of answers unread", cl->out_len);
			return -1;
		}
		if (cl->dropped++ == 0)
			fprintf(stderr,
			        "wingbenchd: client %u (pid %d): too slow: its notifications "
			        "are dropped while %zu bytes wait\n",
			        cl->serial, (int)cl->pid, cl->out_len);
		cl->c->dropped_total++;
		return 0;
	}
	if (cl->out_len + len > cl->out_cap) {
		size_t cap = cl->out_cap ? cl->out_cap : 4096;
		while (cap < cl->out_len + len)
			cap *= 2;
		char *p = realloc(cl->out, cap);
		if (!p) {
			client_close(cl);
			return -1;
		}
		cl->out = p;
		cl->out_cap = cap;
	}
	memcpy(cl->out + cl->out_len, line, len);
	cl->out_len += len;
	return 0;
}

static int client_send(struct client *cl, json_t *msg, bool answer)
{
	size_t len;
	char *line = msg ? wb_rpc_encode(msg, &len) : NULL;
	int r;

	json_decref(msg);
	if (!line)
		return 0;
	r = client_queue(cl, line, len, answer);
	free(line);
	return r < 0 ? -1 : client_flush(cl);
}

/* ---- the methods ------------------------------------------------------------ */

static json_t *do_status(wbd_control *c)
{
	struct wb_rpc_status st = {
		.version = c->info.version,
		.pid = (int64_t)getpid(),
		.started_at_ns = c->info.started_at_ns,
		.source_kind = c->info.source_kind,
		.rate_hz = c->info.rate_hz,
		.rig_path = c->info.rig_path,
		.clients = c->nclients,
		.notifications_dropped = c->dropped_total,
	};
	int64_t queue[QUEUE_MAX];

	if (c->runs) {
		st.has_run = wbd_runs_progress(c->runs, &st.run);
		st.queue_len = wbd_runs_queue_ids(c->runs, queue, sizeof(queue) / sizeof(queue[0]));
		st.queue = queue;
		st.results_pending_runs = wbd_runs_pending(c->runs);
		st.results_pending = st.results_pending_runs > 0;
	}
	return wb_rpc_status_json(&st);
}

static json_t *do_run_start(wbd_control *c, const struct wb_rpc_run_start *rs, wb_error *e)
{
	int64_t ids[WB_RPC_SWEEP_MAX];
	size_t n = 0;

	if (c->shutting_down || !c->runs) {
		wb_error_set(e, ESHUTDOWN, NULL, 0, NULL,
		             "wingbenchd is stopping: it starts no run");
		return NULL;
	}
	/* The whole sweep fits, or nothing is queued. */
	int64_t queued[QUEUE_MAX];
	size_t waiting = wbd_runs_queue_ids(c->runs, queued, QUEUE_MAX);
	if (waiting + rs->nfreq > QUEUE_MAX) {
		if (waiting >= QUEUE_MAX)
			wb_error_set(e, EBUSY, NULL, 0, NULL, "the queue holds %zu runs, its most",
			             waiting);
		else
			wb_error_set(e, EBUSY, NULL, 0, NULL,
			             "the queue holds %zu runs of its most %d: %zu more do not fit",
			             waiting, QUEUE_MAX, rs->nfreq);
		return NULL;
	}
	/* Every run of a sweep checked before any is queued. */
	struct wbd_run_request reqs[WB_RPC_SWEEP_MAX];
	for (size_t i = 0; i < rs->nfreq; i++) {
		reqs[i] = (struct wbd_run_request){
			.params = rs->run,
			.reps = rs->has_reps ? rs->reps : 0,
			.tare_s = rs->has_tare_s ? rs->tare_s : (double)NAN,
			.settle_s = rs->has_settle_s ? rs->settle_s : (double)NAN,
			.measure_s = rs->has_measure_s ? rs->measure_s : (double)NAN,
		};
		reqs[i].params.freq_hz = rs->freq_hz[i];
		if (wbd_runs_check(c->runs, &reqs[i], e) < 0) {
			/* The field names which frequency. */
			if (strcmp(e->field, "freq_hz") == 0 && rs->nfreq > 1)
				snprintf(e->field, sizeof(e->field), "freq_hz[%zu]", i);
			return NULL;
		}
	}
	for (size_t i = 0; i < rs->nfreq; i++) {
		if (wbd_runs_queue(c->runs, &reqs[i], &ids[n], e) < 0) {
			/* The database failed half-way: what was queued stays
			 * queued, said in the message. */
			if (n > 0)
				wb_error_prefix(e,
				                "%zu run%s of the sweep queued (the first %" PRId64
				                ")",
				                n, n == 1 ? "" : "s", ids[0]);
			return NULL;
		}
		n++;
	}
	return wb_rpc_runs_json(ids, n);
}

static json_t *do_run_stop(wbd_control *c, const struct wb_rpc_run_ref *ref, struct client *cl,
                           wb_error *e)
{
	char why[128];
	struct wb_store_run run;
	int64_t id = ref->has_run ? ref->run : 0;

	if (!c->runs)
		return wb_error_set(e, ENOENT, NULL, 0, "run", "no run in progress"), NULL;
	if (id == 0) {
		struct wb_rpc_progress p;
		if (!wbd_runs_progress(c->runs, &p)) {
			wb_error_set(e, ENOENT, NULL, 0, "run", "no run in progress");
			return NULL;
		}
		id = p.run;
	}
	snprintf(why, sizeof(why), "stopped by run.stop (uid %u)", (unsigned)cl->uid);
	if (wbd_runs_stop(c->runs, id, why, e) < 0) {
		/* A run that exists but has ended: said so. */
		if (e->code == ENOENT && wb_store_run_get(c->store, id, &run, NULL) == 0) {
			wb_error_set(e, EALREADY, NULL, 0, "run", "run %" PRId64 " is %s", id,
			             wb_store_run_state_name(run.state));
			wb_store_run_clear(&run);
		}
		return NULL;
	}
	return wb_rpc_run_stop_json(id, WB_STORE_RUN_ABORTED);
}

static json_t *do_run_get(wbd_control *c, const struct wb_rpc_run_ref *ref, wb_error *e)
{
	struct wb_store_run run;
	struct wb_store_rep *reps = NULL;
	struct wb_store_analysis_record rec;
	bool have_rec = false;
	size_t n = 0;
	json_t *o;

	if (wb_store_run_get(c->store, ref->run, &run, e) < 0)
		return NULL;
	if (wb_store_reps_get(c->store, ref->run, &reps, &n, e) < 0) {
		wb_store_run_clear(&run);
		return NULL;
	}
	have_rec = wb_store_analysis_newest(c->store, ref->run, true, &rec, NULL) == 0;
	o = wb_rpc_run_get_json(&run, reps, n, have_rec ? &rec : NULL);
	if (have_rec)
		wb_store_analysis_record_clear(&rec);
	wb_store_reps_free(reps, n);
	wb_store_run_clear(&run);
	if (!o)
		wb_error_errno(e, ENOMEM, NULL);
	return o;
}

/* One request: its answer (NULL for a notification), never NULL otherwise. */
static json_t *handle(struct client *cl, struct wb_rpc_request *req)
{
	wbd_control *c = cl->c;
	wb_error e;
	json_t *result = NULL;

	memset(&e, 0, sizeof(e));
	if (req->err.code) {
		e = req->err;
		goto error;
	}
	if (wb_rpc_method_privileged(req->method) && !cl->privileged) {
		fprintf(stderr,
		        "wingbenchd: refused %s to uid %u (pid %d): only root and the group "
		        "wingbench may change what the stand does\n",
		        wb_rpc_method_name(req->method), (unsigned)cl->uid, (int)cl->pid);
		wb_error_set(&e, EPERM, NULL, 0, NULL,
		             "%s needs root or the group wingbench; this caller may only read",
		             wb_rpc_method_name(req->method));
		goto error;
	}
	switch (req->method) {
	case WB_RPC_STATUS:
		result = do_status(c);
		break;
	case WB_RPC_RUN_START:
		result = do_run_start(c, &req->p.run_start, &e);
		break;
	case WB_RPC_RUN_STOP:
		result = do_run_stop(c, &req->p.run, cl, &e);
		break;
	case WB_RPC_RUN_GET:
		result = do_run_get(c, &req->p.run, &e);
		break;
	case WB_RPC_SUBSCRIBE:
		cl->subscribed = true;
		cl->live = req->p.subscribe.live;
		cl->rate_hz = req->p.subscribe.rate_hz;
		result = wb_rpc_subscribed_json(true);
		break;
	case WB_RPC_UNSUBSCRIBE:
		cl->subscribed = false;
		result = wb_rpc_subscribed_json(false);
		break;
	default:
		wb_error_set(&e, ENOSYS, NULL, 0, "method", "unknown method");
		break;
	}
	if (result)
		return req->notification ? (json_decref(result), NULL)
		                         : wb_rpc_result_new(req->id, result);
	if (!e.code)
		wb_error_errno(&e, ENOMEM, NULL);
error:
	/* A valid request without an id gets no answer, even an error. */
	if (req->notification)
		return NULL;
	return wb_rpc_error_new(req->id, &e);
}

/* One whole line (without its "\n"). 0, or -1 when the client is gone. */
static int client_line(struct client *cl, const char *line, size_t len)
{
	wb_error e;
	struct wb_rpc_batch *b = wb_rpc_parse(line, len, &e);
	json_t *answer;

	if (!b)
		return client_send(cl, wb_rpc_error_new(NULL, &e), true);
	if (!b->array) {
		answer = handle(cl, &b->req[0]);
	} else {
		answer = json_array();
		for (size_t i = 0; i < b->n; i++) {
			json_t *a = handle(cl, &b->req[i]);
			if (a)
				json_array_append_new(answer, a);
		}
		if (json_array_size(answer) == 0) {
			json_decref(answer);
			answer = NULL;
		}
	}
	wb_rpc_batch_free(b);
	return answer ? client_send(cl, answer, true) : 0;
}

static int on_client(sd_event_source *es, int fd, uint32_t revents, void *userdata)
{
	struct client *cl = userdata;

	(void)es;
	if (revents & EPOLLOUT) {
		if (client_flush(cl) < 0)
			return 0;
	}
	if (!(revents & (EPOLLIN | EPOLLHUP | EPOLLERR)) || cl->closing)
		return 0;
	/* Up to a buffer's worth each time: the loop serves the others too. */
	ssize_t n = wb_linebuf_recv(&cl->in, fd, MSG_DONTWAIT);
	if (n == -EAGAIN || n == -EINTR)
		return 0;
	if (n == -EMSGSIZE) {
		/* Its end cannot be found: answered, then closed. */
		wb_error e;
		wb_error_set(&e, EMSGSIZE, NULL, 0, NULL,
		             "a line of more than %d bytes: the connection is closed",
		             WB_RPC_LINE_MAX - 1);
		cl->closing = true;
		client_send(cl, wb_rpc_error_new(NULL, &e), true);
		return 0;
	}
	if (n == 0 && cl->out_len) {
		/* The end of its requests (shutdown(SHUT_WR), as socat -t
		 * does): their answers still go, then the close. */
		cl->closing = true;
		client_flush(cl);
		return 0;
	}
	if (n <= 0) {
		client_gone(cl);
		return 0;
	}
	const char *line;
	size_t len;
	bool whole = false;
	while (wb_linebuf_next(&cl->in, &line, &len)) {
		if (client_line(cl, line, len) < 0)
			return 0;
		whole = true;
	}
	/* A line not yet whole must end in time (from its first byte: a
	 * byte now and then does not keep it open). */
	if (wb_linebuf_pending(&cl->in) == 0) {
		cl->line_since_ns = 0;
	} else if (whole || !cl->line_since_ns) {
		cl->line_since_ns = wb_clock_ns();
		timer_arm(cl->c, cl->line_since_ns + TIMEOUT_NS);
	}
	return 0;
}

/* The error as a line, id null, as much of it as the socket takes now: the
 * last word to a connection about to be closed. */
static void send_last(int fd, wb_error *e)
{
	json_t *m = wb_rpc_error_new(NULL, e);
	size_t n;
	char *line = m ? wb_rpc_encode(m, &n) : NULL;

	if (line)
		(void)!send(fd, line, n, MSG_NOSIGNAL | MSG_DONTWAIT);
	free(line);
	json_decref(m);
}

/* The time-outs: a client that has taken nothing of what waits for it,
 * or left a line unfinished, for WBD_CLIENT_TIMEOUT_S is closed. */
static int on_timer(sd_event_source *es, uint64_t usec, void *userdata)
{
	wbd_control *c = userdata;
	int64_t now = wb_clock_ns(), next = INT64_MAX;

	(void)es;
	(void)usec;
	for (struct client *cl = c->clients, *nx; cl; cl = nx) {
		nx = cl->next;
		if (cl->out_len && now - cl->out_since_ns >= TIMEOUT_NS) {
			client_close_why(cl, "closed: %zu bytes waiting, none taken for %d s",
			                 cl->out_len, WBD_CLIENT_TIMEOUT_S);
			continue;
		}
		if (!cl->closing && cl->line_since_ns && now - cl->line_since_ns >= TIMEOUT_NS) {
			size_t half = wb_linebuf_pending(&cl->in);
			/* Told, unless it would land inside a line of ours. */
			if (!cl->out_len) {
				wb_error e;
				wb_error_set(&e, EBADMSG, NULL, 0, NULL,
				             "a line not ended %d s after its first byte (%zu bytes "
				             "without a \"\\n\"): the connection is closed",
				             WBD_CLIENT_TIMEOUT_S, half);
				send_last(cl->fd, &e);
			}
			client_close_why(cl, "closed: half a line (%zu bytes) for %d s", half,
			                 WBD_CLIENT_TIMEOUT_S);
			continue;
		}
		if (cl->out_len && cl->out_since_ns + TIMEOUT_NS < next)
			next = cl->out_since_ns + TIMEOUT_NS;
		if (!cl->closing && cl->line_since_ns && cl->line_since_ns + TIMEOUT_NS < next)
			next = cl->line_since_ns + TIMEOUT_NS;
	}
	sd_event_source_set_enabled(c->timer, SD_EVENT_OFF);
	if (next != INT64_MAX)
		timer_arm(c, next);
	return 0;
}

/* Whether the peer may change what the stand does: root, the daemon's own
 * user, or a member of the group wingbench (primary or supplementary). */
static bool peer_privileged(wbd_control *c, int fd, const struct ucred *cred)
{
	gid_t groups[256];
	socklen_t len = sizeof(groups);

	if (cred->uid == 0 || cred->uid == geteuid())
		return true;
	if (!c->have_group)
		return false;
	if (cred->gid == c->group)
		return true;
	if (getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups, &len) == 0)
		for (size_t i = 0; i < len / sizeof(gid_t); i++)
			if (groups[i] == c->group)
				return true;
	return false;
}

static int on_accept(sd_event_source *es, int fd, uint32_t revents, void *userdata)
{
	wbd_control *c = userdata;

	(void)es;
	(void)revents;
	for (;;) {
		int cfd = accept4(fd, NULL, NULL, SOCK_CLOEXEC | SOCK_NONBLOCK);
		if (cfd < 0)
			return 0;
		struct ucred cred = { 0 };
		socklen_t len = sizeof(cred);
		if (getsockopt(cfd, SOL_SOCKET, SO_PEERCRED, &cred, &len) < 0) {
			close(cfd);
			continue;
		}
		const bool privileged = peer_privileged(c, cfd, &cred);
		const bool full = c->nclients >= WBD_CLIENTS_MAX;
		if (full ||
		    (!privileged && c->nlookers >= WBD_CLIENTS_MAX - WBD_CLIENTS_RESERVED)) {
			wb_error e;
			if (full)
				wb_error_set(&e, EUSERS, NULL, 0, NULL,
				             "%u clients already: try again later", c->nclients);
			else
				wb_error_set(&e, EUSERS, NULL, 0, NULL,
				             "%u clients who may only look already (the last %d "
				             "places are for root and the group wingbench): try "
				             "again later",
				             c->nlookers, WBD_CLIENTS_RESERVED);
			if (c->refused++ == 0)
				fprintf(stderr,
				        "wingbenchd: refusing connections until one leaves: %s\n",
				        e.message);
			send_last(cfd, &e);
			close(cfd);
			continue;
		}
		struct client *cl = calloc(1, sizeof(*cl));
		if (!cl || sd_event_add_io(c->e, &cl->io, cfd, EPOLLIN, on_client, cl) < 0) {
			free(cl);
			close(cfd);
			continue;
		}
		cl->c = c;
		cl->fd = cfd;
		cl->serial = ++c->serial;
		wb_linebuf_init(&cl->in, WB_RPC_LINE_MAX);
		cl->uid = cred.uid;
		cl->pid = cred.pid;
		cl->privileged = privileged;
		cl->next = c->clients;
		c->clients = cl;
		c->nclients++;
		c->nlookers += !privileged;
	}
}

wbd_control *wbd_control_new(sd_event *e, int listen_fd, wb_store *store,
                             const struct wbd_info *info)
{
	wbd_control *c = calloc(1, sizeof(*c));
	struct group *g;
	int r;

	if (!c)
		return NULL;
	c->e = e;
	c->listen_fd = listen_fd;
	c->store = store;
	c->info = *info;
	g = getgrnam("wingbench");
	if (g) {
		c->group = g->gr_gid;
		c->have_group = true;
	}
	r = sd_event_add_io(e, &c->listen_io, listen_fd, EPOLLIN, on_accept, c);
	/* Off until a client has a deadline; a second late is fine. */
	if (r >= 0)
		r = sd_event_add_time(e, &c->timer, CLOCK_MONOTONIC, 0, 1000000, on_timer, c);
	if (r >= 0)
		r = sd_event_source_set_enabled(c->timer, SD_EVENT_OFF);
	if (r < 0) {
		sd_event_source_disable_unref(c->listen_io);
		free(c);
		errno = -r;
		return NULL;
	}
	return c;
}

void wbd_control_set_runs(wbd_control *c, wbd_runs *runs)
{
	c->runs = runs;
}

void wbd_control_notify(const char *method, json_t *msg, void *userdata)
{
	wbd_control *c = userdata;
	int64_t t = wb_clock_ns();
	bool progress = strcmp(method, "rep.progress") == 0, live = strcmp(method, "live") == 0;
	char *line = NULL;
	size_t len = 0;

	for (struct client *cl = c->clients, *next; cl; cl = next) {
		next = cl->next;
		if (!cl->subscribed || (live && !cl->live))
			continue;
		/* The subscriber's rate: rep.progress at most rate_hz a
		 * second but at each change of repetition or phase; live
		 * blocks as they come (10 a second), whole. */
		int64_t *last = progress ? &cl->last_progress_ns : NULL;
		if (progress) {
			const json_t *params = json_object_get(msg, "params");
			json_int_t rep = json_integer_value(json_object_get(params, "rep"));
			const char *phase = json_string_value(json_object_get(params, "phase"));
			bool changed = rep != cl->last_rep ||
			               (phase &&
			                strncmp(phase, cl->last_phase, sizeof(cl->last_phase)));
			if (!changed && t - *last < (int64_t)(1e9 / cl->rate_hz))
				continue;
			cl->last_rep = rep;
			snprintf(cl->last_phase, sizeof(cl->last_phase), "%s", phase ? phase : "");
		}
		if (last)
			*last = t;
		if (!line) {
			line = wb_rpc_encode(msg, &len);
			if (!line)
				return;
		}
		/* First what it lost, when it can take it. */
		if (cl->dropped > cl->dropped_told && cl->out_len < WBD_CLIENT_QUEUE_MAX / 2) {
			json_t *d = wb_rpc_notify_dropped(cl->dropped - cl->dropped_told);
			size_t dl;
			char *dline = d ? wb_rpc_encode(d, &dl) : NULL;
			json_decref(d);
			if (dline && client_queue(cl, dline, dl, false) == 0)
				cl->dropped_told = cl->dropped;
			free(dline);
		}
		if (client_queue(cl, line, len, false) == 0)
			client_flush(cl);
	}
	free(line);
}

void wbd_control_shutdown(wbd_control *c)
{
	c->shutting_down = true;
	c->listen_io = sd_event_source_disable_unref(c->listen_io);
}

wbd_control *wbd_control_free(wbd_control *c)
{
	if (!c)
		return NULL;
	while (c->clients) {
		client_flush(c->clients);
		if (c->clients)
			client_close(c->clients);
	}
	sd_event_source_disable_unref(c->listen_io);
	sd_event_source_disable_unref(c->timer);
	if (c->listen_fd >= 0)
		close(c->listen_fd);
	free(c);
	return NULL;
}
