/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * ATI calibration files: see atical.h for the format, the units and the
 * transform convention.
 *
 * The file is parsed in one pass with expat. Elements are followed by
 * depth: the root (1) must be FTSensor; its Calibration children (2) are
 * counted and only the chosen one is read; that one's Axis, UserAxis and
 * BasicTransform children (3) are collected, and at its end tag the rows
 * are checked, converted, transformed and cross-checked. Any error stops
 * the parser at once; every handler then returns without doing anything.
 */
#include <errno.h>
#include <expat.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atical.h"
#include "readfile.h"
#include "number.h"

/* ---- units ---------------------------------------------------------- */

#define LBF_N 4.4482216152605
#define IN_MM 25.4
#define LBF_IN_NMM (LBF_N * IN_MM)
#define G0_MS2 9.80665

struct unit {
	const char *name;
	double factor; /* to N, N·mm, mm or degrees */
};

/* One unit a line. */
/* clang-format off */
static const struct unit force_units[] = {
	{ "lbf", LBF_N },
	{ "lb", LBF_N },
	{ "klbf", 1000 * LBF_N },
	{ "klb", 1000 * LBF_N },
	{ "N", 1 },
	{ "kN", 1000 },
	{ "kgf", G0_MS2 },
	{ "kg", G0_MS2 },
	{ "gf", G0_MS2 / 1000 },
	{ "g", G0_MS2 / 1000 },
	{ NULL, 0 },
};

static const struct unit torque_units[] = {
	{ "lbf-in", LBF_IN_NMM },
	{ "lb-in", LBF_IN_NMM },
	{ "in-lb", LBF_IN_NMM },
	{ "in-lbf", LBF_IN_NMM },
	{ "lbf-ft", LBF_IN_NMM * 12 },
	{ "lb-ft", LBF_IN_NMM * 12 },
	{ "ft-lb", LBF_IN_NMM * 12 },
	{ "ft-lbf", LBF_IN_NMM * 12 },
	{ "N-m", 1000 },
	{ "N-mm", 1 },
	{ "kgf-cm", G0_MS2 * 10 },
	{ "kg-cm", G0_MS2 * 10 },
	{ "kN-m", 1e6 },
	{ NULL, 0 },
};

static const struct unit dist_units[] = {
	{ "in", IN_MM },
	{ "ft", IN_MM * 12 },
	{ "m", 1000 },
	{ "cm", 10 },
	{ "mm", 1 },
	{ NULL, 0 },
};

static const struct unit angle_units[] = {
	{ "degrees", 1 },
	{ "degree", 1 },
	{ "deg", 1 },
	{ "radians", 180 / M_PI },
	{ "radian", 180 / M_PI },
	{ "rad", 180 / M_PI },
	{ NULL, 0 },
};
/* clang-format on */

/* ASCII only: the locale must not matter. */
static int lower(int c)
{
	return c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c;
}

static double find_unit(const struct unit *table, const char *name)
{
	for (; table->name; table++) {
		const char *a = table->name, *b = name;
		while (*a && lower((unsigned char)*a) == lower((unsigned char)*b))
			a++, b++;
		if (*a == '\0' && *b == '\0')
			return table->factor;
	}
	return 0;
}

/* ---- the object ------------------------------------------------------ */

enum {
	S_SERIAL,
	S_BODY_STYLE,
	S_FAMILY,
	S_VERSION,
	S_PART_NUMBER,
	S_CAL_DATE,
	S_FORCE_UNITS,
	S_TORQUE_UNITS,
	S_DIST_UNITS,
	S_ANGLE_UNITS,
	N_STRINGS,
};

struct wb_atical {
	char *str[N_STRINGS];
	wb_atical_info info;
	double basic[6][6];   /* B: values / scale, N and N·mm per volt */
	double user[6][6];    /* Basic · B */
	double working[6][6]; /* Tool · Basic · B */
	double rated[6];
	wb_atical_transform basic_t, tool_t;
};

static const char *const axis_names[6] = { "Fx", "Fy", "Fz", "Tx", "Ty", "Tz" };

const char *wb_atical_axis_name(unsigned axis)
{
	return axis < 6 ? axis_names[axis] : NULL;
}

wb_atical *wb_atical_free(wb_atical *cal)
{
	if (!cal)
		return NULL;
	for (size_t i = 0; i < N_STRINGS; i++)
		free(cal->str[i]);
	free(cal);
	return NULL;
}

/* ---- 6x6 algebra ----------------------------------------------------- */

