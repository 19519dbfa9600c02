/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "atomicfile.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

struct wb_atomic_file {
	char *target; /* as named */
	char *dest;   /* what the rename replaces: target, or its link's target */
	char *tmp;    /* the temporary file; NULL when writing in place */
	FILE *stream;
	unsigned flags;
	bool is_stdout;
};

static void free_file(wb_atomic_file *f)
{
	free(f->target);
	free(f->dest);
	free(f->tmp);
	free(f);
}

/* The folder part of path ("." when none), malloc'd. */
static char *folder_of(const char *path)
{
	const char *slash = strrchr(path, '/');

	if (!slash)
		return strdup(".");
	if (slash == path)
		return strdup("/");
	return strndup(path, (size_t)(slash - path));
}

/* Creates ".BASE.XXXXXX" beside dest with O_EXCL and mode 0666, which the
 * kernel reduces by the umask: no umask() call, so no race with threads. */
static int create_temp(wb_atomic_file *f, int *ret_fd)
{
	const char *slash = strrchr(f->dest, '/');
	const char *base = slash ? slash + 1 : f->dest;
	int dirlen = slash ? (int)(slash - f->dest + 1) : 0;

	for (int attempt = 0; attempt < 100; attempt++) {
		uint64_t rnd = 0;
		char *tmp;
		int fd;

		if (getrandom(&rnd, sizeof(rnd), GRND_NONBLOCK) != (ssize_t)sizeof(rnd))
			rnd ^= (uint64_t)getpid() << 32 ^ (uint64_t)(uintptr_t)&rnd ^
			       (uint64_t)attempt;
		if (asprintf(&tmp, "%.*s.%s.%06llx", dirlen, f->dest, base,
		             (unsigned long long)(rnd & 0xffffff)) < 0)
			return -ENOMEM;
		fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0666);
		if (fd >= 0) {
			f->tmp = tmp;
			*ret_fd = fd;
			return 0;
		}
		free(tmp);
		if (errno != EEXIST)
			return -errno;
	}
	return -EEXIST;
}

/* Refuses what is not to be written, as bad input. */
static int refuse(wb_error *e, int code, const char *path, const char *why)
{
	wb_error_set(e, code, path, 0, NULL, "%s", why);
	return wb_error_kind_set(e, WB_ERROR_INPUT);
}

/* Where the bytes of a symbolic link's target go: the file it names,
 * which need not exist yet (a dangling link names a new file). */
static int link_target(const char *path, char **ret_dest, wb_error *e)
{
	char buf[PATH_MAX], *dest;
	ssize_t n;

	dest = realpath(path, NULL);
	if (dest) {
		*ret_dest = dest;
		return 0;
	}
	if (errno != ENOENT)
		return wb_error_errno(e, errno, path);
	n = readlink(path, buf, sizeof(buf) - 1);
	if (n < 0)
		return wb_error_errno(e, errno, path);
	buf[n] = 0;
	/* A relative target is relative to the link's folder. */
	if (buf[0] == '/' || !strchr(path, '/'))
		dest = strdup(buf);
	else if (asprintf(&dest, "%.*s/%s", (int)(strrchr(path, '/') - path), path, buf) < 0)
		dest = NULL;
	if (!dest)
		return wb_error_errno(e, ENOMEM, path);
	*ret_dest = dest;
	return 0;
}

