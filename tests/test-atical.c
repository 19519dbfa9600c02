/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/atical: the golden FT90017.cal (values / scale, the 6.096 mm basic
 * offset, its UserAxis rows, rated loads); files generated here from
 * random known matrices in many units, versions 1.0 and 1.1, random basic
 * transforms and several Calibration elements, read back to 1e-9; the
 * transform convention against an independent construction and against
 * ATI's TTM() formula; the tool transform; applying the matrix; saturation
 * counts on crafted data; every kind of bad file with its line, element
 * and message.
 *
 * Random numbers come from a seeded generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atical.h"
#include "testutil.h"
#include "cal-template.h"

#define LBF_N 4.4482216152605
#define G0 9.80665

static char tmpdir[256];

/* ---- helpers --------------------------------------------------------- */

#define check_close(got, want, tol, ...) \
	do { \
		double g_ = (got), w_ = (want), t_ = (tol); \
		if (!(fabs(g_ - w_) <= t_)) { \
			print_error(__VA_ARGS__); \
			fail_msg(": got %.17g, want %.17g, |diff| %.3g > %.3g", g_, w_, \
			         fabs(g_ - w_), t_); \
		} \
	} while (0)

static double row_max(const double r[6])
{
	double m = 0;
	for (int i = 0; i < 6; i++)
		if (fabs(r[i]) > m)
			m = fabs(r[i]);
	return m;
}

/* |got - want| <= rel * (largest |want| of the row), row by row. */
static void check_matrix(double got[6][6], double want[6][6], double rel, const char *what)
{
	for (int a = 0; a < 6; a++) {
		double tol = rel * row_max(want[a]);
		for (int g = 0; g < 6; g++)
			check_close(got[a][g], want[a][g], tol, "%s [%d][%d]", what, a, g);
	}
}

static char *xstrdup(const char *s)
{
	char *d = strdup(s);
	assert_non_null(d);
	return d;
}

/* text with the single occurrence of old replaced by new (old must occur
 * exactly once, so that a case cannot silently test nothing). */
static char *replace(const char *text, const char *old, const char *new)
{
	const char *at = strstr(text, old);
	if (!at || strstr(at + 1, old))
		fail_msg("\"%s\" occurs %s in the template", old, at ? "twice" : "not");
	size_t lt = strlen(text), lo = strlen(old), ln = strlen(new);
	char *r = malloc(lt - lo + ln + 1);
	assert_non_null(r);
	memcpy(r, text, (size_t)(at - text));
	memcpy(r + (at - text), new, ln);
	memcpy(r + (at - text) + ln, at + lo, lt - (size_t)(at - text) - lo + 1);
	return r;
}

/* Line n (1-based) of text, with its newline, as a new string. */
static char *line_of(const char *text, unsigned n)
{
	const char *s = text;
	for (unsigned i = 1; i < n; i++) {
		s = strchr(s, '\n');
		assert_non_null(s);
		s++;
	}
	const char *e = strchr(s, '\n');
	size_t len = e ? (size_t)(e - s) + 1 : strlen(s);
	char *r = malloc(len + 1);
	assert_non_null(r);
	memcpy(r, s, len);
	r[len] = '\0';
	return r;
}

static wb_atical *parse_text(const char *text, unsigned index, wb_error *err)
{
	return wb_atical_parse(text, strlen(text), index, NULL, err);
}

static void write_file(const char *path, const char *text, size_t len)
{
	FILE *f = fopen(path, "wb");
	assert_non_null(f);
	assert_int_equal(fwrite(text, 1, len, f), len);
	assert_int_equal(fclose(f), 0);
}

/* ---- the reference convention, built independently ------------------ */

/* A = Rx(rx) · Ry(ry) · Rz(rz), the new frame's axes as columns. */
static void ref_rot(const double r_deg[3], double a[3][3])
{
	double r[3][3][3];
	for (int k = 0; k < 3; k++) {
		double s = sin(r_deg[k] * M_PI / 180), c = cos(r_deg[k] * M_PI / 180);
		memset(r[k], 0, sizeof(r[k]));
		int i = (k + 1) % 3, j = (k + 2) % 3;
		r[k][k][k] = 1;
		r[k][i][i] = c;
		r[k][j][j] = c;
		r[k][i][j] = -s;
		r[k][j][i] = s;
	}
	double t[3][3] = { { 0 } };
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			for (int k = 0; k < 3; k++)
				t[i][j] += r[0][i][k] * r[1][k][j];
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			a[i][j] = 0;
			for (int k = 0; k < 3; k++)
				a[i][j] += t[i][k] * r[2][k][j];
		}
}

static void cross(const double a[3], const double b[3], double r[3])
{
	r[0] = a[1] * b[2] - a[2] * b[1];
	r[1] = a[2] * b[0] - a[0] * b[2];
	r[2] = a[0] * b[1] - a[1] * b[0];
}

/* ft' of ft moved into frame t: F' = Aᵀ F, T' = Aᵀ (T − d × F). */
static void ref_forward(const wb_atical_transform *t, const double ft[6], double out[6])
{
	double a[3][3], dxf[3], tm[3];
	ref_rot(t->r_deg, a);
	cross(t->d_mm, ft, dxf);
	for (int i = 0; i < 3; i++)
		tm[i] = ft[3 + i] - dxf[i];
	for (int i = 0; i < 3; i++) {
		out[i] = a[0][i] * ft[0] + a[1][i] * ft[1] + a[2][i] * ft[2];
		out[3 + i] = a[0][i] * tm[0] + a[1][i] * tm[1] + a[2][i] * tm[2];
	}
}

/* The inverse: F = A F', T = A T' + d × F. */
static void ref_backward(const wb_atical_transform *t, const double ftp[6], double out[6])
{
	double a[3][3], f[3], dxf[3];
	ref_rot(t->r_deg, a);
	for (int i = 0; i < 3; i++)
		f[i] = a[i][0] * ftp[0] + a[i][1] * ftp[1] + a[i][2] * ftp[2];
	cross(t->d_mm, f, dxf);
	for (int i = 0; i < 3; i++) {
		out[i] = f[i];
		out[3 + i] = a[i][0] * ftp[3] + a[i][1] * ftp[4] + a[i][2] * ftp[5] + dxf[i];
	}
}

/* Column by column: what a transform does to a matrix. */
static void ref_matrix(void (*fn)(const wb_atical_transform *, const double *, double *),
                       const wb_atical_transform *t, double in[6][6], double out[6][6])
{
	for (int g = 0; g < 6; g++) {
		double col[6], r[6];
		for (int a = 0; a < 6; a++)
			col[a] = in[a][g];
		fn(t, col, r);
		for (int a = 0; a < 6; a++)
			out[a][g] = r[a];
	}
}

static void random_transform(wb_atical_transform *t, bool rotate, bool displace)
{
	for (int i = 0; i < 3; i++) {
		t->d_mm[i] = displace ? tu_uniform(-25, 25) : 0;
		t->r_deg[i] = rotate ? tu_uniform(-180, 180) : 0;
	}
}

/* ---- the golden file ------------------------------------------------- */

static const double golden_axis[6][6] = {
	{ 0.02925, -1.23063, -6.22303, 102.93815, 2.78030, -101.93068 },
	{ 6.56048, -120.04458, -3.46657, 58.81901, -2.64759, 61.14595 },
	{ 58.71772, 1.20517, 59.12667, 1.76199, 60.29935, 0.34828 },
	{ -0.56269, -0.03506, 18.36260, 0.40652, -19.08388, -0.00608 },
	{ -20.81417, -0.30385, 10.78255, 0.08519, 11.70203, 0.14362 },
	{ 0.35668, -9.86183, 0.69144, -10.20305, 0.26068, -10.56350 },
};
static const double golden_user[6][6] = {
	{ 0.00540, -0.22720, -1.14890, 19.00450, 0.51330, -18.81850 },
	{ 1.21120, -22.16270, -0.64000, 10.85920, -0.48880, 11.28880 },
	{ 10.84050, 0.22250, 10.91600, 0.32530, 11.13250, 0.06430 },
	{ 6.80088, -135.14012, 15.11076, 66.61858, -22.73872, 68.81022 },
	{ -21.58342, 1.07041, 18.16769, -115.76323, 8.98692, 114.86628 },
	{ 0.36930, -10.21070, 0.71590, -10.56400, 0.26990, -10.93720 },
};
#define GOLDEN_SCALE_F 5.41651440383645
#define GOLDEN_SCALE_T 0.965832440764422

static char *golden_path(void)
{
	const char *dir = getenv("WB_GOLDEN");
	static char path[1024];
	if (!dir)
		return NULL;
	snprintf(path, sizeof(path), "%s/run-wing8235-20hz/FT90017.cal", dir);
	return access(path, R_OK) == 0 ? path : NULL;
}

