/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench calibration show: what an ATI calibration file holds, in N and
 * N·mm whatever the file's units, as a table for a technician or as one
 * JSON document. The file is read and checked whole (lib/atical) before
 * anything is written: a bad file leaves stdout empty.
 */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "atical.h"
#include "commands.h"

static void usage(FILE *f)
{
	fputs("Usage: wingbench calibration show FILE [--index N] [--json]\n"
	      "\n"
	      "Shows what an ATI calibration file (.cal) holds: the transducer (serial,\n"
	      "body style, family), the calibration (part number, date), the units the\n"
	      "file uses, and, converted to N and N-mm whatever those are, the working\n"
	      "matrix (the Axis rows divided by their scale, with the file's\n"
	      "BasicTransform applied), the rated loads and the BasicTransform itself\n"
	      "(mm, degrees); and whether the file's UserAxis rows (version 1.1 files)\n"
	      "were found to agree with its Axis rows and BasicTransform.\n"
	      "\n"
	      "  --index N   which Calibration element of the file: 0, the first, by\n"
	      "              default (ATI's software counts from 1)\n"
	      "  --json      one JSON document on stdout instead of the table:\n"
	      "                file, serial, body_style, family, file_version,\n"
	      "                part_number, cal_date      strings from the file\n"
	      "                calibration_index          N\n"
	      "                calibrations               how many the file holds\n"
	      "                file_units                 {force, torque, distance,\n"
	      "                                           angle}, as the file spells them\n"
	      "                axes, gauges               [\"Fx\"..\"Tz\"], [\"G0\"..\"G5\"]\n"
	      "                matrix_n_nmm_per_v         6 rows Fx Fy Fz (N/V), Tx Ty Tz\n"
	      "                                           (N-mm/V) of 6 gauge columns,\n"
	      "                                           BasicTransform applied: F = M v\n"
	      "                basic_matrix_n_nmm_per_v   the same without the transform\n"
	      "                rated_n_nmm                6 rated loads, N and N-mm\n"
	      "                basic_transform            {dx_mm, dy_mm, dz_mm, rx_deg,\n"
	      "                                           ry_deg, rz_deg}\n"
	      "                user_axis_checked          true when UserAxis rows were\n"
	      "                                           there and agreed\n"
	      "                user_axis_worst            their largest difference as a\n"
	      "                                           fraction of the tolerance, 0..1\n"
	      "  -h, --help  this text\n"
	      "\n"
	      "Exit status: 0; 2 for bad options, a FILE that does not exist or that is not a\n"
	      "usable calibration (the message gives file:line: element); 1 when it cannot\n"
	      "be read for another reason (permissions, I/O).\n",
	      f);
}

/*
 * The file's strings, for a terminal: C0 and C1 control characters (XML
 * allows U+0080..U+009F, and some terminals obey them) shown as '?'.
 */
static void put_safe(const char *s)
{
	for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
		if (c[0] == 0xc2 && c[1] >= 0x80 && c[1] <= 0x9f) {
			putchar('?');
			c++;
		} else if (*c < 0x20 || *c == 0x7f) {
			putchar('?');
		} else {
			putchar(*c);
		}
	}
}

static void field(const char *name, const char *value)
{
	printf("%-14s", name);
	put_safe(value);
	putchar('\n');
}

