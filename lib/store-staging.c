/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * A run's trace files written where an unfinished run cannot block a later
 * one, and the leftovers of a writer that died found again (store.h,
 * "staging and recovery").
 *
 * A staging folder is <traces>/.staging/<prefix>-XXXXXX, with a lock file
 * its writer holds (flock) while it lives. The run's traces are written
 * there, synced, and the folder renamed to run-NNNNNN inside the write
 * transaction that adds their rows, just before the commit: a crash
 * before the rename leaves a staging folder whose lock is free; one
 * between the rename and the commit a run folder without a row. Both are
 * what wb_store_recover() takes away, under the write lock, so that no
 * writer's folder can be mistaken for a leftover.
 */
#include "atomicfile.h"
#include "store-private.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "crashpoint.h"

#define STAGING ".staging"
#define QUARANTINE ".quarantine"
#define LOCK_NAME ".lock"

struct wb_store_staging {
	wb_store *s;
	char *dir;   /* the staging folder */
	char *final; /* the run folder it became, once renamed */
	int lock_fd;
	bool done; /* committed: nothing to undo */
};

/* Removes path and everything under it (trace files are read-only: that
 * does not stop unlink). 0 or the first -errno. */
static int remove_tree(const char *path)
{
	DIR *d = opendir(path);
	struct dirent *de;
	int r = 0;

	if (!d)
		return errno == ENOENT ? 0 : -errno;
	while ((de = readdir(d))) {
		char *p;
		struct stat st;
		if (strcmp(de->d_name, ".") == 0 || strcmp(de->d_name, "..") == 0)
			continue;
		if (asprintf(&p, "%s/%s", path, de->d_name) < 0) {
			r = -ENOMEM;
			break;
		}
		if (lstat(p, &st) == 0 && S_ISDIR(st.st_mode))
			r = remove_tree(p) < 0 && r == 0 ? -errno : r;
		else if (unlink(p) < 0 && r == 0)
			r = -errno;
		free(p);
	}
	closedir(d);
	if (rmdir(path) < 0 && r == 0)
		r = -errno;
	return r;
}

static int ensure_dir(wb_store *s, const char *path)
{
	struct stat st;

	if (mkdir(path, 0777) == 0 ||
	    (errno == EEXIST && stat(path, &st) == 0 && S_ISDIR(st.st_mode)))
		return 0;
	return store_fail_errno(s, errno == EEXIST ? -ENOTDIR : -errno, path);
}