static wb_atical *golden(void)
{
	const char *path = golden_path();
	wb_error err;
	if (!path)
		return NULL;
	wb_atical *cal = wb_atical_read_file(path, 0, &err);
	if (!cal)
		fail_msg("golden: %s:%lu: %s: %s", path, (unsigned long)err.line, err.field,
		         err.message);
	return cal;
}

static void test_golden(void **state)
{
	(void)state;
	wb_atical *cal = golden();
	if (!cal) {
		skip();
		return;
	}
	const wb_atical_info *info = wb_atical_get_info(cal);
	assert_string_equal(info->serial, "FT90017");
	assert_string_equal(info->body_style, "Nano17");
	assert_string_equal(info->family, "DAQ");
	assert_string_equal(info->file_version, "1.1");
	assert_string_equal(info->part_number, "SI-25-0.25");
	assert_string_equal(info->cal_date, "3/5/2026");
	assert_string_equal(info->force_units, "N");
	assert_string_equal(info->torque_units, "N-mm");
	assert_string_equal(info->dist_units, "mm");
	assert_string_equal(info->angle_units, "degrees");
	assert_int_equal(info->index, 0);
	assert_int_equal(info->calibrations, 1);
	assert_true(info->user_axis_checked);
	assert_true(info->user_axis_worst >= 0 && info->user_axis_worst <= 1);

	/* basic matrix: values / scale */
	double b[6][6], want[6][6], c[6][6];
	wb_atical_basic_matrix(cal, b);
	for (int a = 0; a < 6; a++)
		for (int g = 0; g < 6; g++)
			want[a][g] = golden_axis[a][g] / (a < 3 ? GOLDEN_SCALE_F : GOLDEN_SCALE_T);
	check_matrix(b, want, 1e-15, "golden basic");

	/* working: Dz = 6.096 mm, so Tx += 6.096 Fy and Ty -= 6.096 Fx */
	for (int g = 0; g < 6; g++) {
		want[3][g] += 6.096 * want[1][g];
		want[4][g] -= 6.096 * want[0][g];
	}
	wb_atical_matrix(cal, c);
	check_matrix(c, want, 1e-14, "golden working");
	/* and the file's own UserAxis rows, printed to 5 decimals */
	for (int a = 0; a < 6; a++)
		for (int g = 0; g < 6; g++)
			check_close(c[a][g], golden_user[a][g],
			            1e-5 + 1e-6 * row_max(golden_user[a]),
			            "golden UserAxis [%d][%d]", a, g);

	double rated[6];
	wb_atical_rated(cal, rated);
	const double want_rated[6] = { 25, 25, 35, 250, 250, 250 };
	for (int a = 0; a < 6; a++)
		check_close(rated[a], want_rated[a], 0, "rated %d", a);

	wb_atical_transform t;
	wb_atical_basic_transform(cal, &t);
	check_close(t.d_mm[0], 0, 0, "Dx");
	check_close(t.d_mm[1], 0, 0, "Dy");
	check_close(t.d_mm[2], 6.096, 0, "Dz");
	for (int i = 0; i < 3; i++)
		check_close(t.r_deg[i], 0, 0, "R%d", i);
	wb_atical_tool_transform(cal, &t);
	for (int i = 0; i < 3; i++)
		assert_true(t.d_mm[i] == 0 && t.r_deg[i] == 0);

	/* the in-memory parser gives the same */
	FILE *f = fopen(golden_path(), "rb");
	assert_non_null(f);
	char buf[8192];
	size_t n = fread(buf, 1, sizeof(buf), f);
	fclose(f);
	wb_error err;
	wb_atical *cal2 = wb_atical_parse(buf, n, 0, NULL, &err);
	assert_non_null(cal2);
	double c2[6][6];
	wb_atical_matrix(cal2, c2);
	assert_memory_equal(c, c2, sizeof(c));
	wb_atical_free(cal2);
	assert_null(wb_atical_free(cal));
	assert_null(wb_atical_free(NULL));
}

/* ---- generated files ------------------------------------------------- */

struct gen_units {
	const char *force, *torque, *dist, *angle; /* angle NULL: no AngleUnits */
	double f_n, t_nmm, d_mm, a_deg;
};

static const struct gen_units gen_units[] = {
	{ "N", "N-mm", "mm", NULL, 1, 1, 1, 1 },
	{ "lbf", "lbf-in", "in", NULL, LBF_N, LBF_N * 25.4, 25.4, 1 },
	{ "kgf", "kgf-cm", "cm", "degrees", G0, G0 * 10, 10, 1 },
	{ "kg", "kg-cm", "m", "radians", G0, G0 * 10, 1000, 180 / M_PI },
	{ "kN", "kN-m", "m", NULL, 1000, 1e6, 1000, 1 },
	{ "g", "N-m", "ft", "deg", G0 / 1000, 1000, 304.8, 1 },
	{ "klbf", "lbf-ft", "in", "rad", 1000 * LBF_N, LBF_N * 25.4 * 12, 25.4, 180 / M_PI },
	{ "lb", "in-lb", "ft", NULL, LBF_N, LBF_N * 25.4, 304.8, 1 },
	{ "LBF", "LB-IN", "IN", "DEGREES", LBF_N, LBF_N * 25.4, 25.4, 1 },
	{ "n", "n-MM", "MM", NULL, 1, 1, 1, 1 },
	{ "N", "N-M", "cm", NULL, 1, 1000, 10, 1 },
	{ "kN", "kn-m", "mm", NULL, 1000, 1e6, 1, 1 },
	{ "gf", "KGF-CM", "mm", NULL, G0 / 1000, G0 * 10, 1, 1 },
};
#define N_GEN_UNITS (sizeof(gen_units) / sizeof(gen_units[0]))

struct gen_cal {
	const struct gen_units *u;
	double c[6][6];  /* the working matrix the file must give, N and N·mm per V */
	double rated[6]; /* N, N·mm */
	double scale[6];
	wb_atical_transform basic;
	bool shuffle;
	char part[32];
};

static void gen_random(struct gen_cal *gc, unsigned k)
{
	memset(gc, 0, sizeof(*gc));
	gc->u = &gen_units[tu_int(0, N_GEN_UNITS - 1)];
	for (int a = 0; a < 6; a++) {
		double size = a < 3 ? 20 : 150;
		for (int g = 0; g < 6; g++)
			gc->c[a][g] = size * tu_gauss();
		gc->rated[a] = a < 3 ? tu_uniform(10, 100) : tu_uniform(100, 1000);
	}
	gc->scale[0] = gc->scale[1] = gc->scale[2] = tu_loguniform(0.5, 20);
	gc->scale[3] = gc->scale[4] = gc->scale[5] = tu_loguniform(0.5, 20);
	random_transform(&gc->basic, tu_int(0, 2) != 0, tu_int(0, 3) != 0);
	gc->shuffle = tu_int(0, 1);
	snprintf(gc->part, sizeof(gc->part), "SI-%u-GEN", k);
}

static const char *const names[6] = { "Fx", "Fy", "Fz", "Tx", "Ty", "Tz" };

/* One Calibration element for gc; UserAxis rows when user. */
static void gen_calibration(FILE *f, const struct gen_cal *gc, bool user)
{
	const struct gen_units *u = gc->u;
	double b[6][6];
	int order[6] = { 0, 1, 2, 3, 4, 5 };

	ref_matrix(ref_backward, &gc->basic, (double(*)[6])gc->c, b);
	if (gc->shuffle)
		for (int i = 5; i > 0; i--) {
			int j = (int)tu_int(0, (unsigned)i), t = order[i];
			order[i] = order[j];
			order[j] = t;
		}
	fprintf(f,
	        "  <Calibration PartNumber=\"%s\" CalDate=\"1/2/2026\" ForceUnits=\"%s\" "
	        "TorqueUnits=\"%s\" DistUnits=\"%s\"",
	        gc->part, u->force, u->torque, u->dist);
	if (u->angle)
		fprintf(f, " AngleUnits=\"%s\"", u->angle);
	fprintf(f, " OutputMode=\"Ground Referenced Differential\" HWTempComp=\"False\">\n");
	for (int k = 0; k < 6; k++) {
		int a = order[k];
		double unit = a < 3 ? u->f_n : u->t_nmm;
		fprintf(f, "    <Axis Name=\"%s\" values=\"", names[a]);
		for (int g = 0; g < 6; g++)
			fprintf(f, " %.17g", b[a][g] / unit * gc->scale[a]);
		fprintf(f, " \" max=\"%.17g\" scale=\"%.17g\"/>\n", gc->rated[a] / unit,
		        gc->scale[a]);
	}
	fprintf(f,
	        "    <BasicTransform Dx=\"%.17g\" Dy=\"%.17g\" Dz=\"%.17g\" "
	        "Rx=\"%.17g\" Ry=\"%.17g\" Rz=\"%.17g\"/>\n",
	        gc->basic.d_mm[0] / u->d_mm, gc->basic.d_mm[1] / u->d_mm,
	        gc->basic.d_mm[2] / u->d_mm, gc->basic.r_deg[0] / u->a_deg,
	        gc->basic.r_deg[1] / u->a_deg, gc->basic.r_deg[2] / u->a_deg);
	fprintf(f, "    <BiasSlope values=\"0 0 0 0 0 0\"/>\n");
	if (user)
		for (int a = 0; a < 6; a++) {
			double unit = a < 3 ? u->f_n : u->t_nmm;
			/* as ATI prints them: five decimals */
			fprintf(f, "    <UserAxis Name=\"%s\" values=\"", names[a]);
			for (int g = 0; g < 6; g++)
				fprintf(f, " %10.5f", gc->c[a][g] / unit);
			fprintf(f, " \" max=\"%.17g\"/>\n", gc->rated[a] / unit);
		}
	fprintf(f, "  </Calibration>\n");
}