static int write_table(const char *path, const wb_atical *cal)
{
	const wb_atical_info *in = wb_atical_get_info(cal);
	double m[6][6], rated[6];
	wb_atical_transform t;

	wb_atical_matrix(cal, m);
	wb_atical_rated(cal, rated);
	wb_atical_basic_transform(cal, &t);

	field("File", path);
	field("Serial", in->serial);
	field("Body style", in->body_style);
	field("Family", in->family);
	field("Part number", in->part_number);
	field("Date", in->cal_date);
	printf("%-14sindex %u of %u in the file (0..%u)\n", "Calibration", in->index,
	       in->calibrations, in->calibrations - 1);
	field("File version", in->file_version[0] ? in->file_version : "(not given)");
	/* units are known names, plain ASCII */
	printf("%-14sforce %s, torque %s, distance %s, angles %s\n", "File units", in->force_units,
	       in->torque_units, in->dist_units, in->angle_units);
	printf("%-14sN and N-mm; mm and degrees\n", "Shown in");

	printf("\nWorking matrix, BasicTransform applied (Fx Fy Fz in N/V, Tx Ty Tz in N-mm/V)\n");
	printf("   ");
	for (unsigned g = 0; g < 6; g++)
		printf("           G%u", g);
	printf("\n");
	for (unsigned a = 0; a < 6; a++) {
		printf("%s ", wb_atical_axis_name(a));
		for (unsigned g = 0; g < 6; g++)
			printf(" %12.5e", m[a][g]);
		printf("\n");
	}

	printf("\nRated loads\n");
	for (unsigned a = 0; a < 6; a++)
		printf("%s  %10.6g %s\n", wb_atical_axis_name(a), rated[a], a < 3 ? "N" : "N-mm");

	printf("\nBasicTransform  Dx %g mm, Dy %g mm, Dz %g mm, Rx %g deg, Ry %g deg, Rz %g deg\n",
	       t.d_mm[0], t.d_mm[1], t.d_mm[2], t.r_deg[0], t.r_deg[1], t.r_deg[2]);
	if (in->user_axis_checked)
		printf("UserAxis        checked: agrees with the Axis rows and the BasicTransform "
		       "(largest difference %.2g%% of the tolerance)\n",
		       100 * in->user_axis_worst);
	else
		printf("UserAxis        not checked: the file has no UserAxis rows\n");
	return 0;
}

/* json_object_set_new that remembers a failure (a NULL value: no memory). */
static void set(json_t *obj, const char *key, json_t *value, bool *ok)
{
	if (!value || json_object_set_new(obj, key, value) < 0)
		*ok = false;
}

static json_t *json_row(const double *v, size_t n, bool *ok)
{
	json_t *a = json_array();
	if (!a) {
		*ok = false;
		return NULL;
	}
	for (size_t i = 0; i < n; i++) {
		json_t *x = json_real(v[i]);
		if (!x || json_array_append_new(a, x) < 0)
			*ok = false;
	}
	return a;
}

static json_t *json_matrix(double m[6][6], bool *ok)
{
	json_t *a = json_array();
	if (!a) {
		*ok = false;
		return NULL;
	}
	for (int i = 0; i < 6; i++) {
		json_t *r = json_row(m[i], 6, ok);
		if (!r || json_array_append_new(a, r) < 0)
			*ok = false;
	}
	return a;
}