/* Not const: before C23, double[6][6] does not convert to a const one. */
static void mat6_mul(double a[6][6], double b[6][6], double ret[6][6])
{
	double r[6][6];
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++) {
			double s = 0;
			for (int k = 0; k < 6; k++)
				s += a[i][k] * b[k][j];
			r[i][j] = s;
		}
	memcpy(ret, r, sizeof(r));
}

/*
 * sin and cos of an angle in degrees, reduced exactly first (fmod is
 * exact, and so is the subtraction of the nearest multiple of 90°, by
 * Sterbenz's lemma), so that 90° gives exactly 1 and 0.
 */
static void sincos_deg(double deg, double *ret_s, double *ret_c)
{
	double r = fmod(fabs(deg), 360.0);
	double q = nearbyint(r / 90.0);
	double x = r - 90.0 * q;
	double s = sin(x * (M_PI / 180.0)), c = cos(x * (M_PI / 180.0));
	double rs, rc;

	switch ((int)q & 3) {
	case 0:
		rs = s, rc = c;
		break;
	case 1:
		rs = c, rc = -s;
		break;
	case 2:
		rs = -s, rc = -c;
		break;
	default:
		rs = -c, rc = s;
		break;
	}
	*ret_s = deg < 0 ? -rs : rs;
	*ret_c = rc;
}

static void mat3_mul(double a[3][3], double b[3][3], double ret[3][3])
{
	double r[3][3];
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			r[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
	memcpy(ret, r, sizeof(r));
}

static bool transform_finite(const wb_atical_transform *t)
{
	for (int i = 0; i < 3; i++)
		if (!isfinite(t->d_mm[i]) || !isfinite(t->r_deg[i]))
			return false;
	return true;
}

int wb_atical_transform_matrix(const wb_atical_transform *t, double ret_m[6][6])
{
	double sx, cx, sy, cy, sz, cz;
	double m[6][6];

	if (!t || !ret_m || !transform_finite(t))
		return -EINVAL;
	sincos_deg(t->r_deg[0], &sx, &cx);
	sincos_deg(t->r_deg[1], &sy, &cy);
	sincos_deg(t->r_deg[2], &sz, &cz);

	/* A = Rx · Ry · Rz, the new frame's axes as columns. */
	double rx[3][3] = { { 1, 0, 0 }, { 0, cx, -sx }, { 0, sx, cx } };
	double ry[3][3] = { { cy, 0, sy }, { 0, 1, 0 }, { -sy, 0, cy } };
	double rz[3][3] = { { cz, -sz, 0 }, { sz, cz, 0 }, { 0, 0, 1 } };
	double a[3][3], rot[3][3];
	mat3_mul(rx, ry, a);
	mat3_mul(a, rz, a);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			rot[i][j] = a[j][i];

	/* S F = -d x F */
	const double dx = t->d_mm[0], dy = t->d_mm[1], dz = t->d_mm[2];
	double s[3][3] = { { 0, dz, -dy }, { -dz, 0, dx }, { dy, -dx, 0 } };
	double rs[3][3];
	mat3_mul(rot, s, rs);

	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			m[i][j] = rot[i][j];
			m[i][j + 3] = 0;
			m[i + 3][j] = rs[i][j];
			m[i + 3][j + 3] = rot[i][j];
		}
	memcpy(ret_m, m, sizeof(m));
	return 0;
}

/* ---- the parser ------------------------------------------------------ */

struct row {
	bool have;
	unsigned long line;
	double v[6];
	double half_ulp[6]; /* half a unit in the last digit each value shows */
	double max;
	double scale;
};

struct parser {
	XML_Parser xp;
	wb_atical *cal;
	wb_error err;
	bool failed;
	unsigned index;
	unsigned depth;
	unsigned calibrations;
	bool in_selected;
	unsigned long root_line, cal_line, basic_line;
	struct row axis[6], user[6];
	unsigned n_axis, n_user;
	bool have_basic;
	double basic_raw[6]; /* Dx Dy Dz Rx Ry Rz as written */
	double f_force, f_torque, f_dist, f_angle;
};

/* Copies src into dst (size bytes) with unprintable bytes as '?', cut
 * with "..." past max_chars: names and numbers from the file, quoted in
 * messages, must not put escape sequences on a terminal. */
static void printable(char *dst, size_t size, const char *src, size_t max_chars)
{
	size_t n = 0, i = 0;
	if (size == 0)
		return;
	for (; src[i] && n + 1 < size; i++) {
		if (i == max_chars) {
			for (int k = 0; k < 3 && n + 1 < size; k++)
				dst[n++] = '.';
			break;
		}
		unsigned char c = (unsigned char)src[i];
		dst[n++] = c >= 0x20 && c < 0x7f ? (char)c : '?';
	}
	dst[n] = '\0';
}