static char *gen_file(const struct gen_cal *gc, unsigned n, bool v11, unsigned id)
{
	static char path[512];
	snprintf(path, sizeof(path), "%s/gen-%u.cal", tmpdir, id);
	FILE *f = fopen(path, "w");
	assert_non_null(f);
	fprintf(f,
	        "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
	        "<!-- generated by test-atical -->\n"
	        "<FTSensor Serial=\"FT%05u\" BodyStyle=\"Nano17\" Family=\"DAQ\" "
	        "NumGages=\"6\" CalFileVersion=\"%s\">\n",
	        id, v11 ? "1.1" : "1.0");
	for (unsigned k = 0; k < n; k++)
		gen_calibration(f, &gc[k], v11);
	fprintf(f, "</FTSensor>\n");
	assert_int_equal(fclose(f), 0);
	return path;
}

static void check_generated(const wb_atical *cal, const struct gen_cal *gc, unsigned index,
                            unsigned n, bool v11, const char *what)
{
	const wb_atical_info *info = wb_atical_get_info(cal);
	double c[6][6], rated[6];
	wb_atical_transform t;

	assert_int_equal(info->index, index);
	assert_int_equal(info->calibrations, n);
	assert_string_equal(info->part_number, gc->part);
	assert_string_equal(info->force_units, gc->u->force);
	assert_string_equal(info->file_version, v11 ? "1.1" : "1.0");
	assert_int_equal(info->user_axis_checked, v11);
	wb_atical_matrix(cal, c);
	check_matrix(c, (double(*)[6])gc->c, 1e-9, what);
	wb_atical_rated(cal, rated);
	for (int a = 0; a < 6; a++)
		check_close(rated[a], gc->rated[a], 1e-12 * gc->rated[a], "%s rated %d", what, a);
	wb_atical_basic_transform(cal, &t);
	for (int i = 0; i < 3; i++) {
		check_close(t.d_mm[i], gc->basic.d_mm[i], 1e-12, "%s d %d", what, i);
		check_close(t.r_deg[i], gc->basic.r_deg[i], 1e-12, "%s r %d", what, i);
	}
}

static void test_generated(void **state)
{
	(void)state;
	for (unsigned iter = 0; iter < 60; iter++) {
		struct gen_cal gc;
		bool v11 = iter % 2;
		char what[64];
		gen_random(&gc, 0);
		const char *path = gen_file(&gc, 1, v11, iter);
		wb_error err;
		wb_atical *cal = wb_atical_read_file(path, 0, &err);
		if (!cal)
			fail_msg("generated %u (%s %s %s): %s:%lu: %s: %s", iter, gc.u->force,
			         gc.u->torque, gc.u->dist, path, (unsigned long)err.line, err.field,
			         err.message);
		snprintf(what, sizeof(what), "generated %u (%s, %s, %s)", iter, gc.u->force,
		         gc.u->torque, gc.u->dist);
		check_generated(cal, &gc, 0, 1, v11, what);
		wb_atical_free(cal);
	}
}

/* Every unit once, each alone in a file, with and without UserAxis. */
static void test_every_unit(void **state)
{
	(void)state;
	for (unsigned i = 0; i < N_GEN_UNITS; i++)
		for (int v11 = 0; v11 < 2; v11++) {
			struct gen_cal gc;
			char what[64];
			gen_random(&gc, i);
			gc.u = &gen_units[i];
			random_transform(&gc.basic, true, true);
			const char *path = gen_file(&gc, 1, v11, 1000 + i);
			wb_error err;
			wb_atical *cal = wb_atical_read_file(path, 0, &err);
			if (!cal)
				fail_msg("%s %s %s: %s:%lu: %s: %s", gc.u->force, gc.u->torque,
				         gc.u->dist, path, (unsigned long)err.line, err.field,
				         err.message);
			snprintf(what, sizeof(what), "%s, %s, %s", gc.u->force, gc.u->torque,
			         gc.u->dist);
			check_generated(cal, &gc, 0, 1, v11, what);
			wb_atical_free(cal);
		}
}

static void test_several_calibrations(void **state)
{
	(void)state;
	for (unsigned iter = 0; iter < 10; iter++) {
		struct gen_cal gc[4];
		unsigned n = tu_int(2, 4);
		bool v11 = tu_int(0, 1);
		for (unsigned k = 0; k < n; k++)
			gen_random(&gc[k], k);
		const char *path = gen_file(gc, n, v11, 2000 + iter);
		for (unsigned k = 0; k < n; k++) {
			wb_error err;
			char what[64];
			wb_atical *cal = wb_atical_read_file(path, k, &err);
			if (!cal)
				fail_msg("index %u: %s:%lu: %s: %s", k, path,
				         (unsigned long)err.line, err.field, err.message);
			snprintf(what, sizeof(what), "file %u index %u", iter, k);
			check_generated(cal, &gc[k], k, n, v11, what);
			wb_atical_free(cal);
		}
		wb_error err;
		errno = 0;
		assert_null(wb_atical_read_file(path, n, &err));
		assert_int_equal(errno, ERANGE);
		assert_int_equal(err.code, ERANGE);
		assert_int_equal(err.line, 0);
		assert_string_equal(err.field, "");
		char want[128];
		snprintf(want, sizeof(want),
		         "calibration index %u out of range: the file holds %u (index 0..%u)", n, n,
		         n - 1);
		assert_string_equal(err.message, want);
	}
}

/* ---- the transform --------------------------------------------------- */

static void mat_mul(double a[6][6], double b[6][6], double r[6][6])
{
	double t[6][6];
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++) {
			t[i][j] = 0;
			for (int k = 0; k < 6; k++)
				t[i][j] += a[i][k] * b[k][j];
		}
	memcpy(r, t, sizeof(t));
}

static void identity(double m[6][6])
{
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++)
			m[i][j] = i == j;
}

static void test_transform_convention(void **state)
{
	(void)state;
	double m[6][6], id[6][6], want[6][6];
	identity(id);

	/* against the independent construction, random transforms */
	for (int iter = 0; iter < 200; iter++) {
		wb_atical_transform t;
		random_transform(&t, true, true);
		assert_int_equal(wb_atical_transform_matrix(&t, m), 0);
		ref_matrix(ref_forward, &t, id, want);
		check_matrix(m, want, 1e-13, "transform matrix");
	}

	/* against ATI's TTM() (ftconfig.c): R and the torque rows literally */
	for (int iter = 0; iter < 50; iter++) {
		wb_atical_transform t;
		random_transform(&t, true, true);
		double sx = sin(t.r_deg[0] * M_PI / 180), cx = cos(t.r_deg[0] * M_PI / 180);
		double sy = sin(t.r_deg[1] * M_PI / 180), cy = cos(t.r_deg[1] * M_PI / 180);
		double sz = sin(t.r_deg[2] * M_PI / 180), cz = cos(t.r_deg[2] * M_PI / 180);
		double dx = t.d_mm[0], dy = t.d_mm[1], dz = t.d_mm[2];
		double r[3][3] = {
			{ cy * cz, sx * sy * cz + cx * sz, sx * sz - cx * sy * cz },
			{ -cy * sz, -sx * sy * sz + cx * cz, sx * cz + cx * sy * sz },
			{ sy, -sx * cy, cx * cy },
		};
		assert_int_equal(wb_atical_transform_matrix(&t, m), 0);
		for (int i = 0; i < 3; i++) {
			for (int j = 0; j < 3; j++) {
				check_close(m[i][j], r[i][j], 1e-14, "ATI R[%d][%d]", i, j);
				check_close(m[i + 3][j + 3], r[i][j], 1e-14, "ATI R[%d][%d]", i, j);
				check_close(m[i][j + 3], 0, 0, "upper right");
			}
			check_close(m[i + 3][0], r[i][2] * dy - r[i][1] * dz, 1e-12, "ATI [%d][0]",
			            i + 3);
			check_close(m[i + 3][1], r[i][0] * dz - r[i][2] * dx, 1e-12, "ATI [%d][1]",
			            i + 3);
			check_close(m[i + 3][2], r[i][1] * dx - r[i][0] * dy, 1e-12, "ATI [%d][2]",
			            i + 3);
		}
	}

	/* Rx = 90 then Rz = 90 (moving axes): the new x is the old z, so a
	 * force along z reads as Fx' = 1. Fixed-axes x-then-z would give
	 * Fy' instead. */
	wb_atical_transform t = { { 0, 0, 0 }, { 90, 0, 90 } };
	assert_int_equal(wb_atical_transform_matrix(&t, m), 0);
	const double fz[3] = { 0, 0, 1 };
	for (int i = 0; i < 3; i++) {
		double f = m[i][0] * fz[0] + m[i][1] * fz[1] + m[i][2] * fz[2];
		check_close(f, i == 0 ? 1 : 0, 0, "Rx=Rz=90: F'%d", i);
	}
	/* (Fx Fy Fz) -> (Fz, -Fx, -Fy), exactly */
	const double want_r[3][3] = { { 0, 0, 1 }, { -1, 0, 0 }, { 0, -1, 0 } };
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			check_close(m[i][j], want_r[i][j], 0, "Rx=Rz=90 [%d][%d]", i, j);

	/* bad values */
	wb_atical_transform bad = { { 0, (double)NAN, 0 }, { 0, 0, 0 } };
	double keep[6][6];
	memset(keep, 0x5a, sizeof(keep));
	memcpy(m, keep, sizeof(m));
	assert_int_equal(wb_atical_transform_matrix(&bad, m), -EINVAL);
	bad.d_mm[1] = 0;
	bad.r_deg[2] = (double)INFINITY;
	assert_int_equal(wb_atical_transform_matrix(&bad, m), -EINVAL);
	assert_memory_equal(m, keep, sizeof(m));
	assert_int_equal(wb_atical_transform_matrix(NULL, m), -EINVAL);
}