wb_atomic_file *wb_atomic_file_open(const char *path, unsigned flags, wb_error *ret_err)
{
	wb_atomic_file *f;
	struct stat st;
	bool exists;
	int fd = -1, r;

	if (!path || !*path) {
		refuse(ret_err, EINVAL, path, "no file name");
		return NULL;
	}
	f = calloc(1, sizeof(*f));
	if (!f || !(f->target = strdup(path))) {
		free(f);
		wb_error_errno(ret_err, ENOMEM, path);
		return NULL;
	}
	f->flags = flags;
	if (strcmp(path, "-") == 0) {
		f->is_stdout = true;
		f->stream = stdout;
		return f;
	}

	exists = lstat(path, &st) == 0;
	if (!exists && errno != ENOENT) {
		r = wb_error_errno(ret_err, errno, path);
		goto fail;
	}
	if (exists && (flags & WB_ATOMIC_NOREPLACE)) {
		r = refuse(ret_err, EEXIST, path, "exists, not overwritten");
		goto fail;
	}
	if (exists && S_ISLNK(st.st_mode)) {
		r = link_target(path, &f->dest, ret_err);
		if (r < 0)
			goto fail;
		exists = stat(f->dest, &st) == 0;
	} else {
		f->dest = strdup(path);
		if (!f->dest) {
			r = wb_error_errno(ret_err, ENOMEM, path);
			goto fail;
		}
	}
	if (exists && S_ISDIR(st.st_mode)) {
		r = refuse(ret_err, EISDIR, path, "is a folder");
		goto fail;
	}
	if (exists && (S_ISFIFO(st.st_mode) || S_ISCHR(st.st_mode))) {
		/* Nothing to replace: straight into it. */
		fd = open(f->dest, O_WRONLY | O_CLOEXEC | O_NOCTTY);
		if (fd < 0) {
			r = wb_error_errno(ret_err, errno, path);
			goto fail;
		}
	} else {
		if (exists && !S_ISREG(st.st_mode)) {
			r = refuse(ret_err, EINVAL, path,
			           "is neither a regular file, a FIFO nor a character device");
			goto fail;
		}
		if (exists &&
		    ((st.st_mode & 0222) == 0 ||
		     (geteuid() != 0 && faccessat(AT_FDCWD, f->dest, W_OK, AT_EACCESS) < 0))) {
			r = refuse(ret_err, EACCES, path, "read-only: not replaced");
			goto fail;
		}
		r = create_temp(f, &fd);
		if (r < 0) {
			char *dir = folder_of(f->dest);
			wb_error_errno(ret_err, -r, dir ? dir : path);
			free(dir);
			goto fail;
		}
		/* A replacement keeps the permissions of what it replaces. */
		if (exists)
			(void)fchmod(fd, st.st_mode & 07777);
	}
	f->stream = fdopen(fd, "w");
	if (!f->stream) {
		r = wb_error_errno(ret_err, errno, path);
		goto fail;
	}
	return f;

fail:
	if (fd >= 0)
		close(fd);
	if (f->tmp)
		unlink(f->tmp);
	free_file(f);
	errno = -r;
	return NULL;
}

FILE *wb_atomic_file_stream(wb_atomic_file *f)
{
	return f->stream;
}

const char *wb_atomic_file_path(const wb_atomic_file *f)
{
	if (f->is_stdout)
		return "/dev/stdout";
	return f->tmp ? f->tmp : f->target;
}

const char *wb_atomic_file_target(const wb_atomic_file *f)
{
	return f->target;
}

/* Renames tmp to dest unless dest exists (-EEXIST). */
static int rename_noreplace(const char *tmp, const char *dest)
{
	if (renameat2(AT_FDCWD, tmp, AT_FDCWD, dest, RENAME_NOREPLACE) == 0)
		return 0;
	if (errno != EINVAL && errno != ENOSYS)
		return -errno;
	/* A filesystem without RENAME_NOREPLACE: a link fails on an existing
	 * name as well. */
	if (link(tmp, dest) < 0)
		return -errno;
	return unlink(tmp) < 0 ? -errno : 0;
}

int wb_sync_dir(const char *dir)
{
	int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	int r = 0;

	if (fd < 0)
		return -errno;
	/* Some filesystems cannot sync a folder: nothing more to do there. */
	if (fsync(fd) < 0 && errno != EINVAL)
		r = -errno;
	close(fd);
	return r;
}

int wb_sync_parent(const char *path)
{
	char *dir = folder_of(path);
	int r;

	if (!dir)
		return -ENOMEM;
	r = wb_sync_dir(dir);
	free(dir);
	return r;
}

int wb_atomic_file_commit(wb_atomic_file *f, wb_error *ret_err)
{
	int r = 0;

	if (f->is_stdout) {
		if (fflush(stdout) != 0 || ferror(stdout))
			r = wb_error_errno(ret_err, errno ? errno : EIO, "standard output");
		free_file(f);
		return r;
	}
	if (fflush(f->stream) != 0 || ferror(f->stream))
		r = -(errno ? errno : EIO);
	/* A device or FIFO has nothing to sync (EINVAL); a file must be on
	 * disk before its name replaces the old one. */
	if (r == 0 && f->tmp && fsync(fileno(f->stream)) < 0)
		r = -errno;
	if (fclose(f->stream) != 0 && r == 0)
		r = -(errno ? errno : EIO);
	f->stream = NULL;
	if (r == 0 && f->tmp) {
		if (f->flags & WB_ATOMIC_NOREPLACE)
			r = rename_noreplace(f->tmp, f->dest);
		else if (rename(f->tmp, f->dest) < 0)
			r = -errno;
		if (r == 0) {
			free(f->tmp);
			f->tmp = NULL;
			(void)wb_sync_parent(f->dest);
		}
	}
	if (r < 0) {
		if (r == -EEXIST)
			refuse(ret_err, EEXIST, f->target, "exists, not overwritten");
		else
			wb_error_errno(ret_err, -r, f->target);
	}
	wb_atomic_file_abort(f);
	return r;
}

wb_atomic_file *wb_atomic_file_abort(wb_atomic_file *f)
{
	if (!f)
		return NULL;
	if (f->stream && !f->is_stdout)
		fclose(f->stream);
	if (f->tmp)
		unlink(f->tmp);
	free_file(f);
	return NULL;
}