static void stop(struct parser *p)
{
	p->failed = true;
	XML_StopParser(p->xp, XML_FALSE);
}

static void fail(struct parser *p, unsigned long line, const char *element, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));

static void fail(struct parser *p, unsigned long line, const char *element, const char *fmt, ...)
{
	char shown[WB_ERROR_FIELD_MAX];
	va_list ap;

	if (p->failed)
		return;
	printable(shown, sizeof(shown), element, sizeof(shown) - 4);
	va_start(ap, fmt);
	wb_error_setv(&p->err, EBADMSG, NULL, line, shown, fmt, ap);
	va_end(ap);
	stop(p);
}

static void fail_errno(struct parser *p, int e)
{
	if (p->failed)
		return;
	wb_error_errno(&p->err, e, NULL);
	stop(p);
}

static const char *find_att(const XML_Char **atts, const char *name)
{
	for (size_t i = 0; atts[i]; i += 2)
		if (strcmp(atts[i], name) == 0)
			return atts[i + 1];
	return NULL;
}

/* The attribute, or NULL after failing with "missing attribute". */
static const char *need_att(struct parser *p, const XML_Char **atts, const char *name,
                            unsigned long line, const char *element)
{
	const char *v = find_att(atts, name);
	if (!v)
		fail(p, line, element, "missing attribute %s", name);
	return v;
}

static bool keep_string(struct parser *p, int which, const char *s)
{
	char *d = strdup(s);
	if (!d) {
		fail_errno(p, ENOMEM);
		return false;
	}
	free(p->cal->str[which]);
	p->cal->str[which] = d;
	return true;
}