static void test_transform_inverse(void **state)
{
	(void)state;
	double id[6][6];
	identity(id);
	for (int iter = 0; iter < 200; iter++) {
		wb_atical_transform t, tz = { { 0 }, { 0 } }, ty = tz, tx = tz;
		double m[6][6], mx[6][6], my[6][6], mz[6][6], p[6][6];
		random_transform(&t, true, false);
		tx.r_deg[0] = -t.r_deg[0];
		ty.r_deg[1] = -t.r_deg[1];
		tz.r_deg[2] = -t.r_deg[2];
		assert_int_equal(wb_atical_transform_matrix(&t, m), 0);
		assert_int_equal(wb_atical_transform_matrix(&tx, mx), 0);
		assert_int_equal(wb_atical_transform_matrix(&ty, my), 0);
		assert_int_equal(wb_atical_transform_matrix(&tz, mz), 0);
		/* undo: z back first, then y, then x */
		mat_mul(mz, m, p);
		mat_mul(my, p, p);
		mat_mul(mx, p, p);
		check_matrix(p, id, 1e-14, "rotation then its inverse");

		/* a rotation is orthogonal: M Mᵀ = I */
		double mt[6][6];
		for (int i = 0; i < 6; i++)
			for (int j = 0; j < 6; j++)
				mt[i][j] = m[j][i];
		mat_mul(m, mt, p);
		check_matrix(p, id, 1e-14, "M Mᵀ");

		/* a displacement, then its opposite */
		wb_atical_transform d, md;
		random_transform(&d, false, true);
		md = d;
		for (int i = 0; i < 3; i++)
			md.d_mm[i] = -d.d_mm[i];
		assert_int_equal(wb_atical_transform_matrix(&d, m), 0);
		assert_int_equal(wb_atical_transform_matrix(&md, mx), 0);
		mat_mul(mx, m, p);
		check_matrix(p, id, 1e-13, "displacement then its opposite");

		/* a general transform and the reference inverse */
		random_transform(&t, true, true);
		assert_int_equal(wb_atical_transform_matrix(&t, m), 0);
		double inv[6][6];
		ref_matrix(ref_backward, &t, id, inv);
		mat_mul(inv, m, p);
		check_matrix(p, id, 1e-12, "transform then the reference inverse");
	}
	/* whole quarter turns are exact */
	for (int q = -8; q <= 8; q++) {
		wb_atical_transform t = { { 0 }, { 0, 0, 90.0 * q } };
		double m[6][6];
		assert_int_equal(wb_atical_transform_matrix(&t, m), 0);
		const double c[4] = { 1, 0, -1, 0 }, s[4] = { 0, 1, 0, -1 };
		int k = ((q % 4) + 4) % 4;
		check_close(m[0][0], c[k], 0, "cos %d", 90 * q);
		check_close(m[0][1], s[k], 0, "sin %d", 90 * q);
		check_close(m[1][0], -s[k], 0, "-sin %d", 90 * q);
	}
}

static void random_volts(double v[6], double size)
{
	for (int g = 0; g < 6; g++)
		v[g] = size * tu_uniform(-1, 1);
}

static void test_tool_transform(void **state)
{
	(void)state;
	wb_atical *cal = golden();
	if (!cal) {
		skip();
		return;
	}
	double basic_c[6][6];
	wb_atical_matrix(cal, basic_c);

	for (int iter = 0; iter < 100; iter++) {
		double v[6], bias[6], ft0[6], ft1[6];
		random_volts(v, 5);
		random_volts(bias, 0.5);
		assert_int_equal(wb_atical_set_tool_transform(cal, NULL), 0);
		wb_atical_apply(cal, v, bias, ft0);

		/* pure displacement: F unchanged, T' = T - d x F */
		wb_atical_transform t;
		random_transform(&t, false, true);
		assert_int_equal(wb_atical_set_tool_transform(cal, &t), 0);
		wb_atical_apply(cal, v, bias, ft1);
		double dxf[3];
		cross(t.d_mm, ft0, dxf);
		for (int i = 0; i < 3; i++) {
			check_close(ft1[i], ft0[i], 1e-12 * fabs(ft0[i]), "displaced F%d", i);
			check_close(ft1[3 + i], ft0[3 + i] - dxf[i],
			            1e-12 * (fabs(ft0[3 + i]) + fabs(dxf[i])), "displaced T%d", i);
		}

		/* 90° about z: Fx' = Fy, Fy' = -Fx (a force along x reads -y') */
		wb_atical_transform rz = { { 0 }, { 0, 0, 90 } };
		assert_int_equal(wb_atical_set_tool_transform(cal, &rz), 0);
		wb_atical_apply(cal, v, bias, ft1);
		const double want[6] = { ft0[1], -ft0[0], ft0[2], ft0[4], -ft0[3], ft0[5] };
		for (int i = 0; i < 6; i++)
			check_close(ft1[i], want[i], 1e-12 * row_max(ft0), "Rz=90 %d", i);

		/* general: on top of the basic transform */
		random_transform(&t, true, true);
		assert_int_equal(wb_atical_set_tool_transform(cal, &t), 0);
		double c[6][6], cw[6][6];
		wb_atical_matrix(cal, c);
		ref_matrix(ref_forward, &t, basic_c, cw);
		check_matrix(c, cw, 1e-12, "tool on top of basic");
		wb_atical_transform back;
		wb_atical_tool_transform(cal, &back);
		assert_memory_equal(&back, &t, sizeof(t));
	}

	/* replaces, does not add up; NULL removes; bad values change nothing */
	wb_atical_transform t = { { 1, 2, 3 }, { 10, 20, 30 } }, keep;
	double c1[6][6], c2[6][6];
	assert_int_equal(wb_atical_set_tool_transform(cal, &t), 0);
	wb_atical_matrix(cal, c1);
	assert_int_equal(wb_atical_set_tool_transform(cal, &t), 0);
	wb_atical_matrix(cal, c2);
	assert_memory_equal(c1, c2, sizeof(c1));
	wb_atical_transform bad = t;
	bad.r_deg[0] = (double)NAN;
	assert_int_equal(wb_atical_set_tool_transform(cal, &bad), -EINVAL);
	wb_atical_matrix(cal, c2);
	assert_memory_equal(c1, c2, sizeof(c1));
	wb_atical_tool_transform(cal, &keep);
	assert_memory_equal(&keep, &t, sizeof(t));
	assert_int_equal(wb_atical_set_tool_transform(cal, NULL), 0);
	wb_atical_matrix(cal, c2);
	assert_memory_equal(c2, basic_c, sizeof(c2));
	wb_atical_free(cal);
}

/* ---- applying -------------------------------------------------------- */