wb_store_staging *wb_store_staging_new(wb_store *s, const char *prefix, wb_error *ret_err)
{
	wb_store_staging *st = NULL;
	char *base = NULL, *lock = NULL;
	int r = 0;

	if (s->readonly) {
		r = store_fail(s, -EROFS, "the database was opened read-only");
		goto out;
	}
	if (!s->in_tx) {
		r = store_fail(s, -EINVAL, "staging: no transaction");
		goto out;
	}
	st = calloc(1, sizeof(*st));
	if (!st || asprintf(&base, "%s/" STAGING, s->trace_dir) < 0) {
		base = NULL;
		r = store_fail(s, -ENOMEM, "out of memory");
		goto out;
	}
	st->s = s;
	st->lock_fd = -1;
	r = ensure_dir(s, base);
	/* mkdir, not mkdtemp: the folder becomes the run's, with the mode any
	 * run folder has (0777 less the umask), readable by whoever reads
	 * the database. */
	for (int tries = 0; r == 0 && !st->dir; tries++) {
		unsigned rnd = 0;
		if (getrandom(&rnd, sizeof(rnd), 0) != (ssize_t)sizeof(rnd))
			rnd = (unsigned)getpid() * 2654435761u + (unsigned)tries;
		if (asprintf(&st->dir, "%s/%s-%08x", base, prefix ? prefix : "run", rnd) < 0) {
			st->dir = NULL;
			r = store_fail(s, -ENOMEM, "out of memory");
		} else if (mkdir(st->dir, 0777) < 0) {
			if (errno != EEXIST || tries > 100)
				r = store_fail_errno(s, -errno, st->dir);
			free(st->dir);
			st->dir = NULL;
		}
	}
	if (r == 0 && asprintf(&lock, "%s/" LOCK_NAME, st->dir) < 0) {
		lock = NULL;
		r = store_fail(s, -ENOMEM, "out of memory");
	}
	/* Held for the folder's life: recovery takes only a folder whose
	 * lock it can have. */
	if (r == 0) {
		st->lock_fd = open(lock, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
		if (st->lock_fd < 0 || flock(st->lock_fd, LOCK_EX | LOCK_NB) < 0)
			r = store_fail_errno(s, -errno, lock);
	}
out:
	free(base);
	free(lock);
	store_done(s, r, ret_err);
	if (r < 0) {
		wb_store_staging_free(st);
		errno = -r;
		return NULL;
	}
	return st;
}

int wb_store_staging_path(wb_store_staging *st, int64_t run_id, unsigned rep, char **ret_relative,
                          char **ret_absolute, wb_error *ret_err)
{
	char *rel = NULL, *abs = NULL;
	wb_store *s = st->s;
	int r = store_rep_name(s, run_id, rep, &rel);

	if (r < 0)
		return store_done(s, r, ret_err);
	if (asprintf(&abs, "%s/rep-%02u.wbt", st->dir, rep) < 0)
		abs = NULL;
	if (!abs) {
		free(rel);
		free(abs);
		return store_done(s, store_fail(s, -ENOMEM, "out of memory"), ret_err);
	}
	*ret_relative = rel;
	*ret_absolute = abs;
	return store_done(s, 0, ret_err);
}

/* A run folder without its row, or a file of one that is not a trace:
 * moved to .quarantine (traces no row names may still be wanted by
 * someone), name relative to the trace folder, its '/' made '-' there.
 * Adds what it did to *ret. */
static int quarantine(wb_store *s, const char *name, struct wb_store_recovery *ret)
{
	char *from = NULL, *qdir = NULL, *to = NULL;
	struct timespec now;
	int r = 0;

	clock_gettime(CLOCK_REALTIME, &now);
	if (asprintf(&from, "%s/%s", s->trace_dir, name) < 0 ||
	    asprintf(&qdir, "%s/" QUARANTINE, s->trace_dir) < 0 ||
	    asprintf(&to, "%s/%s.%lld", qdir, name, (long long)now.tv_sec) < 0) {
		r = store_fail(s, -ENOMEM, "out of memory");
		goto out;
	}
	for (char *c = to + strlen(qdir) + 1; *c; c++)
		if (*c == '/')
			*c = '-';
	r = ensure_dir(s, qdir);
	if (r == 0 && rename(from, to) < 0)
		r = store_fail_errno(s, -errno, from);
	if (r == 0) {
		ret->quarantined++;
		snprintf(ret->last, sizeof(ret->last), "%s", to);
	}
out:
	free(from);
	free(qdir);
	free(to);
	return r;
}

/* Whether the trace folder's entry name is a run folder, and its run. */
static bool run_folder(const char *name, int64_t *ret_id)
{
	char *end;
	long long id;

	if (strncmp(name, "run-", 4) != 0 || name[4] < '0' || name[4] > '9')
		return false;
	id = strtoll(name + 4, &end, 10);
	if (*end || id <= 0)
		return false;
	*ret_id = id;
	return true;
}

/* Inside the write lock. */
static int recover(wb_store *s, struct wb_store_recovery *ret)
{
	char *staging = NULL;
	DIR *d;
	struct dirent *de;
	int r = 0;

	/* Staging folders whose writer died: their lock is free. */
	if (asprintf(&staging, "%s/" STAGING, s->trace_dir) < 0)
		return store_fail(s, -ENOMEM, "out of memory");
	d = opendir(staging);
	while (d && r == 0 && (de = readdir(d))) {
		char *dir = NULL, *lock = NULL;
		int fd;
		if (de->d_name[0] == '.')
			continue;
		if (asprintf(&dir, "%s/%s", staging, de->d_name) < 0 ||
		    asprintf(&lock, "%s/" LOCK_NAME, dir) < 0) {
			free(dir);
			r = store_fail(s, -ENOMEM, "out of memory");
			break;
		}
		fd = open(lock, O_RDWR | O_CLOEXEC);
		if (fd < 0 || flock(fd, LOCK_EX | LOCK_NB) == 0) {
			int e = remove_tree(dir);
			if (e < 0)
				r = store_fail_errno(s, e, dir);
			else
				ret->removed++;
		}
		if (fd >= 0)
			close(fd);
		free(dir);
		free(lock);
	}
	if (d)
		closedir(d);
	free(staging);
	if (r < 0)
		return r;

	/* Run folders no row names: a crash between the rename and the
	 * commit, or one of an older wingbench's imports. */
	d = opendir(s->trace_dir);
	if (!d)
		return errno == ENOENT ? 0 : store_fail_errno(s, -errno, s->trace_dir);
	while (r == 0 && (de = readdir(d))) {
		int64_t id;
		if (!run_folder(de->d_name, &id))
			continue;
		r = store_run_exists(s, id);
		if (r == -ENOENT) {
			memset(&s->error, 0, sizeof(s->error));
			r = quarantine(s, de->d_name, ret);
		}
	}
	closedir(d);
	if (r == 0 && (ret->removed || ret->quarantined)) {
		r = wb_sync_dir(s->trace_dir);
		if (r < 0)
			r = store_fail_errno(s, r, s->trace_dir);
	}
	return r;
}

int wb_store_recover(wb_store *s, struct wb_store_recovery *ret, wb_error *ret_err)
{
	struct wb_store_recovery rec = { 0 };
	bool own_tx = !s->in_tx;
	int r;

	if (s->readonly)
		return store_done(s, store_fail(s, -EROFS, "the database was opened read-only"),
		                  ret_err);
	if (own_tx) {
		r = wb_store_begin(s, ret_err);
		if (r < 0)
			return r;
	}
	r = recover(s, &rec);
	if (own_tx) {
		if (r < 0)
			wb_store_rollback(s, NULL);
		else
			r = wb_store_commit(s, ret_err) < 0 ? -EIO : 0;
	}
	if (r == 0 && ret)
		*ret = rec;
	return own_tx && r == 0 ? 0 : store_done(s, r, ret_err);
}

int wb_store_rep_quarantine(wb_store *s, int64_t run_id, unsigned rep,
                            struct wb_store_recovery *ret, wb_error *ret_err)
{
	struct wb_store_recovery rec = { 0 };
	char *name;
	int r;

	if (s->readonly)
		return store_done(s, store_fail(s, -EROFS, "the database was opened read-only"),
		                  ret_err);
	r = store_rep_name(s, run_id, rep, &name);
	if (r < 0)
		return store_done(s, r, ret_err);
	r = quarantine(s, name, ret ? ret : &rec);
	free(name);
	return store_done(s, r, ret_err);
}

int wb_store_staging_commit(wb_store_staging *st, int64_t run_id, wb_error *ret_err)
{
	wb_store *s = st->s;
	char *final = NULL, *lock;
	int r;

	if (!s->in_tx)
		return store_done(s, store_fail(s, -EINVAL, "staging: no transaction"), ret_err);
	if (asprintf(&final, "%s/run-%06" PRId64, s->trace_dir, run_id) < 0)
		return store_done(s, store_fail(s, -ENOMEM, "out of memory"), ret_err);
	r = wb_sync_dir(st->dir);
	if (r < 0) {
		r = store_fail_errno(s, r, st->dir);
		goto out;
	}
	/* The lock file stays out of the run's folder; the write lock this
	 * transaction holds keeps recovery away from here on. */
	if (asprintf(&lock, "%s/" LOCK_NAME, st->dir) < 0) {
		r = store_fail(s, -ENOMEM, "out of memory");
		goto out;
	}
	(void)unlink(lock);
	free(lock);
	wb_crash_point("staging: before the rename");
	if (rename(st->dir, final) < 0) {
		if (errno != EEXIST && errno != ENOTEMPTY) {
			r = store_fail_errno(s, -errno, final);
			goto out;
		}
		/* A crashed writer's folder of the same run id (the id is
		 * this transaction's new one: no committed run has it, and
		 * none will while it holds the write lock). Out of the way,
		 * then again. */
		struct wb_store_recovery rec = { 0 };
		r = quarantine(s, strrchr(final, '/') + 1, &rec);
		if (r == 0 && rename(st->dir, final) < 0)
			r = store_fail_errno(s, -errno, final);
		if (r < 0)
			goto out;
	}
	st->final = final;
	final = NULL;
	r = wb_sync_dir(s->trace_dir);
	if (r < 0)
		r = store_fail_errno(s, r, s->trace_dir);
	wb_crash_point("staging: renamed, before the commit");
out:
	free(final);
	return store_done(s, r, ret_err);
}

void wb_store_staging_done(wb_store_staging *st)
{
	if (st)
		st->done = true;
}

wb_store_staging *wb_store_staging_free(wb_store_staging *st)
{
	if (!st)
		return NULL;
	/* Not committed: the folder goes, wherever it is now. The lock goes
	 * last, so that no recovery takes the folder meanwhile. */
	if (!st->done) {
		if (st->final)
			(void)remove_tree(st->final);
		else if (st->dir)
			(void)remove_tree(st->dir);
	}
	if (st->lock_fd >= 0)
		close(st->lock_fd);
	free(st->dir);
	free(st->final);
	free(st);
	return NULL;
}