static bool is_space(char c)
{
	return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/* Why wb_number_parse refused a number, for a message. */
static const char *number_problem(int r)
{
	switch (r) {
	case -EDOM:
		return "is not finite";
	case -ERANGE:
		return "is out of range";
	default:
		return "is not a number";
	}
}

/*
 * One number attribute (spaces around it allowed, as ATI's atof takes
 * them). false after failing.
 */
static bool number_att(struct parser *p, const XML_Char **atts, const char *name,
                       unsigned long line, const char *element, double *ret)
{
	const char *s = need_att(p, atts, name, line, element);
	if (!s)
		return false;
	size_t len = strlen(s);
	while (len && is_space(s[len - 1]))
		len--;
	while (len && is_space(*s))
		s++, len--;
	double v;
	int r = wb_number_parse(s, len, &v);
	if (r < 0) {
		char q[40];
		printable(q, sizeof(q), find_att(atts, name), 24);
		fail(p, line, element, "%s %s: \"%s\"", name, number_problem(r), q);
		return false;
	}
	*ret = v;
	return true;
}

/* Half a unit in the last digit that the number text s (len bytes, a
 * valid number) shows: 0.5e-5 for "0.00540", 0.5 for "12", 0.5e-7 for
 * "1.5e-6". */
static double half_ulp(const char *s, size_t len)
{
	size_t i = 0;
	long decimals = 0, exp = 0;
	int esign = 1;

	if (i < len && (s[i] == '+' || s[i] == '-'))
		i++;
	while (i < len && s[i] >= '0' && s[i] <= '9')
		i++;
	if (i < len && s[i] == '.')
		for (i++; i < len && s[i] >= '0' && s[i] <= '9'; i++)
			decimals++;
	if (i < len && (s[i] == 'e' || s[i] == 'E')) {
		i++;
		if (i < len && (s[i] == '+' || s[i] == '-'))
			esign = s[i++] == '-' ? -1 : 1;
		for (; i < len && s[i] >= '0' && s[i] <= '9'; i++)
			if (exp < 10000)
				exp = exp * 10 + (s[i] - '0');
	}
	return 0.5 * pow(10.0, (double)(esign * exp - decimals));
}

/* The six numbers of a values attribute. false after failing. */
static bool parse_values(struct parser *p, const char *s, unsigned long line, const char *element,
                         double ret_v[6], double ret_half_ulp[6])
{
	unsigned count = 0;
	double v[6], h[6];

	for (const char *c = s; *c;) {
		while (is_space(*c))
			c++;
		if (!*c)
			break;
		while (*c && !is_space(*c))
			c++;
		count++;
	}
	if (count != 6) {
		fail(p, line, element, "%u values, expected 6", count);
		return false;
	}
	count = 0;
	for (const char *c = s; *c;) {
		while (is_space(*c))
			c++;
		if (!*c)
			break;
		const char *start = c;
		while (*c && !is_space(*c))
			c++;
		size_t len = (size_t)(c - start);
		int r = wb_number_parse(start, len, &v[count]);
		if (r < 0) {
			char tok[40], q[40];
			snprintf(tok, sizeof(tok), "%.*s", (int)(len < 30 ? len : 30), start);
			printable(q, sizeof(q), tok, 24);
			fail(p, line, element, "value %u (G%u) %s: \"%s\"", count + 1, count,
			     number_problem(r), q);
			return false;
		}
		h[count] = half_ulp(start, len);
		count++;
	}
	memcpy(ret_v, v, sizeof(v));
	memcpy(ret_half_ulp, h, sizeof(h));
	return true;
}

static void start_root(struct parser *p, const char *name, const XML_Char **atts,
                       unsigned long line)
{
	static const struct {
		const char *att;
		int which;
	} strings[] = {
		{ "Serial", S_SERIAL },
		{ "BodyStyle", S_BODY_STYLE },
		{ "Family", S_FAMILY },
	};

	p->root_line = line;
	if (strcmp(name, "FTSensor") != 0) {
		char q[32];
		printable(q, sizeof(q), name, 24);
		fail(p, line, q,
		     "root element is <%s>, expected <FTSensor>: not an ATI calibration file", q);
		return;
	}
	for (size_t i = 0; i < sizeof(strings) / sizeof(strings[0]); i++) {
		const char *v = need_att(p, atts, strings[i].att, line, "FTSensor");
		if (!v || !keep_string(p, strings[i].which, v))
			return;
	}
	double gauges;
	if (!number_att(p, atts, "NumGages", line, "FTSensor", &gauges))
		return;
	if (gauges != 6) {
		fail(p, line, "FTSensor", "NumGages is %.6g, expected 6 (a six-gauge transducer)",
		     gauges);
		return;
	}
	/* 1.0 or 1.1 (what ATI writes): a version of another form is no ATI
	 * file, and of another major version one this reader does not know. */
	const char *version = find_att(atts, "CalFileVersion");
	if (version) {
		const char *q = version + 2;
		bool ok = version[0] == '1' && version[1] == '.' && *q;
		for (; ok && *q; q++)
			ok = *q >= '0' && *q <= '9';
		if (!ok) {
			char v[32];
			printable(v, sizeof(v), version, 24);
			fail(p, line, "FTSensor",
			     "CalFileVersion \"%s\": expected a version 1.x (ATI writes 1.0 and 1.1)",
			     v);
			return;
		}
	}
	keep_string(p, S_VERSION, version ? version : "");
}

/* A units attribute of the Calibration: its factor, or 0 after failing. */
static double units_att(struct parser *p, const XML_Char **atts, const char *name,
                        const struct unit *table, const char *fallback, int which,
                        unsigned long line)
{
	const char *v = fallback ? find_att(atts, name)
	                         : need_att(p, atts, name, line, "Calibration");
	if (!v && !fallback)
		return 0;
	if (!v)
		v = fallback;
	double f = find_unit(table, v);
	if (f == 0) {
		char q[32], known[160] = "";
		printable(q, sizeof(q), v, 24);
		for (const struct unit *u = table; u->name; u++) {
			strcat(known, " ");
			strcat(known, u->name);
		}
		fail(p, line, "Calibration", "unknown %s \"%s\" (known:%s)", name, q, known);
		return 0;
	}
	if (!keep_string(p, which, v))
		return 0;
	return f;
}

static void start_calibration(struct parser *p, const XML_Char **atts, unsigned long line)
{
	const char *v;

	p->cal_line = line;
	if (!(v = need_att(p, atts, "PartNumber", line, "Calibration")) ||
	    !keep_string(p, S_PART_NUMBER, v))
		return;
	if (!(v = need_att(p, atts, "CalDate", line, "Calibration")) ||
	    !keep_string(p, S_CAL_DATE, v))
		return;
	if (!(p->f_force = units_att(p, atts, "ForceUnits", force_units, NULL, S_FORCE_UNITS,
	                             line)) ||
	    !(p->f_torque = units_att(p, atts, "TorqueUnits", torque_units, NULL, S_TORQUE_UNITS,
	                              line)) ||
	    !(p->f_dist = units_att(p, atts, "DistUnits", dist_units, NULL, S_DIST_UNITS, line)))
		return;
	p->f_angle = units_att(p, atts, "AngleUnits", angle_units, "degrees", S_ANGLE_UNITS, line);
}

static void start_axis(struct parser *p, bool user, const XML_Char **atts, unsigned long line)
{
	const char *tag = user ? "UserAxis" : "Axis";
	char element[WB_ERROR_FIELD_MAX];
	const char *name = need_att(p, atts, "Name", line, tag);
	if (!name)
		return;
	char q[24];
	printable(q, sizeof(q), name, 16);
	snprintf(element, sizeof(element), "%s %s", tag, q);

	unsigned a = 0;
	while (a < 6 && strcmp(name, axis_names[a]) != 0)
		a++;
	if (a == 6) {
		fail(p, line, element, "name \"%s\" is not one of Fx Fy Fz Tx Ty Tz", q);
		return;
	}
	struct row *r = user ? &p->user[a] : &p->axis[a];
	if (r->have) {
		fail(p, line, element, "second %s %s; the first is on line %lu", tag, axis_names[a],
		     r->line);
		return;
	}
	const char *values = need_att(p, atts, "values", line, element);
	if (!values || !parse_values(p, values, line, element, r->v, r->half_ulp))
		return;
	if (!user) {
		if (!number_att(p, atts, "scale", line, element, &r->scale))
			return;
		if (r->scale == 0) {
			fail(p, line, element, "scale is zero");
			return;
		}
		if (!number_att(p, atts, "max", line, element, &r->max))
			return;
		if (!(r->max > 0)) {
			fail(p, line, element, "max (the rated load) is %.6g, expected more than 0",
			     r->max);
			return;
		}
	}
	r->have = true;
	r->line = line;
	if (user)
		p->n_user++;
	else
		p->n_axis++;
}

static void start_basic(struct parser *p, const XML_Char **atts, unsigned long line)
{
	static const char *const names[6] = { "Dx", "Dy", "Dz", "Rx", "Ry", "Rz" };

	if (p->have_basic) {
		fail(p, line, "BasicTransform", "second BasicTransform; the first is on line %lu",
		     p->basic_line);
		return;
	}
	for (int i = 0; i < 6; i++)
		if (!number_att(p, atts, names[i], line, "BasicTransform", &p->basic_raw[i]))
			return;
	p->have_basic = true;
	p->basic_line = line;
}

/* Everything of the chosen Calibration is in: check, convert, transform. */
static void end_calibration(struct parser *p)
{
	wb_atical *cal = p->cal;

	for (unsigned a = 0; a < 6; a++)
		if (!p->axis[a].have) {
			fail(p, p->cal_line, "Calibration", "no Axis %s (%u of 6 Axis rows)",
			     axis_names[a], p->n_axis);
			return;
		}
	if (!p->have_basic) {
		fail(p, p->cal_line, "Calibration", "no BasicTransform");
		return;
	}
	if (p->n_user > 0 && p->n_user < 6)
		for (unsigned a = 0; a < 6; a++)
			if (!p->user[a].have) {
				fail(p, p->cal_line, "Calibration",
				     "no UserAxis %s (%u of 6 UserAxis rows; a version 1.1 file has six, 1.0 none)",
				     axis_names[a], p->n_user);
				return;
			}

	double unit[6];
	for (unsigned a = 0; a < 6; a++) {
		unit[a] = a < 3 ? p->f_force : p->f_torque;
		for (unsigned g = 0; g < 6; g++)
			cal->basic[a][g] = p->axis[a].v[g] / p->axis[a].scale * unit[a];
		cal->rated[a] = p->axis[a].max * unit[a];
	}
	for (int i = 0; i < 3; i++) {
		cal->basic_t.d_mm[i] = p->basic_raw[i] * p->f_dist;
		cal->basic_t.r_deg[i] = p->basic_raw[i + 3] * p->f_angle;
	}
	double m[6][6];
	if (wb_atical_transform_matrix(&cal->basic_t, m) < 0) {
		/* finite numbers times finite factors can still overflow */
		fail(p, p->basic_line, "BasicTransform", "value out of range");
		return;
	}
	mat6_mul(m, cal->basic, cal->user);
	for (unsigned a = 0; a < 6; a++)
		for (unsigned g = 0; g < 6; g++)
			if (!isfinite(cal->basic[a][g]) || !isfinite(cal->user[a][g]) ||
			    !isfinite(cal->rated[a])) {
				char element[WB_ERROR_FIELD_MAX];
				snprintf(element, sizeof(element), "Axis %s", axis_names[a]);
				fail(p, p->axis[a].line, element,
				     "values out of range once converted and transformed");
				return;
			}
	memcpy(cal->working, cal->user, sizeof(cal->user));

	if (p->n_user == 0)
		return;
	/* The cross-check, in the file's units (see atical.h). */
	double worst = 0;
	for (unsigned a = 0; a < 6; a++) {
		double want[6], rowmax = 0;
		for (unsigned g = 0; g < 6; g++) {
			want[g] = cal->user[a][g] / unit[a];
			if (fabs(want[g]) > rowmax)
				rowmax = fabs(want[g]);
		}
		for (unsigned g = 0; g < 6; g++) {
			double got = p->user[a].v[g];
			double tol = 1e-4 * rowmax + p->user[a].half_ulp[g];
			double diff = fabs(got - want[g]);
			if (!(diff <= tol)) {
				char element[WB_ERROR_FIELD_MAX];
				snprintf(element, sizeof(element), "UserAxis %s", axis_names[a]);
				fail(p, p->user[a].line, element,
				     "value %u (G%u) is %.10g, the Axis rows and the BasicTransform give %.10g "
				     "(tolerance %.2g): the file contradicts itself",
				     g + 1, g, got, want[g], tol);
				return;
			}
			if (tol > 0 && diff / tol > worst)
				worst = diff / tol;
		}
	}
	cal->info.user_axis_checked = true;
	cal->info.user_axis_worst = worst;
}

static void XMLCALL on_start(void *ud, const XML_Char *name, const XML_Char **atts)
{
	struct parser *p = ud;

	if (p->failed)
		return;
	unsigned long line = (unsigned long)XML_GetCurrentLineNumber(p->xp);
	p->depth++;
	if (p->depth == 1) {
		start_root(p, name, atts, line);
	} else if (p->depth == 2) {
		if (strcmp(name, "Calibration") == 0 && p->calibrations++ == p->index) {
			p->in_selected = true;
			start_calibration(p, atts, line);
		}
	} else if (p->depth == 3 && p->in_selected) {
		if (strcmp(name, "Axis") == 0)
			start_axis(p, false, atts, line);
		else if (strcmp(name, "UserAxis") == 0)
			start_axis(p, true, atts, line);
		else if (strcmp(name, "BasicTransform") == 0)
			start_basic(p, atts, line);
	}
}

static void XMLCALL on_end(void *ud, const XML_Char *name)
{
	struct parser *p = ud;

	(void)name;
	if (p->failed)
		return;
	if (p->depth == 2 && p->in_selected) {
		p->in_selected = false;
		end_calibration(p);
	}
	p->depth--;
}

/* Entity declarations are refused: ATI's files have none, and entities
 * are what expansion bombs are made of. */
static void XMLCALL on_entity_decl(void *ud, const XML_Char *name, int is_param,
                                   const XML_Char *value, int value_length, const XML_Char *base,
                                   const XML_Char *system_id, const XML_Char *public_id,
                                   const XML_Char *notation)
{
	struct parser *p = ud;
	char q[32];

	(void)is_param, (void)value, (void)value_length, (void)base;
	(void)system_id, (void)public_id, (void)notation;
	printable(q, sizeof(q), name, 24);
	fail(p, (unsigned long)XML_GetCurrentLineNumber(p->xp), "",
	     "the DTD declares entity \"%s\"; a calibration file has none", q);
}

static void xml_error(struct parser *p)
{
	enum XML_Error code = XML_GetErrorCode(p->xp);
	unsigned long line = (unsigned long)XML_GetCurrentLineNumber(p->xp);
	unsigned long col = (unsigned long)XML_GetCurrentColumnNumber(p->xp) + 1;
	const char *what = XML_ErrorString(code);
	const char *hint = "";

	switch (code) {
	case XML_ERROR_NO_ELEMENTS:
	case XML_ERROR_UNCLOSED_TOKEN:
	case XML_ERROR_PARTIAL_CHAR:
	case XML_ERROR_UNCLOSED_CDATA_SECTION:
		hint = " (the file is cut short?)";
		break;
	default:
		break;
	}
	fail(p, line, "", "invalid XML: %s at column %lu%s", what ? what : "error", col, hint);
}

wb_atical *wb_atical_parse(const void *buf, size_t len, unsigned index, const char *name,
                           wb_error *ret_err)
{
	struct parser *p = NULL;
	wb_atical *cal = NULL;
	int e;

	p = calloc(1, sizeof(*p));
	cal = calloc(1, sizeof(*cal));
	if (!p || !cal) {
		e = wb_error_errno(ret_err, ENOMEM, name);
		goto fail;
	}
	p->cal = cal;
	p->index = index;

	if (len == 0) {
		fail(p, 0, "", "empty file");
		goto fail_parsed;
	}
	if (len > WB_ATICAL_MAX_BYTES) {
		fail(p, 0, "", "%zu bytes: too large for a calibration file (at most %u)", len,
		     WB_ATICAL_MAX_BYTES);
		goto fail_parsed;
	}
	p->xp = XML_ParserCreate(NULL);
	if (!p->xp) {
		fail_errno(p, ENOMEM);
		goto fail_parsed;
	}
	XML_SetUserData(p->xp, p);
	XML_SetElementHandler(p->xp, on_start, on_end);
	XML_SetEntityDeclHandler(p->xp, on_entity_decl);
	XML_SetParamEntityParsing(p->xp, XML_PARAM_ENTITY_PARSING_NEVER);

	if (XML_Parse(p->xp, buf, (int)len, XML_TRUE) != XML_STATUS_OK && !p->failed) {
		if (XML_GetErrorCode(p->xp) == XML_ERROR_NO_MEMORY)
			fail_errno(p, ENOMEM);
		else
			xml_error(p);
	}
	if (p->failed)
		goto fail_parsed;

	if (p->calibrations == 0) {
		fail(p, p->root_line, "FTSensor", "no Calibration element");
		goto fail_parsed;
	}
	if (index >= p->calibrations) {
		fail(p, 0, "", "calibration index %u out of range: the file holds %u (index 0..%u)",
		     index, p->calibrations, p->calibrations - 1);
		p->err.code = ERANGE;
		goto fail_parsed;
	}

	for (size_t i = 0; i < N_STRINGS; i++)
		if (!cal->str[i] && !(cal->str[i] = strdup(""))) {
			fail_errno(p, ENOMEM);
			goto fail_parsed;
		}
	cal->info.serial = cal->str[S_SERIAL];
	cal->info.body_style = cal->str[S_BODY_STYLE];
	cal->info.family = cal->str[S_FAMILY];
	cal->info.file_version = cal->str[S_VERSION];
	cal->info.part_number = cal->str[S_PART_NUMBER];
	cal->info.cal_date = cal->str[S_CAL_DATE];
	cal->info.force_units = cal->str[S_FORCE_UNITS];
	cal->info.torque_units = cal->str[S_TORQUE_UNITS];
	cal->info.dist_units = cal->str[S_DIST_UNITS];
	cal->info.angle_units = cal->str[S_ANGLE_UNITS];
	cal->info.index = index;
	cal->info.calibrations = p->calibrations;

	XML_ParserFree(p->xp);
	free(p);
	return cal;

fail_parsed:
	e = -p->err.code;
	wb_error_set_file(&p->err, name);
	if (ret_err)
		*ret_err = p->err;
	if (p->xp)
		XML_ParserFree(p->xp);
fail:
	free(p);
	wb_atical_free(cal);
	errno = -e;
	return NULL;
}

/* ---- reading --------------------------------------------------------- */

wb_atical *wb_atical_read_file(const char *path, unsigned index, wb_error *ret_err)
{
	wb_atical *cal = NULL;
	char *buf = NULL;
	size_t len = 0;
	int e, r;

	r = wb_read_file(path, WB_ATICAL_MAX_BYTES, &buf, &len, ret_err);
	if (r < 0) {
		errno = -r;
		return NULL;
	}
	cal = wb_atical_parse(buf, len, index, path, ret_err);
	e = errno;
	free(buf);
	errno = e;
	return cal;
}

/* ---- getters and the tool transform ---------------------------------- */

const wb_atical_info *wb_atical_get_info(const wb_atical *cal)
{
	return &cal->info;
}

void wb_atical_matrix(const wb_atical *cal, double ret_per_v[6][6])
{
	memcpy(ret_per_v, cal->working, sizeof(cal->working));
}

void wb_atical_basic_matrix(const wb_atical *cal, double ret_per_v[6][6])
{
	memcpy(ret_per_v, cal->basic, sizeof(cal->basic));
}

void wb_atical_rated(const wb_atical *cal, double ret_n_nmm[6])
{
	memcpy(ret_n_nmm, cal->rated, sizeof(cal->rated));
}

void wb_atical_basic_transform(const wb_atical *cal, wb_atical_transform *ret_transform)
{
	*ret_transform = cal->basic_t;
}

void wb_atical_tool_transform(const wb_atical *cal, wb_atical_transform *ret_transform)
{
	*ret_transform = cal->tool_t;
}

int wb_atical_set_tool_transform(wb_atical *cal, const wb_atical_transform *tool)
{
	static const wb_atical_transform none;
	double m[6][6], w[6][6];

	if (!cal)
		return -EINVAL;
	if (!tool)
		tool = &none;
	if (wb_atical_transform_matrix(tool, m) < 0)
		return -EINVAL;
	mat6_mul(m, cal->user, w);
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++)
			if (!isfinite(w[i][j]))
				return -EINVAL;
	memcpy(cal->working, w, sizeof(w));
	cal->tool_t = *tool;
	return 0;
}