static void test_apply(void **state)
{
	(void)state;
	wb_atical *cal = golden();
	if (!cal) {
		skip();
		return;
	}
	wb_atical_transform t;
	random_transform(&t, true, true);
	assert_int_equal(wb_atical_set_tool_transform(cal, &t), 0);
	double c[6][6];
	wb_atical_matrix(cal, c);

	const size_t sizes[] = { 0, 1, 255, 256, 257, 1000 };
	for (size_t si = 0; si < sizeof(sizes) / sizeof(sizes[0]); si++) {
		size_t n = sizes[si];
		double *block = malloc((6 * n + 1) * sizeof(double));
		double *out = malloc((6 * n + 1) * sizeof(double));
		double *one = malloc((n + 1) * sizeof(double));
		assert_true(block && out && one);
		const double *gv[6];
		double *ov[6];
		for (int g = 0; g < 6; g++) {
			gv[g] = block + (size_t)g * n;
			ov[g] = out + (size_t)g * n;
		}
		for (size_t i = 0; i < 6 * n; i++)
			block[i] = tu_uniform(-10, 10);
		double bias[6];
		random_volts(bias, 1);

		assert_int_equal(wb_atical_apply_array(cal, gv, n, bias, ov), 0);
		for (size_t i = 0; i < n; i++) {
			double v[6], ft[6], want[6];
			for (int g = 0; g < 6; g++)
				v[g] = gv[g][i];
			wb_atical_apply(cal, v, bias, ft);
			for (int a = 0; a < 6; a++) {
				want[a] = 0;
				for (int g = 0; g < 6; g++)
					want[a] += c[a][g] * (v[g] - bias[g]);
			}
			for (int a = 0; a < 6; a++) {
				double tol = 1e-13 * (row_max(c[a]) * 20);
				check_close(ft[a], want[a], tol, "apply n=%zu i=%zu a=%d", n, i, a);
				check_close(ov[a][i], ft[a], tol, "array n=%zu i=%zu a=%d", n, i,
				            a);
			}
		}
		/* one axis, other outputs untouched */
		for (unsigned a = 0; a < 6; a++) {
			assert_int_equal(wb_atical_apply_axis(cal, a, gv, n, bias, one), 0);
			for (size_t i = 0; i < n; i++)
				check_close(one[i], ov[a][i], 0, "axis %u", a);
		}
		double *sel[6] = { NULL, NULL, one, NULL, NULL, NULL };
		assert_int_equal(wb_atical_apply_array(cal, gv, n, NULL, sel), 0);
		for (size_t i = 0; i < n; i++) {
			double v[6], ft[6];
			for (int g = 0; g < 6; g++)
				v[g] = gv[g][i];
			wb_atical_apply(cal, v, NULL, ft);
			check_close(one[i], ft[2], 1e-12 * row_max(c[2]) * 10, "no bias");
		}
		/* in place: outputs over the inputs */
		memcpy(out, block, 6 * n * sizeof(double));
		const double *ogv[6] = { ov[0], ov[1], ov[2], ov[3], ov[4], ov[5] };
		double *check = malloc((6 * n + 1) * sizeof(double));
		assert_non_null(check);
		double *cv[6];
		for (int g = 0; g < 6; g++)
			cv[g] = check + (size_t)g * n;
		assert_int_equal(wb_atical_apply_array(cal, gv, n, bias, cv), 0);
		assert_int_equal(wb_atical_apply_array(cal, ogv, n, bias, ov), 0);
		assert_memory_equal(out, check, 6 * n * sizeof(double));
		free(check);
		free(block);
		free(out);
		free(one);
	}

	/* one sample in place */
	double v[6] = { 1, 2, 3, 4, 5, 6 }, ft[6];
	wb_atical_apply(cal, v, NULL, ft);
	wb_atical_apply(cal, v, NULL, v);
	assert_memory_equal(v, ft, sizeof(v));

	/* bad calls */
	double x[4] = { 0 }, *o[6] = { x, x, x, x, x, x };
	const double *g6[6] = { x, x, x, NULL, x, x };
	assert_int_equal(wb_atical_apply_array(cal, g6, 4, NULL, o), -EINVAL);
	assert_int_equal(wb_atical_apply_array(cal, g6, 0, NULL, o), 0);
	g6[3] = x;
	assert_int_equal(wb_atical_apply_axis(cal, 6, g6, 4, NULL, x), -EINVAL);
	assert_int_equal(wb_atical_apply_axis(cal, 0, g6, 4, NULL, NULL), -EINVAL);
	assert_int_equal(wb_atical_apply_array(cal, NULL, 4, NULL, o), -EINVAL);

	assert_string_equal(wb_atical_axis_name(0), "Fx");
	assert_string_equal(wb_atical_axis_name(5), "Tz");
	assert_null(wb_atical_axis_name(6));
	wb_atical_free(cal);
}

/* ---- saturation ------------------------------------------------------ */

/* A file whose matrix is diag(0.5 N/V x3, 5 N·mm/V x3), rated 6 N and
 * 60 N·mm, and no offset: every product below is exact. */
static wb_atical *diagonal_cal(void)
{
	struct gen_cal gc;
	gen_random(&gc, 0);
	gc.u = &gen_units[0];
	memset(gc.c, 0, sizeof(gc.c));
	for (int a = 0; a < 6; a++) {
		gc.c[a][a] = a < 3 ? 0.5 : 5;
		gc.rated[a] = a < 3 ? 6 : 60;
		gc.scale[a] = 1;
	}
	memset(&gc.basic, 0, sizeof(gc.basic));
	const char *path = gen_file(&gc, 1, true, 3000);
	wb_error err;
	wb_atical *cal = wb_atical_read_file(path, 0, &err);
	if (!cal)
		fail_msg("%s:%lu: %s: %s", path, (unsigned long)err.line, err.field, err.message);
	return cal;
}

static void test_saturation(void **state)
{
	(void)state;
	wb_atical *cal = diagonal_cal();
	enum { N = 10 };
	double v[6][N] = { { 0 } };
	const double bias[6] = { 0, 3, 0, 0, 0, -5 };
	v[0][1] = 10;          /* at the rail: rail */
	v[1][2] = 9.9999;      /* below it, F = 3.49995: nothing */
	v[2][3] = -10;         /* at the low rail: rail */
	v[3][4] = -10.5;       /* beyond it, T = -52.5: rail */
	v[4][5] = (double)NAN; /* no number: rail */
	v[5][6] = 8;           /* T = 5 (8 + 5) = 65 > 60: overload */
	v[5][7] = 7;           /* T = 60 exactly: nothing */
	v[5][8] = 10;          /* rail and T = 75: both, counted once */
	v[1][9] = -9.5;        /* F = 0.5 (-9.5 - 3) = -6.25: overload */
	const double *gv[6] = { v[0], v[1], v[2], v[3], v[4], v[5] };
	wb_atical_saturation s;
	assert_int_equal(wb_atical_saturation_count(cal, gv, N, bias, -10, 10, &s), 0);
	assert_int_equal(s.rail, 5);
	assert_int_equal(s.overload, 3);
	assert_int_equal(s.samples, 7);

	/* without the bias, sample 6 is T = 40 and 9 is F = -4.75 */
	assert_int_equal(wb_atical_saturation_count(cal, gv, N, NULL, -10, 10, &s), 0);
	assert_int_equal(s.rail, 5);
	assert_int_equal(s.overload, 0); /* sample 8: T = 5 * 10 = 50 */
	assert_int_equal(s.samples, 5);

	/* a tool offset does not change what the transducer carries */
	wb_atical_transform far = { { 0, 0, 500 }, { 0, 0, 45 } };
	assert_int_equal(wb_atical_set_tool_transform(cal, &far), 0);
	assert_int_equal(wb_atical_saturation_count(cal, gv, N, bias, -10, 10, &s), 0);
	assert_int_equal(s.samples, 7);

	/* bad calls leave ret alone */
	wb_atical_saturation keep;
	memset(&keep, 0x5a, sizeof(keep));
	s = keep;
	assert_int_equal(wb_atical_saturation_count(cal, gv, N, bias, 10, -10, &s), -EINVAL);
	assert_int_equal(wb_atical_saturation_count(cal, gv, N, bias, -10, (double)NAN, &s),
	                 -EINVAL);
	assert_int_equal(wb_atical_saturation_count(cal, NULL, N, bias, -10, 10, &s), -EINVAL);
	assert_int_equal(wb_atical_saturation_count(cal, gv, N, bias, -10, 10, NULL), -EINVAL);
	assert_memory_equal(&s, &keep, sizeof(s));
	assert_int_equal(wb_atical_saturation_count(cal, gv, 0, bias, -10, 10, &s), 0);
	assert_int_equal(s.samples, 0);
	wb_atical_free(cal);

	/* many samples, across block edges, against a plain count */
	cal = golden();
	if (!cal)
		return;
	size_t n = 3001;
	double *block = malloc(6 * n * sizeof(double));
	assert_non_null(block);
	for (size_t i = 0; i < 6 * n; i++)
		block[i] = tu_uniform(-10.5, 10.5) * (tu_int(0, 9) ? 0.05 : 1);
	const double *bg[6];
	for (int g = 0; g < 6; g++)
		bg[g] = block + (size_t)g * n;
	double rated[6], c[6][6], b2[6];
	random_volts(b2, 0.1);
	wb_atical_rated(cal, rated);
	wb_atical_matrix(cal, c);
	size_t rail = 0, over = 0, both = 0;
	for (size_t i = 0; i < n; i++) {
		bool r = false, o = false;
		for (int g = 0; g < 6; g++)
			r |= fabs(bg[g][i]) >= 10;
		for (int a = 0; a < 6; a++) {
			double f = 0;
			for (int g = 0; g < 6; g++)
				f += c[a][g] * (bg[g][i] - b2[g]);
			o |= fabs(f) > rated[a];
		}
		rail += r, over += o, both += r || o;
	}
	assert_int_equal(wb_atical_saturation_count(cal, bg, n, b2, -10, 10, &s), 0);
	assert_int_equal(s.rail, rail);
	assert_int_equal(s.overload, over);
	assert_int_equal(s.samples, both);
	assert_true(rail > 0 && over > 0 && both < n);
	free(block);
	wb_atical_free(cal);
}

