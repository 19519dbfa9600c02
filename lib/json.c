/* SPDX-License-Identifier: GPL-3.0-or-later */
#include "json.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "number.h"

static void write_string(FILE *f, const char *s, size_t n)
{
	static const char hex[] = "0123456789abcdef";

	fputc('"', f);
	for (size_t i = 0; i < n; i++) {
		unsigned char c = (unsigned char)s[i];
		switch (c) {
		case '"':
			fputs("\\\"", f);
			break;
		case '\\':
			fputs("\\\\", f);
			break;
		case '\n':
			fputs("\\n", f);
			break;
		case '\r':
			fputs("\\r", f);
			break;
		case '\t':
			fputs("\\t", f);
			break;
		default:
			if (c < 0x20 || c == 0x7f) {
				/* DEL too: a terminal is one of the readers. */
				fputs("\\u00", f);
				fputc(hex[c >> 4], f);
				fputc(hex[c & 15], f);
			} else {
				fputc(c, f);
			}
		}
	}
	fputc('"', f);
}

static void indent(FILE *f, unsigned flags, unsigned depth)
{
	if (!(flags & WB_JSON_PRETTY))
		return;
	fputc('\n', f);
	for (unsigned i = 0; i < depth; i++)
		fputc(' ', f);
}

static void write_value(FILE *f, const json_t *j, unsigned flags, unsigned depth)
{
	char num[WB_NUMBER_MAX];
	const char *sep = flags & WB_JSON_PRETTY ? ": " : ":";
	size_t i = 0;

	switch (json_typeof(j)) {
	case JSON_OBJECT: {
		const char *key;
		json_t *v;
		if (json_object_size(j) == 0) {
			fputs("{}", f);
			break;
		}
		fputc('{', f);
		/* jansson keeps the order keys were set in. */
		json_object_foreach ((json_t *)j, key, v) {
			if (i++)
				fputc(',', f);
			indent(f, flags, depth + 1);
			write_string(f, key, strlen(key));
			fputs(sep, f);
			write_value(f, v, flags, depth + 1);
		}
		indent(f, flags, depth);
		fputc('}', f);
		break;
	}
	case JSON_ARRAY: {
		json_t *v;
		if (json_array_size(j) == 0) {
			fputs("[]", f);
			break;
		}
		fputc('[', f);
		json_array_foreach (j, i, v) {
			if (i)
				fputc(',', f);
			indent(f, flags, depth + 1);
			write_value(f, v, flags, depth + 1);
		}
		indent(f, flags, depth);
		fputc(']', f);
		break;
	}
	case JSON_STRING:
		write_string(f, json_string_value(j), json_string_length(j));
		break;
	case JSON_INTEGER:
		fprintf(f, "%" JSON_INTEGER_FORMAT, json_integer_value(j));
		break;
	case JSON_REAL:
		if (wb_number_format(json_real_value(j), num, sizeof(num)) > 0)
			fputs(num, f);
		else
			fputs("null", f);
		break;
	case JSON_TRUE:
		fputs("true", f);
		break;
	case JSON_FALSE:
		fputs("false", f);
		break;
	case JSON_NULL:
	default:
		fputs("null", f);
		break;
	}
}

int wb_json_write(FILE *f, const json_t *j, unsigned flags)
{
	if (!j)
		return -EINVAL;
	write_value(f, j, flags, 0);
	if (flags & WB_JSON_PRETTY)
		fputc('\n', f);
	return ferror(f) ? -EIO : 0;
}

char *wb_json_encode(const json_t *j, unsigned flags, size_t *ret_len)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *f;
	int r;

	if (!j) {
		errno = EINVAL;
		return NULL;
	}
	f = open_memstream(&buf, &len);
	if (!f)
		return NULL;
	r = wb_json_write(f, j, flags);
	if (fclose(f) != 0 || r < 0) {
		free(buf);
		errno = r < 0 ? -r : ENOMEM;
		return NULL;
	}
	if (ret_len)
		*ret_len = len;
	return buf;
}

json_t *wb_json_real(double x)
{
	return isfinite(x) ? json_real(x) : json_null();
}

/* The length of the valid UTF-8 sequence at s (n bytes left), or 0. */
static size_t utf8_len(const unsigned char *s, size_t n)
{
	uint32_t cp;
	size_t len;

	if (s[0] < 0x80)
		return 1;
	if (s[0] >= 0xc2 && s[0] <= 0xdf)
		len = 2, cp = s[0] & 0x1fu;
	else if (s[0] >= 0xe0 && s[0] <= 0xef)
		len = 3, cp = s[0] & 0x0fu;
	else if (s[0] >= 0xf0 && s[0] <= 0xf4)
		len = 4, cp = s[0] & 0x07u;
	else
		return 0;
	if (n < len)
		return 0;
	for (size_t i = 1; i < len; i++) {
		if ((s[i] & 0xc0) != 0x80)
			return 0;
		cp = cp << 6 | (s[i] & 0x3fu);
	}
	/* overlong forms, surrogates, beyond U+10FFFF */
	if ((len == 3 && cp < 0x800) || (len == 4 && (cp < 0x10000 || cp > 0x10ffff)) ||
	    (cp >= 0xd800 && cp <= 0xdfff))
		return 0;
	return len;
}

json_t *wb_json_text(const char *s)
{
	const unsigned char *p = (const unsigned char *)s;
	size_t n, out = 0;
	char *clean;
	json_t *j;

	if (!s)
		return json_null();
	n = strlen(s);
	/* Three bytes of U+FFFD at most for each byte replaced. */
	clean = malloc(3 * n + 1);
	if (!clean)
		return NULL;
	for (size_t i = 0; i < n;) {
		size_t len = utf8_len(p + i, n - i);
		if (len == 0) {
			memcpy(clean + out, "\xef\xbf\xbd", 3);
			out += 3;
			i++;
			continue;
		}
		memcpy(clean + out, p + i, len);
		out += len;
		i += len;
	}
	clean[out] = 0;
	j = json_stringn(clean, out);
	free(clean);
	return j;
}

json_t *wb_json_id(long long id)
{
	return id != 0 ? json_integer((json_int_t)id) : json_null();
}
