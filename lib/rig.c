/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The rig configuration file: see rig.h for the syntax and the keys.
 *
 * inih splits the lines; it is driven through ini_parse_stream() with a
 * reader of our own because the handler inih calls gets no line number in
 * Debian's build (INI_HANDLER_LINENO is a compile-time option of the
 * library, off there, and cannot be changed from outside). The reader
 * hands inih one line at a time and so always knows which line the handler
 * is looking at. It also does what inih does not: it sees the section
 * headers (inih tells the handler nothing about a section without keys,
 * so an unknown one would pass in silence), refuses NUL bytes and lines
 * too long for inih's buffer (which would otherwise be cut and the rest
 * read as another line), and strips leading white space, so that inih
 * never takes an indented line for the continuation of the previous value.
 *
 * One table describes every key: its section, name, type, range, unit and
 * where it goes in struct wb_rig. Keys are parsed as they come; the checks
 * between keys (distinct channels, cutoff_hz against the sample rate, ...)
 * run after the whole file, at the line of the later of the keys involved.
 */
#include <errno.h>
#include <fcntl.h>
#include <ini.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "number.h"
#include "readfile.h"
#include "rig.h"

#define FILE_MAX ((size_t)1 << 20)
#define QUOTE_MAX 40 /* bytes of a value shown in a message */
#define QUOTE_BUF (QUOTE_MAX * 4 + 8)
#define RATE_MAX_HZ 1e6

enum type {
	T_DOUBLE,
	T_UINT,
	T_SIGN,
	T_STRING, /* non-empty */
	T_PATH,   /* may be empty: none */
	T_SOURCE,
	T_AXIS,
	T_AREF,
	T_DRIVE,
	T_GAUGES,
};

struct key {
	const char *section;
	const char *name;
	enum type type;
	size_t offset;
	/* T_DOUBLE: lo < or <= value < or <= hi; T_UINT: lo <= value <= hi */
	double lo, hi;
	bool lo_open, hi_open;
	const char *unit;
};