/* ---- bad files ------------------------------------------------------- */

/* The golden file's content, with known line numbers. */
#define template wb_test_cal_template

struct bad_case {
	const char *what;
	/* text: the template with old replaced by new (NULL old: new is the
	 * whole text; old a line number "#n": that line replaced) */
	const char *old, *new;
	int error;
	unsigned long line;
	const char *element;
	const char *message; /* exact, or a prefix when it ends in '*' */
};

static const struct bad_case bad_cases[] = {
	{ "five values", "60.29935    0.34828 ", "60.29935 ", EBADMSG, 6, "Axis Fz",
	  "5 values, expected 6" },
	{ "seven values", "60.29935    0.34828 ", "60.29935    0.34828 1.5", EBADMSG, 6, "Axis Fz",
	  "7 values, expected 6" },
	{ "no values",
	  "values=\"   -0.56269   -0.03506   18.36260    0.40652  -19.08388   -0.00608 \"",
	  "values=\"  \"", EBADMSG, 7, "Axis Tx", "0 values, expected 6" },
	{ "not a number", "18.36260", "18.3626O", EBADMSG, 7, "Axis Tx",
	  "value 3 (G2) is not a number: \"18.3626O\"" },
	{ "decimal comma", "11.70203", "11,70203", EBADMSG, 8, "Axis Ty",
	  "value 5 (G4) is not a number: \"11,70203\"" },
	{ "nan", "-10.56350 \" max", "nan \" max", EBADMSG, 9, "Axis Tz",
	  "value 6 (G5) is not finite: \"nan\"" },
	{ "overflow", "0.02925", "1e999", EBADMSG, 4, "Axis Fx",
	  "value 1 (G0) is out of range: \"1e999\"" },
	{ "long token", "0.02925", "0.0292500000000000000000000000000000000000001x", EBADMSG, 4,
	  "Axis Fx", "value 1 (G0) is not a number: \"0.0292500000000000000000...\"" },
	/* U+009B, CSI of the C1 controls, is allowed in XML 1.0 */
	{ "unprintable", "0.02925",
	  "0.0\xc2\x9b"
	  "2J",
	  EBADMSG, 4, "Axis Fx", "value 1 (G0) is not a number: \"0.0??2J\"" },
	{ "control character", "0.02925", "0.0\x1b[2J", EBADMSG, 4, "",
	  "invalid XML: not well-formed (invalid token) at column *" },
	{ "no Axis Tz", "#9", "", EBADMSG, 3, "Calibration", "no Axis Tz (5 of 6 Axis rows)" },
	{ "no Axis Fx", "#4", "", EBADMSG, 3, "Calibration", "no Axis Fx (5 of 6 Axis rows)" },
	{ "no BasicTransform", "#10", "", EBADMSG, 3, "Calibration", "no BasicTransform" },
	{ "second BasicTransform", "#10",
	  "    <BasicTransform Dx=\"0\" Dy=\"0\" Dz=\"6.096\" Rx=\"0\" Ry=\"0\" Rz=\"0\"/>\n"
	  "    <BasicTransform Dx=\"0\" Dy=\"0\" Dz=\"6.096\" Rx=\"0\" Ry=\"0\" Rz=\"0\"/>\n",
	  EBADMSG, 11, "BasicTransform", "second BasicTransform; the first is on line 10" },
	{ "no scale", "61.14595 \" max=\"25\" scale=\"5.41651440383645\"", "61.14595 \" max=\"25\"",
	  EBADMSG, 5, "Axis Fy", "missing attribute scale" },
	{ "no max", "61.14595 \" max=\"25\"", "61.14595 \"", EBADMSG, 5, "Axis Fy",
	  "missing attribute max" },
	{ "no values attribute", "<Axis Name=\"Fy\" values=", "<Axis Name=\"Fy\" valuez=", EBADMSG,
	  5, "Axis Fy", "missing attribute values" },
	{ "no Name", "<Axis Name=\"Fy\"", "<Axis", EBADMSG, 5, "Axis", "missing attribute Name" },
	{ "no NumGages", " NumGages=\"6\"", "", EBADMSG, 2, "FTSensor",
	  "missing attribute NumGages" },
	{ "no Serial", "Serial=\"FT90017\" ", "", EBADMSG, 2, "FTSensor",
	  "missing attribute Serial" },
	{ "no ForceUnits", " ForceUnits=\"N\"", "", EBADMSG, 3, "Calibration",
	  "missing attribute ForceUnits" },
	{ "no DistUnits", " DistUnits=\"mm\"", "", EBADMSG, 3, "Calibration",
	  "missing attribute DistUnits" },
	{ "no CalDate", " CalDate=\"3/5/2026\"", "", EBADMSG, 3, "Calibration",
	  "missing attribute CalDate" },
	{ "no Dz", " Dz=\"6.096\"", "", EBADMSG, 10, "BasicTransform", "missing attribute Dz" },
	{ "bad Rz", "Rz=\"0\"", "Rz=\"zero\"", EBADMSG, 10, "BasicTransform",
	  "Rz is not a number: \"zero\"" },
	{ "duplicate axis", "<Axis Name=\"Fz\"", "<Axis Name=\"Fx\"", EBADMSG, 6, "Axis Fx",
	  "second Axis Fx; the first is on line 4" },
	{ "duplicate UserAxis", "<UserAxis Name=\"Ty\"", "<UserAxis Name=\"Tx\"", EBADMSG, 15,
	  "UserAxis Tx", "second UserAxis Tx; the first is on line 14" },
	{ "unknown axis", "<Axis Name=\"Fz\"", "<Axis Name=\"Fq\"", EBADMSG, 6, "Axis Fq",
	  "name \"Fq\" is not one of Fx Fy Fz Tx Ty Tz" },
	{ "lower-case axis", "<Axis Name=\"Tx\"", "<Axis Name=\"tx\"", EBADMSG, 7, "Axis tx",
	  "name \"tx\" is not one of Fx Fy Fz Tx Ty Tz" },
	{ "unknown force units", "ForceUnits=\"N\"", "ForceUnits=\"mN\"", EBADMSG, 3, "Calibration",
	  "unknown ForceUnits \"mN\" (known: lbf lb klbf klb N kN kgf kg gf g)" },
	{ "unknown torque units", "TorqueUnits=\"N-mm\"", "TorqueUnits=\"N-cm\"", EBADMSG, 3,
	  "Calibration", "unknown TorqueUnits \"N-cm\" *" },
	{ "torque units without their hyphen", "TorqueUnits=\"N-mm\"", "TorqueUnits=\"Nmm\"",
	  EBADMSG, 3, "Calibration", "unknown TorqueUnits \"Nmm\" *" },
	{ "a NaN range", "0.34828 \" max=\"35\"", "0.34828 \" max=\"nan(0x7)\"", EBADMSG, 6,
	  "Axis Fz", "max is not finite: \"nan(0x7)\"" },
	{ "unknown length units", "DistUnits=\"mm\"", "DistUnits=\"yd\"", EBADMSG, 3, "Calibration",
	  "unknown DistUnits \"yd\" (known: in ft m cm mm)" },
	{ "unknown angle units", "DistUnits=\"mm\"", "DistUnits=\"mm\" AngleUnits=\"grad\"",
	  EBADMSG, 3, "Calibration", "unknown AngleUnits \"grad\" *" },
	{ "scale zero", "-101.93068 \" max=\"25\" scale=\"5.41651440383645\"",
	  "-101.93068 \" max=\"25\" scale=\"0.0\"", EBADMSG, 4, "Axis Fx", "scale is zero" },
	{ "max negative", "-10.56350 \" max=\"250\" scale", "-10.56350 \" max=\"-250\" scale",
	  EBADMSG, 9, "Axis Tz", "max (the rated load) is -250, expected more than 0" },
	{ "NumGages 7", "NumGages=\"6\"", "NumGages=\"7\"", EBADMSG, 2, "FTSensor",
	  "NumGages is 7, expected 6 (a six-gauge transducer)" },
	{ "NumGages text", "NumGages=\"6\"", "NumGages=\"six\"", EBADMSG, 2, "FTSensor",
	  "NumGages is not a number: \"six\"" },
	{ "UserAxis mismatch", "-115.76323", "-115.86323", EBADMSG, 15, "UserAxis Ty",
	  "value 4 (G3) is -115.86323, the Axis rows and the BasicTransform give *" },
	{ "UserAxis, other offset", "Dz=\"6.096\"", "Dz=\"6.0\"", EBADMSG, 14, "UserAxis Tx",
	  "value 1 (G0) is 6.80088, the Axis rows and the BasicTransform give *" },
	{ "UserAxis, offset sign", "Dz=\"6.096\"", "Dz=\"-6.096\"", EBADMSG, 14, "UserAxis Tx",
	  "*" },
	{ "UserAxis, other units", "TorqueUnits=\"N-mm\"", "TorqueUnits=\"N-m\"", EBADMSG, 14,
	  "UserAxis Tx", "*" },
	{ "UserAxis Tz missing", "#16", "", EBADMSG, 3, "Calibration",
	  "no UserAxis Tz (5 of 6 UserAxis rows; a version 1.1 file has six, 1.0 none)" },
	{ "UserAxis five values", "0.26990  -10.93720 ", "0.26990 ", EBADMSG, 16, "UserAxis Tz",
	  "5 values, expected 6" },
	{ "wrong root", "<FTSensor ", "<Sensor ", EBADMSG, 2, "Sensor",
	  "root element is <Sensor>, expected <FTSensor>: not an ATI calibration file" },
	{ "not XML", NULL, "t_s,sg0,sg1\n0,1,2\n", EBADMSG, 1, "",
	  "invalid XML: syntax error at column 1" },
	{ "binary", NULL,
	  "\x7f"
	  "ELF\x02\x01",
	  EBADMSG, 1, "", "invalid XML: *" },
	{ "empty", NULL, "", EBADMSG, 0, "", "empty file" },
	{ "blank", NULL, "\n\n  \n", EBADMSG, 4, "",
	  "invalid XML: no element found at column 1 "
	  "(the file is cut short?)" },
	{ "entity", "<FTSensor ", "<!DOCTYPE FTSensor [ <!ENTITY a \"aaaaaaaaaa\"> ]>\n<FTSensor ",
	  EBADMSG, 2, "", "the DTD declares entity \"a\"; a calibration file has none" },
	{ "no Calibration", NULL,
	  "<?xml version=\"1.0\"?>\n<FTSensor Serial=\"1\" BodyStyle=\"Nano17\" Family=\"DAQ\"\n"
	  "    NumGages=\"6\">\n  <Other/>\n</FTSensor>\n",
	  EBADMSG, 2, "FTSensor", "no Calibration element" },
	{ "mismatched tag", "</Calibration>", "</Calibrat>", EBADMSG, 17, "",
	  "invalid XML: mismatched tag at column 5" },
};

