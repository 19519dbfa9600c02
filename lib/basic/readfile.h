/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * A whole file in memory: what every reader of outside files here starts
 * with (CSV repetitions, calibration files, rig files, trace files).
 *
 * Outside files are refused before they can block or exhaust memory: a
 * path that is not a regular file (a FIFO, a device such as /dev/zero, a
 * socket, a folder) is refused without waiting for a writer, and a file
 * larger than the caller's bound is refused from its size before a byte is
 * read. A pipe the caller chose to read (standard input) is read up to the
 * bound.
 */

#include <stddef.h>

#include "error.h"

/*
 * Reads fd to its end into a buffer the caller frees. A regular file's size
 * sizes the buffer at once; a pipe grows it. name is how errors name the
 * input. Returns 0, or a negative errno with *ret_err filled: -EFBIG (bad
 * input) when there are more than max bytes, -EISDIR for a folder,
 * -ENOMEM, or what read() said; *ret_buf and *ret_len are untouched on
 * failure. Any kind of descriptor is read (the caller opened it).
 */
int wb_read_fd(int fd, const char *name, size_t max, char **ret_buf, size_t *ret_len,
               wb_error *ret_err);

/*
 * The same for the regular file at path (a symbolic link to one is fine).
 * Anything else is refused as bad input with -EINVAL ("not a regular file:
 * a FIFO"), a folder with -EISDIR; a missing file is -ENOENT.
 */
int wb_read_file(const char *path, size_t max, char **ret_buf, size_t *ret_len, wb_error *ret_err);

/*
 * Opens path for reading as wb_read_file() would (O_CLOEXEC, never
 * blocking on a FIFO, refusing what is not a regular file) and returns the
 * descriptor, or a negative errno with *ret_err filled.
 */
int wb_open_regular(const char *path, wb_error *ret_err);

/*
 * Memory for a whole trace; free() releases it. Fresh memory is paid for
 * page by page, and on a virtual machine that dominated reading a trace
 * (measured here: 65 ms to first touch 24 MB in 4 KiB pages, 14 ms in
 * transparent huge pages), so buffers of megabytes are aligned for huge
 * pages and ask for them.
 */
void *wb_big_alloc(size_t size);