/* ---- applying the matrix --------------------------------------------- */

/* The same sum, in the same order, for one sample and for arrays. */
static inline double row_dot(const double r[6], const double d[6])
{
	return r[0] * d[0] + r[1] * d[1] + r[2] * d[2] + r[3] * d[3] + r[4] * d[4] + r[5] * d[5];
}

void wb_atical_apply(const wb_atical *cal, const double gauge_v[6], const double bias_v[6],
                     double ret_ft[6])
{
	double d[6], out[6];

	for (int g = 0; g < 6; g++)
		d[g] = gauge_v[g] - (bias_v ? bias_v[g] : 0.0);
	for (int a = 0; a < 6; a++)
		out[a] = row_dot(cal->working[a], d);
	memcpy(ret_ft, out, sizeof(out));
}

/* Samples go through in blocks: the differences of a block are made
 * once into a small buffer (which also makes in-place output safe), then
 * each wanted row is a loop the compiler can vectorise. */
#define BLOCK 256

static void diff_block(const double *const gauge_v[6], size_t start, size_t len,
                       const double bias_v[6], double d[6][BLOCK])
{
	for (int g = 0; g < 6; g++) {
		const double *src = gauge_v[g] + start;
		const double b = bias_v ? bias_v[g] : 0.0;
		for (size_t i = 0; i < len; i++)
			d[g][i] = src[i] - b;
	}
}