static char *bad_text(const struct bad_case *c)
{
	if (!c->old)
		return xstrdup(c->new);
	if (c->old[0] == '#') {
		char *line = line_of(template, (unsigned)atoi(c->old + 1));
		char *r = replace(template, line, c->new);
		free(line);
		return r;
	}
	return replace(template, c->old, c->new);
}

static void check_message(const char *what, const char *got, const char *want)
{
	size_t n = strlen(want);
	if (n && want[n - 1] == '*') {
		if (strncmp(got, want, n - 1) != 0)
			fail_msg("%s: message \"%s\", want \"%s\"", what, got, want);
	} else if (strcmp(got, want) != 0) {
		fail_msg("%s: message \"%s\", want \"%s\"", what, got, want);
	}
}

static void test_template_is_good(void **state)
{
	(void)state;
	wb_error err;
	memset(&err, 0x5a, sizeof(err));
	wb_error keep = err;
	wb_atical *cal = parse_text(template, 0, &err);
	if (!cal)
		fail_msg("template: %lu: %s: %s", (unsigned long)err.line, err.field, err.message);
	/* untouched on success */
	assert_memory_equal(&err, &keep, sizeof(err));
	wb_atical *g = golden();
	if (g) {
		double a[6][6], b[6][6];
		wb_atical_matrix(cal, a);
		wb_atical_matrix(g, b);
		assert_memory_equal(a, b, sizeof(a));
		wb_atical_free(g);
	}
	wb_atical_free(cal);

	/* a UserAxis value a little off, within the tolerance, passes */
	char *t = replace(template, "-115.76323", "-115.76823");
	cal = parse_text(t, 0, &err);
	assert_non_null(cal);
	assert_true(wb_atical_get_info(cal)->user_axis_checked);
	assert_true(wb_atical_get_info(cal)->user_axis_worst > 0.3);
	wb_atical_free(cal);
	free(t);

	/* version 1.0: no UserAxis, no check */
	char *t2 = xstrdup(template);
	for (unsigned l = 11; l <= 16; l++) {
		char *line = line_of(template, l);
		char *n = replace(t2, line, "");
		free(t2);
		free(line);
		t2 = n;
	}
	t = replace(t2, "CalFileVersion=\"1.1\"", "CalFileVersion=\"1.0\"");
	cal = parse_text(t, 0, &err);
	assert_non_null(cal);
	assert_false(wb_atical_get_info(cal)->user_axis_checked);
	assert_string_equal(wb_atical_get_info(cal)->file_version, "1.0");
	wb_atical_free(cal);
	free(t);
	/* a version of another form, or another major version: refused */
	{
		static const char *const bad[] = { ".", "", "1.", "1.x", "2.0", "1.1.1", "01.1" };
		for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
			char want[64];
			snprintf(want, sizeof(want), "CalFileVersion=\"%s\"", bad[i]);
			char *v = replace(template, "CalFileVersion=\"1.1\"", want);
			wb_error ve;
			wb_atical *c = parse_text(v, 0, &ve);
			if (c)
				fail_msg("CalFileVersion \"%s\" was accepted", bad[i]);
			assert_non_null(strstr(ve.message, "CalFileVersion"));
			free(v);
		}
	}
	/* and no CalFileVersion at all */
	t = replace(t2, " CalFileVersion=\"1.1\"", "");
	cal = parse_text(t, 0, &err);
	assert_non_null(cal);
	assert_string_equal(wb_atical_get_info(cal)->file_version, "");
	wb_atical_free(cal);
	free(t);
	free(t2);

	/* rows in another order, extra elements and attributes, comments,
	 * CRLF line ends, tabs between the numbers */
	t = replace(template, "    <Axis Name=\"Fx\"",
	            "    <Thermistor value=\"0\"/><!-- x -->\n    <Axis Extra=\"1\" Name=\"Fx\"");
	t2 = replace(t, "    0.35668   -9.86183", "\t0.35668\t-9.86183");
	cal = parse_text(t2, 0, &err);
	if (!cal)
		fail_msg("extras: %lu: %s: %s", (unsigned long)err.line, err.field, err.message);
	wb_atical_free(cal);
	free(t);
	free(t2);
	char crlf[sizeof(template) * 2];
	size_t n = 0;
	for (const char *s = template; *s; s++) {
		if (*s == '\n')
			crlf[n++] = '\r';
		crlf[n++] = *s;
	}
	cal = wb_atical_parse(crlf, n, 0, NULL, &err);
	assert_non_null(cal);
	wb_atical_free(cal);
	char *line4 = line_of(template, 4), *line9 = line_of(template, 9);
	t = replace(template, line4, "@4\n");
	t2 = replace(t, line9, line4);
	free(t);
	t = replace(t2, "@4\n", line9);
	cal = parse_text(t, 0, &err);
	assert_non_null(cal);
	double a[6][6], b[6][6];
	wb_atical_matrix(cal, a);
	wb_atical *cal0 = parse_text(template, 0, &err);
	wb_atical_matrix(cal0, b);
	assert_memory_equal(a, b, sizeof(a));
	wb_atical_free(cal0);
	wb_atical_free(cal);
	free(t);
	free(t2);
	free(line4);
	free(line9);
}