static int write_json(const char *path, const wb_atical *cal)
{
	const wb_atical_info *in = wb_atical_get_info(cal);
	double m[6][6], b[6][6], rated[6];
	wb_atical_transform t;
	bool ok = true;
	json_t *root = json_object(), *units = json_object(), *bt = json_object();
	json_t *axes = json_array(), *gauges = json_array();
	int ret = WB_EXIT_FAILURE;

	if (!root || !units || !bt || !axes || !gauges) {
		json_decref(units);
		json_decref(bt);
		json_decref(axes);
		json_decref(gauges);
		goto fail;
	}
	wb_atical_matrix(cal, m);
	wb_atical_basic_matrix(cal, b);
	wb_atical_rated(cal, rated);
	wb_atical_basic_transform(cal, &t);

	set(root, "file", json_string(path), &ok);
	set(root, "serial", json_string(in->serial), &ok);
	set(root, "body_style", json_string(in->body_style), &ok);
	set(root, "family", json_string(in->family), &ok);
	set(root, "file_version", json_string(in->file_version), &ok);
	set(root, "part_number", json_string(in->part_number), &ok);
	set(root, "cal_date", json_string(in->cal_date), &ok);
	set(root, "calibration_index", json_integer(in->index), &ok);
	set(root, "calibrations", json_integer(in->calibrations), &ok);
	set(units, "force", json_string(in->force_units), &ok);
	set(units, "torque", json_string(in->torque_units), &ok);
	set(units, "distance", json_string(in->dist_units), &ok);
	set(units, "angle", json_string(in->angle_units), &ok);
	set(root, "file_units", units, &ok);
	for (unsigned i = 0; i < 6; i++) {
		char g[4] = { 'G', (char)('0' + i), '\0' };
		if (json_array_append_new(axes, json_string(wb_atical_axis_name(i))) < 0 ||
		    json_array_append_new(gauges, json_string(g)) < 0)
			ok = false;
	}
	set(root, "axes", axes, &ok);
	set(root, "gauges", gauges, &ok);
	set(root, "matrix_n_nmm_per_v", json_matrix(m, &ok), &ok);
	set(root, "basic_matrix_n_nmm_per_v", json_matrix(b, &ok), &ok);
	set(root, "rated_n_nmm", json_row(rated, 6, &ok), &ok);
	set(bt, "dx_mm", json_real(t.d_mm[0]), &ok);
	set(bt, "dy_mm", json_real(t.d_mm[1]), &ok);
	set(bt, "dz_mm", json_real(t.d_mm[2]), &ok);
	set(bt, "rx_deg", json_real(t.r_deg[0]), &ok);
	set(bt, "ry_deg", json_real(t.r_deg[1]), &ok);
	set(bt, "rz_deg", json_real(t.r_deg[2]), &ok);
	set(root, "basic_transform", bt, &ok);
	set(root, "user_axis_checked", json_boolean(in->user_axis_checked), &ok);
	set(root, "user_axis_worst", json_real(in->user_axis_worst), &ok);
	if (!ok)
		goto fail;
	/* The strings are the file's, as UTF-8 from expat: valid for
	 * jansson, which would refuse (NULL above) anything else. */
	ret = wb_report_json(root);
	json_decref(root);
	return ret;
fail:
	if (ret != WB_EXIT_OK)
		wb_errorf("calibration: cannot make the JSON document: %s", strerror(ENOMEM));
	json_decref(root);
	return ret;
}

int wb_cmd_calibration(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_INDEX = 0x100, OPT_JSON };
	static const struct option options[] = {
		{ "index", required_argument, NULL, OPT_INDEX },
		{ "json", no_argument, NULL, OPT_JSON },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	unsigned index = 0;
	bool json = false;
	int c;

	(void)g;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		switch (c) {
		case OPT_INDEX:
			if (wb_opt_unsigned("--index", optarg, &index) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		case OPT_JSON:
			json = true;
			break;
		default:
			return wb_opt_failed("calibration", c, argv);
		}
	}
	if (optind >= argc) {
		wb_errorf(
			"calibration: missing command, e.g. show (see wingbench calibration --help)");
		return WB_EXIT_BAD_INPUT;
	}
	if (strcmp(argv[optind], "show") != 0) {
		wb_errorf("calibration: unknown command \"%s\" (see wingbench calibration --help)",
		          argv[optind]);
		return WB_EXIT_BAD_INPUT;
	}
	if (argc - optind != 2) {
		wb_errorf("calibration show: %s (see wingbench calibration --help)",
		          argc - optind < 2 ? "missing FILE" : "one FILE only");
		return WB_EXIT_BAD_INPUT;
	}

	const char *path = argv[optind + 1];
	wb_error err;
	wb_atical *cal = wb_atical_read_file(path, index, &err);
	if (!cal)
		return wb_fail(&err);

	int ret = json ? write_json(path, cal) : write_table(path, cal);
	wb_atical_free(cal);
	if (ret == WB_EXIT_OK && (fflush(stdout) != 0 || ferror(stdout))) {
		wb_errorf("stdout: %s", strerror(errno));
		ret = WB_EXIT_FAILURE;
	}
	return ret;
}