static void row_block(const double r[6], double d[6][BLOCK], size_t len, double *out)
{
	for (size_t i = 0; i < len; i++)
		out[i] = r[0] * d[0][i] + r[1] * d[1][i] + r[2] * d[2][i] + r[3] * d[3][i] +
		         r[4] * d[4][i] + r[5] * d[5][i];
}

static bool gauges_ok(const double *const gauge_v[6], size_t n)
{
	if (n == 0)
		return true;
	if (!gauge_v)
		return false;
	for (int g = 0; g < 6; g++)
		if (!gauge_v[g])
			return false;
	return true;
}

int wb_atical_apply_array(const wb_atical *cal, const double *const gauge_v[6], size_t n,
                          const double bias_v[6], double *const ret_ft[6])
{
	double d[6][BLOCK];

	if (!cal || !gauges_ok(gauge_v, n) || (n > 0 && !ret_ft))
		return -EINVAL;
	for (size_t start = 0; start < n; start += BLOCK) {
		size_t len = n - start < BLOCK ? n - start : BLOCK;
		diff_block(gauge_v, start, len, bias_v, d);
		for (int a = 0; a < 6; a++)
			if (ret_ft[a])
				row_block(cal->working[a], d, len, ret_ft[a] + start);
	}
	return 0;
}