#define OFF(f) offsetof(wb_rig, f)
/* clang-format takes the # of a macro's continued line for a directive. */
/* clang-format off */
#define DBL(sec, k, lo, lo_open, hi, hi_open, unit) \
	{ #sec, #k, T_DOUBLE, OFF(sec.k), lo, hi, lo_open, hi_open, unit }
#define UNS(sec, k, lo, hi) { #sec, #k, T_UINT, OFF(sec.k), lo, hi, false, false, "" }
#define OTHER(sec, k, type) { #sec, #k, type, OFF(sec.k), 0, 0, false, false, "" }
/* clang-format on */
#define OPEN true
#define CLOSED false

static const struct key keys[] = {
	OTHER(daq, source, T_SOURCE),
	OTHER(daq, device, T_STRING),
	UNS(daq, subdevice, 0, 255),
	DBL(daq, rate_hz, 0, OPEN, RATE_MAX_HZ, CLOSED, "Hz"),
	UNS(daq, oversample, 1, 64),
	DBL(daq, range_v, 0, OPEN, 100, CLOSED, "V"),
	OTHER(daq, aref, T_AREF),

	OTHER(channels, gauges, T_GAUGES),
	UNS(channels, motor_voltage, 0, 255),
	UNS(channels, shunt, 0, 255),
	UNS(channels, trigger, 0, 255),

	OTHER(sensor, calibration, T_PATH),
	UNS(sensor, calibration_index, 0, 63),
	OTHER(sensor, lift_axis, T_AXIS),
	OTHER(sensor, lift_sign, T_SIGN),
	DBL(sensor, tool_dx_mm, -1000, CLOSED, 1000, CLOSED, "mm"),
	DBL(sensor, tool_dy_mm, -1000, CLOSED, 1000, CLOSED, "mm"),
	DBL(sensor, tool_dz_mm, -1000, CLOSED, 1000, CLOSED, "mm"),
	DBL(sensor, tool_rx_deg, -360, CLOSED, 360, CLOSED, "deg"),
	DBL(sensor, tool_ry_deg, -360, CLOSED, 360, CLOSED, "deg"),
	DBL(sensor, tool_rz_deg, -360, CLOSED, 360, CLOSED, "deg"),

	DBL(power, shunt_ohm, 0, OPEN, 1e6, CLOSED, "ohm"),
	DBL(power, shunt_gain, 0, OPEN, 1e6, CLOSED, ""),

	DBL(trigger, threshold_v, -100, CLOSED, 100, CLOSED, "V"),
	DBL(trigger, hysteresis_v, 0, CLOSED, 100, CLOSED, "V"),
	DBL(trigger, min_pulse_s, 0, CLOSED, 10, CLOSED, "s"),

	DBL(run, tare_s, 0, OPEN, 60, CLOSED, "s"),
	DBL(run, settle_s, 0, CLOSED, 600, CLOSED, "s"),
	DBL(run, measure_s, 0, OPEN, 3600, CLOSED, "s"),
	UNS(run, repetitions, 1, 1000),
	DBL(run, freq_tolerance_pct, 0, OPEN, 50, CLOSED, "%"),

	UNS(filter, order, 1, 16),
	DBL(filter, atten_db, 0, OPEN, 200, CLOSED, "dB"),
	DBL(filter, cutoff_mult, 0, OPEN, 1000, CLOSED, ""),
	DBL(filter, cutoff_hz, 0, OPEN, RATE_MAX_HZ, CLOSED, "Hz"),

	OTHER(motor, drive, T_DRIVE),
	UNS(motor, drive_subdevice, 0, 255),
	UNS(motor, drive_channel, 0, 255),
	DBL(motor, volts_per_hz, 0, OPEN, 100, CLOSED, "V/Hz"),
	DBL(motor, max_v, 0, OPEN, 100, CLOSED, "V"),
};

#define N_KEYS (sizeof(keys) / sizeof(keys[0]))

static const char *const sections[] = {
	"daq", "channels", "sensor", "power", "trigger", "run", "filter", "motor",
};

#define N_SECTIONS (sizeof(sections) / sizeof(sections[0]))

/* The object behind a wb_rig: the public values first, so that a
 * wb_rig * is a struct rig *. */
struct rig {
	wb_rig pub;
	size_t line[N_KEYS]; /* the line that set each key, 0: default */
};

/* Key index by section and name; -1 when unknown. */
static int find_key(const char *section, const char *name)
{
	for (size_t i = 0; i < N_KEYS; i++)
		if (strcmp(keys[i].section, section) == 0 && strcmp(keys[i].name, name) == 0)
			return (int)i;
	return -1;
}

static int find_section(const char *name, size_t len)
{
	for (size_t i = 0; i < N_SECTIONS; i++)
		if (strlen(sections[i]) == len && memcmp(sections[i], name, len) == 0)
			return (int)i;
	return -1;
}

/* Which key, by its "section.name"; -1 when unknown. */
static int find_dotted(const char *key)
{
	const char *dot = key ? strchr(key, '.') : NULL;
	if (!dot)
		return -1;
	for (size_t i = 0; i < N_KEYS; i++) {
		size_t sl = strlen(keys[i].section);
		if ((size_t)(dot - key) == sl && memcmp(key, keys[i].section, sl) == 0 &&
		    strcmp(dot + 1, keys[i].name) == 0)
			return (int)i;
	}
	return -1;
}

/* s (len bytes) as "\"...\"" for a message: at most QUOTE_MAX bytes of
 * it, control bytes, quotes and backslashes escaped. */
static const char *quote(const char *s, size_t len, char buf[QUOTE_BUF])
{
	size_t o = 0;
	buf[o++] = '"';
	for (size_t i = 0; i < len && i < QUOTE_MAX; i++) {
		unsigned char c = (unsigned char)s[i];
		if (c < 0x20 || c == 0x7f) {
			o += (size_t)snprintf(buf + o, QUOTE_BUF - o, "\\x%02x", c);
		} else if (c == '"' || c == '\\') {
			buf[o++] = '\\';
			buf[o++] = (char)c;
		} else {
			buf[o++] = (char)c;
		}
	}
	if (len > QUOTE_MAX) {
		memcpy(buf + o, "...", 3);
		o += 3;
	}
	buf[o++] = '"';
	buf[o] = '\0';
	return buf;
}

static const char *quote_str(const char *s, char buf[QUOTE_BUF])
{
	return quote(s, strlen(s), buf);
}

/* ---- the parse ------------------------------------------------------ */

struct parser {
	struct rig *rig;
	const char *p, *end; /* what the reader has not yet given inih */
	size_t line;         /* line number of the line inih is at */
	size_t section_line[N_SECTIONS];
	const char *name; /* the file, as errors name it */
	wb_error *err;    /* the first error, when failed */
	bool failed;
	bool across;   /* in check_all(): keep the earliest line */
	int sys_error; /* ENOMEM from the handler */
};

/* Records the first error only: lines come in order, so it is the
 * earliest; the checks across keys come in no order of lines, so there the
 * earliest line wins. key: "section.name" or NULL. */
static void parse_error(struct parser *ps, size_t line, const char *key, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

static void parse_error(struct parser *ps, size_t line, const char *key, const char *fmt, ...)
{
	va_list ap;
	if (ps->failed && !(ps->across && line < ps->err->line))
		return;
	ps->failed = true;
	va_start(ap, fmt);
	wb_error_setv(ps->err, EBADMSG, ps->name, line, key, fmt, ap);
	va_end(ap);
}

static void key_error(struct parser *ps, size_t line, int k, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

static void key_error(struct parser *ps, size_t line, int k, const char *fmt, ...)
{
	char key[WB_ERROR_FIELD_MAX];
	char msg[WB_ERROR_MESSAGE_MAX];
	va_list ap;

	if (ps->failed && !(ps->across && line < ps->err->line))
		return;
	snprintf(key, sizeof(key), "%s.%s", keys[k].section, keys[k].name);
	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	parse_error(ps, line, key, "%s", msg);
}

/* A bound as text: 0.1, 2000, 1000000. */
static void fmt_num(double x, char *buf, size_t size)
{
	snprintf(buf, size, "%.15g", x);
}

/*
 * The allowed range of double key k in words: which = 0 both bounds,
 * 1 the lower, 2 the upper. "above 0 s", "above 0 and at most 60 s",
 * "from -1000 to 1000 mm".
 */
static void range_text(const struct key *k, int which, char *buf, size_t size)
{
	char lo[32], hi[32];
	const char *sp = *k->unit ? " " : "";

	fmt_num(k->lo, lo, sizeof(lo));
	fmt_num(k->hi, hi, sizeof(hi));
	if (which == 1)
		snprintf(buf, size, "%s %s%s%s", k->lo_open ? "above" : "at least", lo, sp,
		         k->unit);
	else if (which == 2)
		snprintf(buf, size, "%s %s%s%s", k->hi_open ? "below" : "at most", hi, sp, k->unit);
	else if (!k->lo_open && !k->hi_open)
		snprintf(buf, size, "from %s to %s%s%s", lo, hi, sp, k->unit);
	else
		snprintf(buf, size, "%s %s and %s %s%s%s", k->lo_open ? "above" : "at least", lo,
		         k->hi_open ? "below" : "at most", hi, sp, k->unit);
}

static bool parse_double(struct parser *ps, int ki, const char *value, double *ret)
{
	const struct key *k = &keys[ki];
	char range[96], q[QUOTE_BUF];
	double v;

	switch (wb_number_parse(value, strlen(value), &v)) {
	case 0:
		break;
	case -EDOM:
		range_text(k, 0, range, sizeof(range));
		key_error(ps, ps->line, ki, "expected a finite number %s, got %s", range,
		          quote_str(value, q));
		return false;
	case -ERANGE:
		range_text(k, 0, range, sizeof(range));
		key_error(ps, ps->line, ki, "expected a number %s, got %s (too large for a double)",
		          range, quote_str(value, q));
		return false;
	default:
		range_text(k, 0, range, sizeof(range));
		key_error(ps, ps->line, ki, "expected a number %s, got %s", range,
		          quote_str(value, q));
		return false;
	}
	if (k->lo_open ? !(v > k->lo) : !(v >= k->lo)) {
		range_text(k, 1, range, sizeof(range));
		key_error(ps, ps->line, ki, "expected a number %s, got %s", range,
		          quote_str(value, q));
		return false;
	}
	if (k->hi_open ? !(v < k->hi) : !(v <= k->hi)) {
		range_text(k, 2, range, sizeof(range));
		key_error(ps, ps->line, ki, "expected a number %s, got %s", range,
		          quote_str(value, q));
		return false;
	}
	*ret = v;
	return true;
}

/* Digits only, [s, s + len); false when empty, not digits or above max. */
static bool whole_number(const char *s, size_t len, unsigned max, unsigned *ret)
{
	unsigned long v = 0;
	if (len == 0)
		return false;
	for (size_t i = 0; i < len; i++) {
		if (s[i] < '0' || s[i] > '9')
			return false;
		v = v * 10 + (unsigned long)(s[i] - '0');
		if (v > max)
			return false;
	}
	*ret = (unsigned)v;
	return true;
}

static bool parse_uint(struct parser *ps, int ki, const char *value, unsigned *ret)
{
	const struct key *k = &keys[ki];
	char q[QUOTE_BUF];
	unsigned v;

	if (!whole_number(value, strlen(value), (unsigned)k->hi, &v) || v < (unsigned)k->lo) {
		key_error(ps, ps->line, ki, "expected a whole number from %u to %u, got %s",
		          (unsigned)k->lo, (unsigned)k->hi, quote_str(value, q));
		return false;
	}
	*ret = v;
	return true;
}

static bool parse_gauges(struct parser *ps, int ki, const char *value, unsigned ret[WB_RIG_GAUGES])
{
	unsigned ch[WB_RIG_GAUGES];
	const char *p = value;
	size_t n = 0, wired = 0;
	char q[QUOTE_BUF];

	for (;;) {
		const char *comma = strchr(p, ',');
		const char *e = comma ? comma : p + strlen(p);
		const char *s = p;
		while (s < e && (*s == ' ' || *s == '\t'))
			s++;
		while (e > s && (e[-1] == ' ' || e[-1] == '\t'))
			e--;
		if (n == WB_RIG_GAUGES)
			goto bad;
		if (e - s == 4 && memcmp(s, "none", 4) == 0)
			ch[n] = WB_RIG_CHANNEL_NONE;
		else if (whole_number(s, (size_t)(e - s), 255, &ch[n]))
			wired++;
		else
			goto bad;
		n++;
		if (!comma)
			break;
		p = comma + 1;
	}
	if (n != WB_RIG_GAUGES)
		goto bad;
	if (wired == 0) {
		key_error(ps, ps->line, ki, "no gauge is wired: at least one must be a channel");
		return false;
	}
	for (size_t i = 0; i < n; i++)
		for (size_t j = 0; j < i; j++)
			if (ch[i] == ch[j] && ch[i] != WB_RIG_CHANNEL_NONE) {
				key_error(ps, ps->line, ki,
				          "channel %u is listed twice (SG%zu and SG%zu)", ch[i], j,
				          i);
				return false;
			}
	memcpy(ret, ch, sizeof(ch));
	return true;
bad:
	key_error(ps, ps->line, ki,
	          "expected six channel numbers from 0 to 255 separated by commas "
	          "(SG0 to SG5; none for a gauge not wired), got %s",
	          quote_str(value, q));
	return false;
}

static const char *const source_names[] = { "", "comedi", "sim", "replay" };
static const char *const axis_names[] = { "Fx", "Fy", "Fz", "Tx", "Ty", "Tz" };
static const char *const aref_names[] = { "diff", "ground", "common", "other" };
static const char *const drive_names[] = { "comedi", "none" };

#define N_OF(a) (sizeof(a) / sizeof((a)[0]))

/* Which of names[first .. n) value is; -1, with the error "expected a, b
 * or c", when none. */
static int parse_choice(struct parser *ps, int ki, const char *value, const char *const *names,
                        size_t first, size_t n)
{
	char list[WB_ERROR_MESSAGE_MAX / 2], q[QUOTE_BUF];
	size_t o = 0;

	for (size_t i = first; i < n; i++)
		if (strcmp(value, names[i]) == 0)
			return (int)i;
	for (size_t i = first; i < n && o < sizeof(list); i++)
		o += (size_t)snprintf(list + o, sizeof(list) - o, "%s%s",
		                      i == first   ? ""
		                      : i + 1 == n ? " or "
		                                   : ", ",
		                      names[i]);
	key_error(ps, ps->line, ki, "expected %s, got %s", list, quote_str(value, q));
	return -1;
}

static bool set_string(struct parser *ps, char **slot, const char *value)
{
	char *s = strdup(value);
	if (!s) {
		ps->sys_error = ENOMEM;
		return false;
	}
	free(*slot);
	*slot = s;
	return true;
}

static bool parse_value(struct parser *ps, int ki, const char *value)
{
	const struct key *k = &keys[ki];
	void *slot = (char *)&ps->rig->pub + k->offset;
	char q[QUOTE_BUF];
	int c;

	switch (k->type) {
	case T_DOUBLE:
		return parse_double(ps, ki, value, slot);
	case T_UINT:
		return parse_uint(ps, ki, value, slot);
	case T_GAUGES:
		return parse_gauges(ps, ki, value, slot);
	case T_SIGN:
		if (strcmp(value, "1") == 0 || strcmp(value, "+1") == 0) {
			*(int *)slot = 1;
			return true;
		}
		if (strcmp(value, "-1") == 0) {
			*(int *)slot = -1;
			return true;
		}
		key_error(ps, ps->line, ki, "expected 1 or -1, got %s", quote_str(value, q));
		return false;
	case T_SOURCE:
		c = parse_choice(ps, ki, value, source_names, WB_RIG_SOURCE_COMEDI,
		                 N_OF(source_names));
		if (c >= 0)
			*(enum wb_rig_source *)slot = (enum wb_rig_source)c;
		return c >= 0;
	case T_AXIS:
		c = parse_choice(ps, ki, value, axis_names, 0, N_OF(axis_names));
		if (c >= 0)
			*(enum wb_rig_axis *)slot = (enum wb_rig_axis)c;
		return c >= 0;
	case T_AREF:
		c = parse_choice(ps, ki, value, aref_names, 0, N_OF(aref_names));
		if (c >= 0)
			*(enum wb_rig_aref *)slot = (enum wb_rig_aref)c;
		return c >= 0;
	case T_DRIVE:
		c = parse_choice(ps, ki, value, drive_names, 0, N_OF(drive_names));
		if (c >= 0)
			*(enum wb_rig_drive *)slot = (enum wb_rig_drive)c;
		return c >= 0;
	case T_STRING:
		if (!*value) {
			key_error(ps, ps->line, ki, "expected a device path, got \"\"");
			return false;
		}
		return set_string(ps, slot, value);
	case T_PATH:
		if (!*value) {
			free(*(char **)slot);
			*(char **)slot = NULL;
			return true;
		}
		return set_string(ps, slot, value);
	}
	return false;
}

/* inih's handler: one "key = value" of the line the reader last gave. */
static int handler(void *user, const char *section, const char *name, const char *value)
{
	struct parser *ps = user;
	char key[WB_ERROR_FIELD_MAX], q[QUOTE_BUF];

	if (ps->failed || ps->sys_error)
		return 1; /* the first error is kept; read on quietly */
	if (!value)
		value = "";
	if (!*section) {
		parse_error(ps, ps->line, name,
		            "key outside any section (put it under its [section])");
		return 0;
	}
	int ki = find_key(section, name);
	if (ki < 0) {
		snprintf(key, sizeof(key), "%s.%s", section, name);
		if (!*name) {
			parse_error(ps, ps->line, NULL, "expected a key before '='");
			return 0;
		}
		if (find_section(section, strlen(section)) < 0) {
			/* the reader has reported the header already */
			parse_error(ps, ps->line, key, "unknown section [%s]", section);
			return 0;
		}
		char list[WB_ERROR_MESSAGE_MAX] = "";
		size_t o = 0;
		for (size_t i = 0; i < N_KEYS && o < sizeof(list); i++)
			if (strcmp(keys[i].section, section) == 0)
				o += (size_t)snprintf(list + o, sizeof(list) - o, "%s%s",
				                      o ? ", " : "", keys[i].name);
		parse_error(ps, ps->line, key, "unknown key %s; [%s] has %s", quote_str(name, q),
		            section, list);
		return 0;
	}
	if (ps->rig->line[ki]) {
		key_error(ps, ps->line, ki, "given twice (first on line %zu)", ps->rig->line[ki]);
		return 0;
	}
	ps->rig->line[ki] = ps->line;
	return parse_value(ps, ki, value) ? 1 : 0;
}

/* A "[section]" line, len bytes at s (s[0] == '['). */
static void section_header(struct parser *ps, const char *s, size_t len)
{
	const char *close = memchr(s, ']', len);
	char q[QUOTE_BUF];

	if (!close) {
		parse_error(ps, ps->line, NULL, "section header %s without a closing ]",
		            quote(s, len, q));
		return;
	}
	const char *rest = close + 1, *end = s + len;
	while (rest < end && (*rest == ' ' || *rest == '\t' || *rest == '\r'))
		rest++;
	if (rest < end && *rest != ';' && *rest != '#') {
		parse_error(ps, ps->line, NULL, "unexpected text %s after the section header",
		            quote(rest, (size_t)(end - rest), q));
		return;
	}
	size_t nlen = (size_t)(close - (s + 1));
	int si = find_section(s + 1, nlen);
	if (si < 0) {
		parse_error(ps, ps->line, NULL,
		            "unknown section [%.*s]; the sections are [daq], [channels], "
		            "[sensor], [power], [trigger], [run], [filter], [motor]",
		            (int)(nlen > QUOTE_MAX ? QUOTE_MAX : nlen), s + 1);
		return;
	}
	if (ps->section_line[si]) {
		parse_error(ps, ps->line, NULL, "section [%s] given twice (first on line %zu)",
		            sections[si], ps->section_line[si]);
		return;
	}
	ps->section_line[si] = ps->line;
}

/* inih's fgets: the next line, with its leading white space (and a byte
 * order mark on line 1) removed. */
static char *reader(char *str, int num, void *stream)
{
	struct parser *ps = stream;

	if (ps->p >= ps->end || num < 2)
		return NULL;
	const char *start = ps->p;
	const char *nl = memchr(start, '\n', (size_t)(ps->end - start));
	const char *stop = nl ? nl + 1 : ps->end;
	ps->p = stop;
	ps->line++;

	size_t raw = (size_t)(stop - start) - (nl ? 1 : 0);
	if (raw && start[raw - 1] == '\r')
		raw--;
	const char *s = start;
	if (ps->line == 1 && stop - s >= 3 && memcmp(s, "\xef\xbb\xbf", 3) == 0)
		s += 3;
	while (s < stop && (*s == ' ' || *s == '\t'))
		s++;
	size_t n = (size_t)(stop - s);

	if (memchr(start, '\0', (size_t)(stop - start))) {
		parse_error(ps, ps->line, NULL, "NUL byte in the line");
		n = 0;
	} else if (raw > WB_RIG_LINE_MAX || n + 1 > (size_t)num) {
		parse_error(ps, ps->line, NULL, "line longer than %d characters", WB_RIG_LINE_MAX);
		n = 0;
	}
	if (n == 0) {
		/* an empty line in its place keeps inih's count of lines */
		str[0] = '\n';
		str[1] = '\0';
		return str;
	}
	memcpy(str, s, n);
	str[n] = '\0';
	if (*s == '[') {
		size_t len = n - (nl ? 1 : 0);
		if (len && s[len - 1] == '\r')
			len--;
		section_header(ps, s, len);
	}
	return str;
}

/* Line number line (1-based) of text, as a quoted string for a message. */
static const char *quote_line(const wb_rig *r, size_t line, char q[QUOTE_BUF])
{
	const char *p = r->text, *end = r->text + r->text_len;
	for (size_t l = 1; l < line && p < end; l++) {
		const char *nl = memchr(p, '\n', (size_t)(end - p));
		p = nl ? nl + 1 : end;
	}
	const char *nl = memchr(p, '\n', (size_t)(end - p));
	const char *e = nl ? nl : end;
	while (p < e && (*p == ' ' || *p == '\t'))
		p++;
	if (e > p && e[-1] == '\r')
		e--;
	return quote(p, (size_t)(e - p), q);
}

/* ---- checks across keys ---------------------------------------------- */

/* Reports at the later of keys a and b (the one the reader would change):
 * the message is about both. */
static void cross_error(struct parser *ps, int a, int b, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

static void cross_error(struct parser *ps, int a, int b, const char *fmt, ...)
{
	const size_t *line = ps->rig->line;
	int k = line[a] >= line[b] ? a : b;
	char msg[WB_ERROR_MESSAGE_MAX];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	key_error(ps, line[k], k, "%s", msg);
}

static int key_index(const char *section, const char *name)
{
	int k = find_key(section, name);
	/* every caller names a key of the table */
	return k < 0 ? 0 : k;
}

static void where(const struct rig *rig, int k, char *buf, size_t size)
{
	if (rig->line[k])
		snprintf(buf, size, "line %zu", rig->line[k]);
	else
		snprintf(buf, size, "its default");
}

static void check_channels(struct parser *ps)
{
	const struct rig *rig = ps->rig;
	const wb_rig *r = &rig->pub;
	struct slot {
		unsigned ch;
		int key;
		int gauge; /* SG index, or -1 */
	} s[WB_RIG_GAUGES + 3];
	size_t n = 0;
	int kg = key_index("channels", "gauges");

	for (int i = 0; i < WB_RIG_GAUGES; i++)
		if (r->channels.gauges[i] != WB_RIG_CHANNEL_NONE)
			s[n++] = (struct slot){ r->channels.gauges[i], kg, i };
	s[n++] = (struct slot){ r->channels.motor_voltage, key_index("channels", "motor_voltage"),
		                -1 };
	s[n++] = (struct slot){ r->channels.shunt, key_index("channels", "shunt"), -1 };
	s[n++] = (struct slot){ r->channels.trigger, key_index("channels", "trigger"), -1 };

	/* The clash first met reading the file: the smallest later line. */
	size_t best_line = SIZE_MAX;
	size_t bi = 0, bj = 0;
	for (size_t i = 0; i < n; i++)
		for (size_t j = i + 1; j < n; j++) {
			if (s[i].ch != s[j].ch || s[i].key == s[j].key)
				continue;
			size_t li = rig->line[s[i].key], lj = rig->line[s[j].key];
			size_t later = li > lj ? li : lj;
			if (later < best_line) {
				best_line = later;
				bi = i;
				bj = j;
			}
		}
	if (best_line == SIZE_MAX)
		return;
	/* report at the later one, naming the other */
	if (rig->line[s[bi].key] > rig->line[s[bj].key]) {
		size_t t = bi;
		bi = bj;
		bj = t;
	}
	const struct slot *here = &s[bj], *other = &s[bi];
	char w[32], what[48], whom[48];
	where(rig, other->key, w, sizeof(w));
	if (here->gauge >= 0)
		snprintf(what, sizeof(what), "channel %u (SG%d)", here->ch, here->gauge);
	else
		snprintf(what, sizeof(what), "channel %u", here->ch);
	if (other->gauge >= 0)
		snprintf(whom, sizeof(whom), "SG%d of channels.gauges", other->gauge);
	else
		snprintf(whom, sizeof(whom), "channels.%s", keys[other->key].name);
	key_error(ps, best_line, here->key, "%s is also %s (%s); the nine channels must differ",
	          what, whom, w);
}

static void check_all(struct parser *ps)
{
	struct rig *rig = ps->rig;
	wb_rig *r = &rig->pub;
	char w[32];

	check_channels(ps);

	const int k_rate = key_index("daq", "rate_hz"), k_over = key_index("daq", "oversample"),
		  k_range = key_index("daq", "range_v"), k_sub = key_index("daq", "subdevice");
	if (r->daq.rate_hz * r->daq.oversample > RATE_MAX_HZ)
		cross_error(ps, k_rate, k_over,
		            "daq.rate_hz * daq.oversample = %.15g Hz, above the most the "
		            "acquisition runs at, %.15g Hz",
		            r->daq.rate_hz * r->daq.oversample, RATE_MAX_HZ);

	const int k_thr = key_index("trigger", "threshold_v"),
		  k_hyst = key_index("trigger", "hysteresis_v");
	if (!(fabs(r->trigger.threshold_v) < r->daq.range_v))
		cross_error(ps, k_thr, k_range,
		            "trigger.threshold_v = %.15g V must lie inside the ADC range, "
		            "-%.15g to %.15g V (daq.range_v)",
		            r->trigger.threshold_v, r->daq.range_v, r->daq.range_v);
	else if (!(r->trigger.threshold_v - r->trigger.hysteresis_v > -r->daq.range_v))
		cross_error(ps, k_hyst, k_range,
		            "trigger.threshold_v - trigger.hysteresis_v = %.15g V must lie "
		            "above -daq.range_v = -%.15g V, or the trigger never re-arms",
		            r->trigger.threshold_v - r->trigger.hysteresis_v, r->daq.range_v);

	const int k_tare = key_index("run", "tare_s");
	if (!(r->run.tare_s * r->daq.rate_hz >= 1))
		cross_error(ps, k_tare, k_rate,
		            "run.tare_s = %.15g s is less than one sample at daq.rate_hz = "
		            "%.15g Hz",
		            r->run.tare_s, r->daq.rate_hz);

	const int k_mult = key_index("filter", "cutoff_mult"),
		  k_chz = key_index("filter", "cutoff_hz");
	if (rig->line[k_mult] && rig->line[k_chz]) {
		int first = rig->line[k_mult] < rig->line[k_chz] ? k_mult : k_chz;
		where(rig, first, w, sizeof(w));
		cross_error(ps, k_mult, k_chz,
		            "give filter.cutoff_mult or filter.cutoff_hz, not both "
		            "(filter.%s is on %s)",
		            keys[first].name, w);
	} else if (rig->line[k_chz]) {
		r->filter.cutoff_mult = 0;
		if (!(r->filter.cutoff_hz < r->daq.rate_hz / 2))
			cross_error(ps, k_chz, k_rate,
			            "filter.cutoff_hz = %.15g Hz must lie below half the sample "
			            "rate, daq.rate_hz / 2 = %.15g Hz",
			            r->filter.cutoff_hz, r->daq.rate_hz / 2);
	}

	const int k_drive = key_index("motor", "drive_subdevice");
	if (r->motor.drive == WB_RIG_DRIVE_COMEDI && r->motor.drive_subdevice == r->daq.subdevice)
		cross_error(ps, k_drive, k_sub,
		            "motor.drive_subdevice and daq.subdevice are both %u: the drive "
		            "needs the analog-output subdevice, not the analog input",
		            r->motor.drive_subdevice);
}

/* ---- objects ---------------------------------------------------------- */

static int set_defaults(wb_rig *r)
{
	r->daq.source = WB_RIG_SOURCE_NONE;
	r->daq.device = strdup("/dev/comedi0");
	if (!r->daq.device)
		return -ENOMEM;
	r->daq.subdevice = 0;
	r->daq.rate_hz = 2000;
	r->daq.oversample = 1;
	r->daq.range_v = 10;
	r->daq.aref = WB_RIG_AREF_DIFF;
	for (unsigned i = 0; i < WB_RIG_GAUGES; i++)
		r->channels.gauges[i] = i;
	r->channels.motor_voltage = 6;
	r->channels.shunt = 7;
	r->channels.trigger = 8;
	r->sensor.calibration = NULL;
	r->sensor.calibration_path = NULL;
	r->sensor.calibration_index = 0;
	r->sensor.lift_axis = WB_RIG_AXIS_FZ;
	r->sensor.lift_sign = 1;
	r->power.shunt_ohm = 0.1;
	r->power.shunt_gain = 20;
	r->trigger.threshold_v = 2.5;
	r->trigger.hysteresis_v = 0;
	r->trigger.min_pulse_s = 0;
	r->run.tare_s = 0.5;
	r->run.settle_s = 1.0;
	r->run.measure_s = 4.0;
	r->run.repetitions = 10;
	r->run.freq_tolerance_pct = 10;
	r->filter.order = 4;
	r->filter.atten_db = 40;
	r->filter.cutoff_mult = 8;
	r->filter.cutoff_hz = 0;
	r->motor.drive = WB_RIG_DRIVE_COMEDI;
	r->motor.drive_subdevice = 1;
	r->motor.drive_channel = 0;
	r->motor.volts_per_hz = 0.2;
	r->motor.max_v = 10;
	return 0;
}

wb_rig *wb_rig_free(wb_rig *r)
{
	if (!r)
		return NULL;
	free(r->path);
	free(r->dir);
	free(r->text);
	free(r->daq.device);
	free(r->sensor.calibration);
	free(r->sensor.calibration_path);
	free((struct rig *)r);
	return NULL;
}

/* A rig with defaults, its text a copy of len bytes at buf, named name,
 * resolving against dir (both copied). NULL on ENOMEM. */
static struct rig *rig_alloc(const void *buf, size_t len, const char *name, const char *dir)
{
	struct rig *rig = calloc(1, sizeof(*rig));
	if (!rig)
		return NULL;
	wb_rig *r = &rig->pub;
	if (set_defaults(r) < 0)
		goto fail;
	r->path = strdup(name);
	r->dir = strdup(dir);
	r->text = malloc(len + 1);
	if (!r->path || !r->dir || !r->text)
		goto fail;
	if (len)
		memcpy(r->text, buf, len);
	r->text[len] = '\0';
	r->text_len = len;
	return rig;
fail:
	wb_rig_free(r);
	return NULL;
}

wb_rig *wb_rig_new(void)
{
	struct rig *rig = rig_alloc("", 0, "", ".");
	if (!rig) {
		errno = ENOMEM;
		return NULL;
	}
	return &rig->pub;
}

char *wb_rig_resolve_path(const wb_rig *r, const char *path)
{
	char *p;

	if (path[0] == '/' || strcmp(r->dir, ".") == 0) {
		p = strdup(path);
	} else {
		size_t dl = strlen(r->dir);
		const char *sep = dl && r->dir[dl - 1] == '/' ? "" : "/";
		size_t n = dl + 1 + strlen(path) + 1;
		p = malloc(n);
		if (p)
			snprintf(p, n, "%s%s%s", r->dir, sep, path);
	}
	if (!p)
		errno = ENOMEM;
	return p;
}

static int resolve(wb_rig *r)
{
	const char *cal = r->sensor.calibration;
	if (!cal)
		return 0;
	r->sensor.calibration_path = wb_rig_resolve_path(r, cal);
	return r->sensor.calibration_path ? 0 : -ENOMEM;
}

/* The parse proper, into a rig named name resolving against dir. */
static wb_rig *parse(const void *buf, size_t len, const char *name, const char *dir,
                     wb_error *ret_err)
{
	wb_error e = { 0 };
	struct parser ps;
	struct rig *rig = NULL;
	char q[QUOTE_BUF];

	if (!buf && len) {
		wb_error_errno(&e, EINVAL, name);
		goto fail;
	}
	rig = rig_alloc(buf, len, name, dir);
	if (!rig) {
		wb_error_errno(&e, ENOMEM, name);
		goto fail;
	}

	memset(&ps, 0, sizeof(ps));
	ps.rig = rig;
	ps.p = rig->pub.text;
	ps.end = rig->pub.text + len;
	ps.name = name;
	ps.err = &e;
	int r = ini_parse_stream(reader, &ps, handler, &ps);
	if (ps.sys_error || r == -2) {
		wb_error_errno(&e, ENOMEM, name);
		goto fail;
	}
	if (r > 0 && (!ps.failed || (size_t)r < e.line)) {
		ps.failed = false;
		parse_error(&ps, (size_t)r, NULL,
		            "expected \"key = value\", a [section] or a comment, got %s",
		            quote_line(&rig->pub, (size_t)r, q));
	} else if (r < 0 && !ps.failed) {
		wb_error_set(&e, EIO, name, 0, NULL, "inih failed (%d)", r);
		goto fail;
	}
	if (!ps.failed) {
		ps.across = true;
		check_all(&ps);
	}
	if (ps.failed)
		goto fail;
	if (resolve(&rig->pub) < 0) {
		wb_error_errno(&e, ENOMEM, name);
		goto fail;
	}
	return &rig->pub;

fail:
	if (rig)
		wb_rig_free(&rig->pub);
	if (ret_err)
		*ret_err = e;
	errno = e.code ? e.code : EBADMSG;
	return NULL;
}

/* The folder part of name, as written: "a/b/rig.ini" -> "a/b",
 * "/rig.ini" -> "/", "rig.ini" -> ".". NULL on ENOMEM. */
static char *folder_of(const char *name)
{
	const char *slash = strrchr(name, '/');
	if (!slash)
		return strdup(".");
	size_t n = (size_t)(slash - name);
	while (n > 1 && name[n - 1] == '/')
		n--;
	if (n == 0)
		n = 1; /* "/" */
	return strndup(name, n);
}

wb_rig *wb_rig_parse(const void *buf, size_t len, const char *name, wb_error *ret_err)
{
	const char *shown = name ? name : "<memory>";
	char *dir = name ? folder_of(name) : strdup(".");
	if (!dir) {
		wb_error_errno(ret_err, ENOMEM, shown);
		return NULL;
	}
	wb_rig *r = parse(buf, len, shown, dir, ret_err);
	int saved = errno;
	free(dir);
	errno = saved;
	return r;
}

wb_rig *wb_rig_read_file(const char *path, wb_error *ret_err)
{
	char *buf = NULL, *folder = NULL, *dir = NULL;
	wb_rig *rig = NULL;
	size_t len = 0;
	int r;

	if (!path) {
		wb_error_set(ret_err, EINVAL, "", 0, NULL, "no file given");
		return NULL;
	}
	r = wb_read_file(path, FILE_MAX, &buf, &len, ret_err);
	if (r < 0)
		goto out;
	folder = folder_of(path);
	dir = folder ? realpath(folder, NULL) : NULL;
	if (!dir) {
		r = wb_error_errno(ret_err, errno ? errno : ENOMEM, path);
		goto out;
	}
	rig = parse(buf, len, path, dir, ret_err);
	r = rig ? 0 : -errno;
out:
	free(buf);
	free(folder);
	free(dir);
	errno = -r;
	return rig;
}

int wb_rig_require_source(const wb_rig *r, wb_error *ret_err)
{
	if (r && r->daq.source != WB_RIG_SOURCE_NONE)
		return 0;
	return wb_error_set(ret_err, EBADMSG, r && r->path ? r->path : "", 0, "daq.source",
	                    "required here, and has no default: comedi, sim or replay");
}

long wb_rig_key_line(const wb_rig *r, const char *key)
{
	int k = find_dotted(key);
	if (!r || k < 0)
		return -ENOENT;
	return (long)((const struct rig *)r)->line[k];
}

const char *wb_rig_source_name(enum wb_rig_source source)
{
	if ((unsigned)source > WB_RIG_SOURCE_REPLAY)
		return NULL;
	return source_names[source];
}

const char *wb_rig_axis_name(enum wb_rig_axis axis)
{
	if ((unsigned)axis > WB_RIG_AXIS_TZ)
		return NULL;
	return axis_names[axis];
}

const char *wb_rig_aref_name(enum wb_rig_aref aref)
{
	return (unsigned)aref < N_OF(aref_names) ? aref_names[aref] : NULL;
}

const char *wb_rig_drive_name(enum wb_rig_drive drive)
{
	return (unsigned)drive < N_OF(drive_names) ? drive_names[drive] : NULL;
}

/* Whether line (len bytes) is the header of section sec: "[sec]" with
 * blanks around, a comment after. */
static bool is_section_line(const char *line, size_t len, const char *sec)
{
	size_t i = 0, n = strlen(sec);

	while (i < len && (line[i] == ' ' || line[i] == '\t'))
		i++;
	if (i >= len || line[i] != '[' || len - i - 1 < n + 1)
		return false;
	if (strncmp(line + i + 1, sec, n) != 0 || line[i + 1 + n] != ']')
		return false;
	for (i += n + 2; i < len; i++)
		if (line[i] == ';' || line[i] == '#')
			return true;
		else if (line[i] != ' ' && line[i] != '\t' && line[i] != '\r')
			return false;
	return true;
}

char *wb_rig_text_with(const wb_rig *rig, const char *const *names, const char *const *values,
                       size_t n)
{
	const char *text = rig->text ? rig->text : "";
	size_t nlines = 1;
	char *out = NULL;
	size_t len = 0;
	FILE *m;

	for (const char *p = text; *p; p++)
		nlines += *p == '\n';
	m = open_memstream(&out, &len);
	if (!m)
		return NULL;
	bool *done = calloc(n ? n : 1, sizeof(bool));
	if (!done) {
		fclose(m);
		free(out);
		return NULL;
	}
	const char *p = text;
	for (size_t ln = 1; *p; ln++) {
		const char *end = strchr(p, '\n');
		size_t l = end ? (size_t)(end - p) : strlen(p);
		bool replaced = false;
		/* A key set on this line: its new value instead. */
		for (size_t k = 0; k < n; k++)
			if (!done[k] && wb_rig_key_line(rig, names[k]) == (long)ln) {
				fprintf(m, "%s = %s\n", strchr(names[k], '.') + 1, values[k]);
				done[k] = replaced = true;
			}
		if (!replaced)
			fprintf(m, "%.*s\n", (int)l, p);
		/* A section header: the keys of it the file does not set. */
		for (size_t k = 0; k < n; k++) {
			const char *dot = strchr(names[k], '.');
			char sec[32];
			if (done[k] || !dot || (size_t)(dot - names[k]) >= sizeof(sec) ||
			    wb_rig_key_line(rig, names[k]) != 0)
				continue;
			snprintf(sec, sizeof(sec), "%.*s", (int)(dot - names[k]), names[k]);
			if (is_section_line(p, l, sec)) {
				fprintf(m, "%s = %s\n", dot + 1, values[k]);
				done[k] = true;
			}
		}
		p = end ? end + 1 : p + l;
	}
	/* Keys of sections the file does not have: new sections at its end. */
	for (size_t k = 0; k < n; k++) {
		const char *dot = strchr(names[k], '.');
		if (done[k] || !dot)
			continue;
		fprintf(m, "[%.*s]\n", (int)(dot - names[k]), names[k]);
		for (size_t j = k; j < n; j++) {
			const char *d2 = strchr(names[j], '.');
			if (!done[j] && d2 && d2 - names[j] == dot - names[k] &&
			    strncmp(names[j], names[k], (size_t)(dot - names[k])) == 0) {
				fprintf(m, "%s = %s\n", d2 + 1, values[j]);
				done[j] = true;
			}
		}
	}
	free(done);
	(void)nlines;
	if (fclose(m) != 0) {
		free(out);
		return NULL;
	}
	return out;
}
