/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * SHA-256 as FIPS 180-4 defines it (section 6.2), written from the
 * standard: incremental (new, update, final), one-shot, over a whole file,
 * and the lowercase hexadecimal form the database stores.
 *
 * The digest of a trace file is how the database names what it analysed,
 * so these functions are about identity, not secrecy: nothing here tries
 * to be constant-time or to wipe memory.
 */

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define WB_SHA256_DIGEST_SIZE 32
/* 64 hexadecimal digits and a NUL. */
#define WB_SHA256_HEX_SIZE 65

typedef struct wb_sha256 wb_sha256;

/* A context ready for wb_sha256_update(); NULL (errno ENOMEM) when out of
 * memory. */
wb_sha256 *wb_sha256_new(void);

wb_sha256 *wb_sha256_free(wb_sha256 *h);

/* Back to the state wb_sha256_new() gives: forgets everything fed so far. */
void wb_sha256_reset(wb_sha256 *h);

/*
 * Feeds len bytes at data (data may be NULL when len is 0). Any split of a
 * message into updates gives the digest of the whole. Messages of 2^61
 * bytes or more (the standard's limit of 2^64 bits) are beyond what any
 * file here can hold; their digest is not defined.
 */
void wb_sha256_update(wb_sha256 *h, const void *data, size_t len);

/* Pads the message, writes its 32-byte digest to ret_digest and resets h,
 * so the context can hash the next message. */
void wb_sha256_final(wb_sha256 *h, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE]);

/* One-shot: the digest of len bytes at data, without allocating. */
void wb_sha256_digest(const void *data, size_t len, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE]);

/*
 * The digest of the whole file at path, read in 64 KiB chunks (so a file
 * of any size needs no more memory). Returns 0, or a negative errno:
 * -ENOENT, -EACCES, -EISDIR, -EIO ... ; ret_digest is untouched on failure.
 */
int wb_sha256_file(const char *path, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE]);

/* The same over what remains of an open descriptor, from its current
 * position to its end; fd stays open and belongs to the caller. */
int wb_sha256_fd(int fd, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE]);

/* Writes the digest as 64 lowercase hexadecimal digits and a NUL. */
void wb_sha256_to_hex(const uint8_t digest[WB_SHA256_DIGEST_SIZE],
                      char ret_hex[WB_SHA256_HEX_SIZE]);

/*
 * Reads 64 hexadecimal digits (either case, nothing else, no NUL needed
 * after them when len is 64) back into a digest. Returns 0, or -EINVAL
 * when len is not 64 or a character is not a hexadecimal digit;
 * ret_digest is untouched on failure.
 */
int wb_sha256_from_hex(const char *hex, size_t len, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE]);

/*
 * On processors with the SHA extensions the compression uses them; this
 * forces the portable code instead (or lets the processor decide again
 * with false), so that tests can compare the two. Not for other uses.
 */
void wb_sha256_force_portable(bool portable);
