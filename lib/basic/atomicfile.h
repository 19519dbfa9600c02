/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Output files that appear whole or not at all: what every command that
 * writes a file the user named uses (a --trace-out trace, an export, a
 * plot), so that a failure half-way, a full disk or a crash never leaves a
 * half-written file in the user's place, and an existing file is either
 * replaced whole or kept as it was.
 *
 * Where the path names a regular file or nothing, the bytes go to a new
 * temporary file in the same folder (".NAME.XXXXXX", created with mode
 * 0666 less the process's umask, or with the mode of the file it
 * replaces), and wb_atomic_file_commit() renames it over the path once it
 * is complete and on disk. A symbolic link is followed: its target is what
 * is replaced, the link stays a link. Where the path names a FIFO or a
 * character device (/dev/null, /dev/full, a terminal), or is "-" for
 * standard output, there is nothing to replace: the bytes go there
 * directly, and a failure can only be reported.
 *
 * Not thread-safe as an object, but nothing here touches process-wide
 * state (no umask() calls), so threads may each write their own.
 */

#include <stdio.h>

#include "error.h"

typedef struct wb_atomic_file wb_atomic_file;

/* wb_atomic_file_open() flags. */
enum {
	/* Never replace: a path that exists (a file, a link, anything) is
	 * refused with EEXIST, also when it appears while the file is being
	 * written. */
	WB_ATOMIC_NOREPLACE = 1u << 0,
};

/*
 * Begins writing path. Refused, as bad input and with nothing created: a
 * folder (EISDIR), a socket or a block device (EINVAL), an existing
 * regular file that may not be written (no write permission bit, or none
 * for this user: EACCES, "read-only: not replaced"), with
 * WB_ATOMIC_NOREPLACE a path that exists (EEXIST). Other errors (the
 * folder missing or not writable, ENOSPC) are what the system said.
 * NULL with errno set and *ret_err filled on failure.
 */
wb_atomic_file *wb_atomic_file_open(const char *path, unsigned flags, wb_error *ret_err);

/* The stream to write to (owned by f: never fclose it). */
FILE *wb_atomic_file_stream(wb_atomic_file *f);

/* Where the bytes go until the commit: the temporary file (another
 * program may write it by name, as gnuplot does), the FIFO or device,
 * or "/dev/stdout". Owned by f. */
const char *wb_atomic_file_path(const wb_atomic_file *f);

/* The path as the caller named it. Owned by f. */
const char *wb_atomic_file_target(const wb_atomic_file *f);

/*
 * Ends writing: flushes the stream, syncs the file, and renames the
 * temporary file over the path (for WB_ATOMIC_NOREPLACE without replacing
 * anything that appeared meanwhile). f is freed whatever happens. Returns
 * 0, or a negative errno with *ret_err filled (a write error such as
 * ENOSPC, EEXIST): the temporary file is then removed and the path is as
 * it was before.
 */
int wb_atomic_file_commit(wb_atomic_file *f, wb_error *ret_err);

/* Gives up: removes the temporary file and frees f. NULL is fine;
 * returns NULL. */
wb_atomic_file *wb_atomic_file_abort(wb_atomic_file *f);

/* fsync of a folder, so that a new name or a rename in it is on disk: 0
 * or -errno (0 on a filesystem that cannot sync a folder, EINVAL). */
int wb_sync_dir(const char *dir);

/* The same for the folder that holds path. */
int wb_sync_parent(const char *path);
