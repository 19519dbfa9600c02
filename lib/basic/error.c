/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "error.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

enum wb_error_kind wb_error_kind_of(int code)
{
	switch (code) {
	case EBADMSG:
	case EINVAL:
	case ERANGE:
	case EDOM:
	case EPROTONOSUPPORT:
	case ENODATA:
	/* A path that names nothing usable: a run, a file or a folder the
	 * user named that is not there, or not of its kind. */
	case ENOENT:
	case ENOTDIR:
	case EISDIR:
	case ENAMETOOLONG:
	case ELOOP:
		return WB_ERROR_INPUT;
	default:
		return WB_ERROR_FAILURE;
	}
}

/* Copies s into dst (size bytes), "..." where it had to be cut. */
static void copy_cut(char *dst, size_t size, const char *s)
{
	size_t n = s ? strlen(s) : 0;

	if (n < size) {
		memcpy(dst, s ? s : "", n + 1);
		return;
	}
	memcpy(dst, s, size - 4);
	memcpy(dst + size - 4, "...", 4);
}

int wb_error_setv(wb_error *e, int code, const char *file, size_t line, const char *field,
                  const char *fmt, va_list ap)
{
	if (code <= 0)
		code = EIO;
	if (e) {
		e->kind = wb_error_kind_of(code);
		e->code = code;
		copy_cut(e->file, sizeof(e->file), file);
		e->line = line;
		copy_cut(e->field, sizeof(e->field), field);
		/* A field comes from the input (a column's name, a key): no
		 * control byte of it may reach a terminal or a log. */
		for (char *c = e->field; *c; c++)
			if ((unsigned char)*c < 0x20 || *c == 0x7f)
				*c = '?';
		int n = vsnprintf(e->message, sizeof(e->message), fmt, ap);
		if (n >= (int)sizeof(e->message))
			memcpy(e->message + sizeof(e->message) - 4, "...", 4);
	}
	errno = code;
	return -code;
}

int wb_error_set(wb_error *e, int code, const char *file, size_t line, const char *field,
                 const char *fmt, ...)
{
	va_list ap;
	int r;

	va_start(ap, fmt);
	r = wb_error_setv(e, code, file, line, field, fmt, ap);
	va_end(ap);
	return r;
}

int wb_error_invalid(wb_error *e, const char *field, const char *fmt, ...)
{
	va_list ap;
	int r;

	va_start(ap, fmt);
	r = wb_error_setv(e, EINVAL, NULL, 0, field, fmt, ap);
	va_end(ap);
	return r;
}

int wb_error_errno(wb_error *e, int code, const char *file)
{
	char buf[128];

	if (code <= 0)
		code = EIO;
	/* GNU strerror_r (the project builds with _GNU_SOURCE). */
	return wb_error_set(e, code, file, 0, NULL, "%s", strerror_r(code, buf, sizeof(buf)));
}

int wb_error_kind_set(wb_error *e, enum wb_error_kind kind)
{
	if (!e)
		return -EIO;
	e->kind = kind;
	return -e->code;
}

void wb_error_set_file(wb_error *e, const char *file)
{
	if (e)
		copy_cut(e->file, sizeof(e->file), file);
}

void wb_error_prefix(wb_error *e, const char *fmt, ...)
{
	char msg[WB_ERROR_MESSAGE_MAX], pre[WB_ERROR_MESSAGE_MAX];
	va_list ap;

	if (!e)
		return;
	va_start(ap, fmt);
	vsnprintf(pre, sizeof(pre), fmt, ap);
	va_end(ap);
	memcpy(msg, e->message, sizeof(msg));
	if (snprintf(e->message, sizeof(e->message), "%s: %s", pre, msg) >= (int)sizeof(e->message))
		memcpy(e->message + sizeof(e->message) - 4, "...", 4);
}

bool wb_error_is_input(const wb_error *e)
{
	return e && e->kind == WB_ERROR_INPUT;
}

int wb_error_format(const wb_error *e, char *buf, size_t size)
{
	char line[32] = "";

	if (!e || e->kind == WB_ERROR_NONE)
		return snprintf(buf, size, "unknown error");
	if (e->line > 0)
		snprintf(line, sizeof(line), e->file[0] ? ":%zu" : "line %zu", e->line);
	return snprintf(buf, size, "%s%s%s%s%s%s", e->file, line, e->file[0] || line[0] ? ": " : "",
	                e->field, e->field[0] ? ": " : "", e->message);
}

void wb_error_print(FILE *f, const char *program, const wb_error *e)
{
	char buf[WB_ERROR_FILE_MAX + WB_ERROR_FIELD_MAX + WB_ERROR_MESSAGE_MAX + 64];

	wb_error_format(e, buf, sizeof(buf));
	fprintf(f, "%s: ", program);
	for (const unsigned char *p = (const unsigned char *)buf; *p; p++) {
		/* A control byte (ESC above all) would act on the terminal. */
		if (*p < 0x20 || *p == 0x7f)
			fprintf(f, "\\x%02x", *p);
		else
			fputc(*p, f);
	}
	fputc('\n', f);
}
