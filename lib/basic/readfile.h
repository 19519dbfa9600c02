/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A whole file in memory: what every reader of outside files here starts
 * with (CSV repetitions, calibration files, rig files, trace files).
 */

#include <stddef.h>

/*
 * Reads fd to its end into a buffer the caller frees. A regular file's size
 * sizes the buffer at once; a pipe grows it. Returns 0, -EISDIR for a
 * folder, -EFBIG when there are more than max bytes, -ENOMEM, or what
 * read() said; *ret_buf and *ret_len are untouched on failure.
 */
int wb_read_fd(int fd, size_t max, char **ret_buf, size_t *ret_len);

/* The same for the file at path. */
int wb_read_file(const char *path, size_t max, char **ret_buf, size_t *ret_len);

/*
 * Memory for a whole trace; free() releases it. Fresh memory is paid for
 * page by page, and on a virtual machine that dominated reading a trace
 * (measured here: 65 ms to first touch 24 MB in 4 KiB pages, 14 ms in
 * transparent huge pages), so buffers of megabytes are aligned for huge
 * pages and ask for them.
 */
void *wb_big_alloc(size_t size);