int wb_atical_apply_axis(const wb_atical *cal, unsigned axis, const double *const gauge_v[6],
                         size_t n, const double bias_v[6], double *ret_out)
{
	double *out[6] = { NULL };

	if (axis >= 6 || (n > 0 && !ret_out))
		return -EINVAL;
	out[axis] = ret_out;
	return wb_atical_apply_array(cal, gauge_v, n, bias_v, out);
}

int wb_atical_saturation_count(const wb_atical *cal, const double *const gauge_v[6], size_t n,
                               const double bias_v[6], double rail_lo_v, double rail_hi_v,
                               wb_atical_saturation *ret_saturation)
{
	wb_atical_saturation s = { 0 };
	double d[6][BLOCK], ft[BLOCK];
	unsigned char flags[BLOCK];

	if (!cal || !ret_saturation || !gauges_ok(gauge_v, n) || !isfinite(rail_lo_v) ||
	    !isfinite(rail_hi_v) || !(rail_lo_v < rail_hi_v))
		return -EINVAL;
	for (size_t start = 0; start < n; start += BLOCK) {
		size_t len = n - start < BLOCK ? n - start : BLOCK;
		memset(flags, 0, len);
		for (int g = 0; g < 6; g++) {
			const double *v = gauge_v[g] + start;
			for (size_t i = 0; i < len; i++)
				if (!(v[i] > rail_lo_v && v[i] < rail_hi_v))
					flags[i] |= 1;
		}
		diff_block(gauge_v, start, len, bias_v, d);
		for (int a = 0; a < 6; a++) {
			row_block(cal->user[a], d, len, ft);
			const double rated = cal->rated[a];
			for (size_t i = 0; i < len; i++)
				if (fabs(ft[i]) > rated)
					flags[i] |= 2;
		}
		for (size_t i = 0; i < len; i++) {
			s.rail += flags[i] & 1;
			s.overload += (flags[i] >> 1) & 1;
			s.samples += flags[i] != 0;
		}
	}
	*ret_saturation = s;
	return 0;
}
