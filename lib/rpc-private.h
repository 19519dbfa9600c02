/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * Shared by lib/rpc.c (the envelope) and lib/rpc-messages.c (the methods'
 * params, results and notifications); not part of the API.
 */

#include <jansson.h>
#include <stddef.h>

#include "error.h"

/* Room rpc_describe() needs. */
#define RPC_DESCRIBE_MAX 64

/* What v is, for a message: "a string (\"20\")", "the integer 7", "the
 * real number 1.0", "true", "null", "an array", "an object", "nothing". */
const char *rpc_describe(const json_t *v, char buf[RPC_DESCRIBE_MAX]);

/* wb_error_set() with EPROTO, EINVAL, EBADMSG ... about field, always bad
 * input (the peer's), and no file. */
int rpc_fail(wb_error *e, int code, const char *field, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

/* A member's name as an error's field: the key, or "\"\"" for the empty
 * one (a field of "" would name nothing). */
const char *rpc_key_field(const char *key);

/* Whether the string value s holds a NUL (a \u0000 the parser let in). */
int rpc_string_has_nul(const json_t *s);