static void test_bad_files(void **state)
{
	(void)state;
	for (size_t i = 0; i < sizeof(bad_cases) / sizeof(bad_cases[0]); i++) {
		const struct bad_case *c = &bad_cases[i];
		char *text = bad_text(c);
		wb_error err;
		memset(&err, 0, sizeof(err));
		errno = 0;
		wb_atical *cal = parse_text(text, 0, &err);
		if (cal)
			fail_msg("%s: accepted", c->what);
		if (errno != c->error || err.code != c->error)
			fail_msg("%s: errno %d, err.code %d, want %d (%s)", c->what, errno,
			         err.code, c->error, err.message);
		if (c->line && err.line != c->line)
			fail_msg("%s: line %lu, want %lu (%s)", c->what, err.line, c->line,
			         err.message);
		if (strcmp(err.field, c->element) != 0)
			fail_msg("%s: element \"%s\", want \"%s\"", c->what, err.field, c->element);
		check_message(c->what, err.message, c->message);
		free(text);
	}

	/* wrong root, consistently */
	char *t1 = replace(template, "<FTSensor ", "<Sensor ");
	char *t2 = replace(t1, "</FTSensor>", "</Sensor>");
	wb_error err;
	assert_null(parse_text(t2, 0, &err));
	assert_int_equal(err.line, 2);
	assert_string_equal(err.field, "Sensor");
	assert_string_equal(err.message,
	                    "root element is <Sensor>, expected <FTSensor>: not an ATI calibration file");
	free(t1);
	free(t2);

	/* the index, past the one Calibration */
	errno = 0;
	assert_null(parse_text(template, 1, &err));
	assert_int_equal(errno, ERANGE);
	assert_int_equal(err.code, ERANGE);
	assert_int_equal(err.line, 0);
	assert_string_equal(err.message,
	                    "calibration index 1 out of range: the file holds 1 (index 0..0)");

	/* a broken Calibration that is not chosen is not read */
	size_t cal_len = strstr(template, "</Calibration>\n") + strlen("</Calibration>\n") -
	                 strstr(template, "  <Calibration ");
	char *block = strndup(strstr(template, "  <Calibration "), cal_len);
	char *broken = replace(block, "60.29935    0.34828 ", "60.29935 ");
	char *joined = malloc(strlen(template) + strlen(broken) + 1);
	assert_non_null(joined);
	char *end = strstr(template, "</FTSensor>");
	sprintf(joined, "%.*s%s</FTSensor>\n", (int)(end - template), template, broken);
	wb_atical *cal = parse_text(joined, 0, &err);
	assert_non_null(cal);
	assert_int_equal(wb_atical_get_info(cal)->calibrations, 2);
	wb_atical_free(cal);
	assert_null(parse_text(joined, 1, &err));
	assert_int_equal(err.line, 21);
	assert_string_equal(err.field, "Axis Fz");
	assert_string_equal(err.message, "5 values, expected 6");
	free(joined);
	free(broken);
	free(block);

	/* cut short inside a tag: where that tag starts */
	size_t at = (size_t)(strstr(template, "-0.00608") - template) + 5;
	assert_null(wb_atical_parse(template, at, 0, NULL, &err));
	assert_int_equal(err.line, 7);
	assert_string_equal(err.field, "");
	assert_string_equal(err.message,
	                    "invalid XML: unclosed token at column 5 (the file is cut short?)");
	/* cut short between tags */
	at = (size_t)(strstr(template, "    <UserAxis Name=\"Fx\"") - template);
	assert_null(wb_atical_parse(template, at, 0, NULL, &err));
	check_message("cut between tags", err.message, "invalid XML: *");
	assert_non_null(strstr(err.message, "(the file is cut short?)"));

	/* every cut of the file short of its end is refused as XML */
	size_t len = strlen(template);
	for (size_t cut = 0; cut + 1 < len; cut += 1 + cut % 7) {
		errno = 0;
		cal = wb_atical_parse(template, cut, 0, NULL, &err);
		if (cal)
			fail_msg("cut at %zu: accepted", cut);
		assert_int_equal(errno, EBADMSG);
		assert_int_equal(err.code, EBADMSG);
		if (cut > 0 && strncmp(err.message, "invalid XML: ", 13) != 0)
			fail_msg("cut at %zu: %s", cut, err.message);
		unsigned long lines = 1;
		for (size_t k = 0; k < cut; k++)
			lines += template[k] == '\n';
		if (cut > 0 && (err.line < 1 || err.line > lines))
			fail_msg("cut at %zu: line %lu of %lu", cut, err.line, lines);
	}

	/* too large */
	size_t big = WB_ATICAL_MAX_BYTES + 1;
	char *huge = malloc(big);
	assert_non_null(huge);
	memset(huge, ' ', big);
	assert_null(wb_atical_parse(huge, big, 0, NULL, &err));
	assert_int_equal(err.code, EBADMSG);
	check_message("huge", err.message, "4194305 bytes: too large*");
	free(huge);

	/* a NUL inside */
	char nul[] = "<?xml version=\"1.0\"?>\n<FTSensor\0 Serial=\"x\"/>";
	assert_null(wb_atical_parse(nul, sizeof(nul) - 1, 0, NULL, &err));
	assert_int_equal(err.code, EBADMSG);
	assert_int_equal(err.line, 2);
}

static void test_read_errors(void **state)
{
	(void)state;
	wb_error err;
	char path[512];

	snprintf(path, sizeof(path), "%s/missing.cal", tmpdir);
	errno = 0;
	assert_null(wb_atical_read_file(path, 0, &err));
	assert_int_equal(errno, ENOENT);
	assert_int_equal(err.code, ENOENT);
	assert_int_equal(err.line, 0);
	assert_string_equal(err.field, "");
	assert_string_equal(err.message, strerror(ENOENT));

	errno = 0;
	assert_null(wb_atical_read_file(tmpdir, 0, &err));
	assert_int_equal(errno, EISDIR);
	assert_int_equal(err.code, EISDIR);

	/* NULL err is fine */
	assert_null(wb_atical_read_file(path, 0, NULL));
	assert_null(wb_atical_parse("", 0, 0, NULL, NULL));
	assert_int_equal(errno, EBADMSG);

	/* a file with a bad row, from disk */
	char *t = replace(template, "60.29935    0.34828 ", "60.29935 ");
	snprintf(path, sizeof(path), "%s/five.cal", tmpdir);
	write_file(path, t, strlen(t));
	free(t);
	assert_null(wb_atical_read_file(path, 0, &err));
	assert_int_equal(err.line, 6);

	/* larger than allowed, from disk */
	snprintf(path, sizeof(path), "%s/big.cal", tmpdir);
	FILE *f = fopen(path, "w");
	assert_non_null(f);
	for (size_t i = 0; i <= WB_ATICAL_MAX_BYTES / 64; i++)
		fputs("                                                               \n", f);
	fclose(f);
	assert_null(wb_atical_read_file(path, 0, &err));
	assert_int_equal(err.code, EFBIG);
	assert_int_equal(err.kind, WB_ERROR_INPUT);
	check_message("big file", err.message, "larger than 4 MiB*");
}

/* The text the file's name goes with: a parse of memory names it as told. */
static wb_atical *parse_named(const char *text, unsigned index, const char *name, wb_error *err)
{
	return wb_atical_parse(text, strlen(text), index, name, err);
}

static void test_error_format(void **state)
{
	(void)state;
	wb_error err;
	char *t = replace(template, "60.29935    0.34828 ", "60.29935 ");
	char buf[512];
	assert_null(parse_named(t, 0, "FT90017.cal", &err));
	free(t);
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "FT90017.cal:6: Axis Fz: 5 values, expected 6");
	assert_int_equal(err.kind, WB_ERROR_INPUT);

	assert_null(wb_atical_read_file("/nonexistent/x.cal", 0, &err));
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf, "/nonexistent/x.cal: No such file or directory");

	assert_null(parse_named("<a", 0, "a.cal", &err));
	wb_error_format(&err, buf, sizeof(buf));
	check_message("format", buf, "a.cal:1: invalid XML: *");

	assert_null(parse_named(template, 3, "a.cal", &err));
	wb_error_format(&err, buf, sizeof(buf));
	assert_string_equal(buf,
	                    "a.cal: calibration index 3 out of range: the file holds 1 (index 0..0)");
	assert_int_equal(err.code, ERANGE);
	assert_int_equal(err.kind, WB_ERROR_INPUT);

	/* truncated output stays terminated */
	char small[8];
	int n = wb_error_format(&err, small, sizeof(small));
	assert_true(n > 8);
	assert_string_equal(small, "a.cal: ");
}

static int setup(void **state)
{
	(void)state;
	const char *base = getenv("TMPDIR");
	snprintf(tmpdir, sizeof(tmpdir), "%s/test-atical.XXXXXX", base && *base ? base : "/tmp");
	if (!mkdtemp(tmpdir))
		return -1;
	tu_seed();
	return 0;
}

static int teardown(void **state)
{
	(void)state;
	char cmd[sizeof(tmpdir) + 16];
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", tmpdir);
	return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_golden),
		cmocka_unit_test(test_generated),
		cmocka_unit_test(test_every_unit),
		cmocka_unit_test(test_several_calibrations),
		cmocka_unit_test(test_transform_convention),
		cmocka_unit_test(test_transform_inverse),
		cmocka_unit_test(test_tool_transform),
		cmocka_unit_test(test_apply),
		cmocka_unit_test(test_saturation),
		cmocka_unit_test(test_template_is_good),
		cmocka_unit_test(test_bad_files),
		cmocka_unit_test(test_read_errors),
		cmocka_unit_test(test_error_format),
	};
	return cmocka_run_group_tests(tests, setup, teardown);
}
