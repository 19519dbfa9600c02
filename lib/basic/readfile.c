/* SPDX-License-Identifier: GPL-3.0-or-later */
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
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

int wb_read_fd(int fd, size_t max, char **ret_buf, size_t *ret_len)
{
	struct stat st;
	size_t cap = 64 * 1024, len = 0;
	char *buf;

	if (fstat(fd, &st) < 0)
		return -errno;
	if (S_ISDIR(st.st_mode))
		return -EISDIR;
	/* One byte more than the size, to see the end in the same buffer. */
	if (S_ISREG(st.st_mode) && st.st_size > 0 && (uintmax_t)st.st_size < SIZE_MAX / 2)
		cap = (size_t)st.st_size + 1;
	if (max < SIZE_MAX && cap > max + 1)
		cap = max + 1;
	buf = wb_big_alloc(cap);
	if (!buf)
		return -ENOMEM;
	for (;;) {
		if (len > max) {
			free(buf);
			return -EFBIG;
		}
		if (len == cap) {
			size_t ncap = cap > SIZE_MAX / 2 ? SIZE_MAX : cap * 2;
			char *nb = ncap > cap ? realloc(buf, ncap) : NULL;
			if (!nb) {
				free(buf);
				return -ENOMEM;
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
			return -e;
		}
		if (n == 0)
			break;
		len += (size_t)n;
	}
	*ret_buf = buf;
	*ret_len = len;
	return 0;
}

int wb_read_file(const char *path, size_t max, char **ret_buf, size_t *ret_len)
{
	int fd, r;

	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY);
	if (fd < 0)
		return -errno;
	r = wb_read_fd(fd, max, ret_buf, ret_len);
	close(fd);
	return r;
}
