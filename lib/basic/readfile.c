/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "readfile.h"

void *wb_big_alloc(size_t size)
{
	const size_t huge = (size_t)2 << 20;
	void *p;

	if (size < 2 * huge)
		return malloc(size);
	if (posix_memalign(&p, huge, (size + huge - 1) / huge * huge) != 0)
		return NULL;
	(void)madvise(p, (size + huge - 1) / huge * huge, MADV_HUGEPAGE);
	return p;
}

/* "4 MiB", "512 kB", "100 bytes": a bound as a person reads it. */
static void size_text(size_t n, char *buf, size_t size)
{
	if (n >= (1u << 20) && n % (1u << 20) == 0)
		snprintf(buf, size, "%zu MiB", n >> 20);
	else if (n >= 1024 && n % 1024 == 0)
		snprintf(buf, size, "%zu KiB", n >> 10);
	else
		snprintf(buf, size, "%zu bytes", n);
}

static int too_big(wb_error *e, const char *name, size_t max)
{
	char bound[32];

	size_text(max, bound, sizeof(bound));
	wb_error_set(e, EFBIG, name, 0, NULL, "larger than %s, the most such a file may be", bound);
	return wb_error_kind_set(e, WB_ERROR_INPUT);
}

int wb_read_fd(int fd, const char *name, size_t max, char **ret_buf, size_t *ret_len,
               wb_error *ret_err)
{
	struct stat st;
	size_t cap = 64 * 1024, len = 0;
	char *buf;

	if (fstat(fd, &st) < 0)
		return wb_error_errno(ret_err, errno, name);
	if (S_ISDIR(st.st_mode))
		return wb_error_errno(ret_err, EISDIR, name);
	if (S_ISREG(st.st_mode) && (uintmax_t)st.st_size > max)
		return too_big(ret_err, name, max);
	/* One byte more than the size, to see the end in the same buffer. */
	if (S_ISREG(st.st_mode) && st.st_size > 0)
		cap = (size_t)st.st_size + 1;
	if (cap > max + 1)
		cap = max + 1;
	buf = wb_big_alloc(cap);
	if (!buf)
		return wb_error_errno(ret_err, ENOMEM, name);
	for (;;) {
		if (len > max) {
			free(buf);
			return too_big(ret_err, name, max);
		}
		if (len == cap) {
			size_t ncap = cap > max / 2 ? max + 1 : cap * 2;
			char *nb = ncap > cap ? realloc(buf, ncap) : NULL;
			if (!nb) {
				free(buf);
				return wb_error_errno(ret_err, ENOMEM, name);
			}
			buf = nb;
			cap = ncap;
		}
		ssize_t n = read(fd, buf + len, cap - len);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			int e = errno;
			free(buf);
			return wb_error_errno(ret_err, e, name);
		}
		if (n == 0)
			break;
		len += (size_t)n;
	}
	*ret_buf = buf;
	*ret_len = len;
	return 0;
}

int wb_open_regular(const char *path, wb_error *ret_err)
{
	struct stat st;
	int fd;

	/* O_NONBLOCK: opening a FIFO would otherwise wait for a writer. */
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
	if (fd < 0)
		return wb_error_errno(ret_err, errno, path);
	if (fstat(fd, &st) < 0) {
		int e = errno;
		close(fd);
		return wb_error_errno(ret_err, e, path);
	}
	if (!S_ISREG(st.st_mode)) {
		const char *what = S_ISDIR(st.st_mode)    ? "a folder"
		                   : S_ISFIFO(st.st_mode) ? "a FIFO"
		                   : S_ISCHR(st.st_mode)  ? "a character device"
		                   : S_ISBLK(st.st_mode)  ? "a block device"
		                   : S_ISSOCK(st.st_mode) ? "a socket"
		                                          : "not a file";
		int code = S_ISDIR(st.st_mode) ? EISDIR : EINVAL;
		close(fd);
		wb_error_set(ret_err, code, path, 0, NULL, "not a regular file: %s", what);
		return wb_error_kind_set(ret_err, WB_ERROR_INPUT);
	}
	/* A regular file never blocks; reads stay as they were. */
	(void)fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
	return fd;
}

int wb_read_file(const char *path, size_t max, char **ret_buf, size_t *ret_len, wb_error *ret_err)
{
	int fd, r;

	fd = wb_open_regular(path, ret_err);
	if (fd < 0)
		return fd;
	r = wb_read_fd(fd, path, max, ret_buf, ret_len, ret_err);
	close(fd);
	return r;
}
