/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench linkage: crank-rocker kinematics from the rod lengths, or the
 * coupler and frame from crank, rocker, k and swing (lib/linkage.h).
 *
 *   wingbench linkage --crank A --coupler B --rocker C --frame D [--json]
 *   wingbench linkage design --crank A --rocker C --k K --swing DEG
 *                            [--branch near|far] [--json]
 *
 * Every option is checked before anything is printed: bad input leaves
 * stdout empty and exits 2.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "commands.h"
#include "linkage.h"

static void usage(FILE *f)
{
	fputs("Usage: wingbench linkage --crank A --coupler B --rocker C --frame D [--json]\n"
	      "       wingbench linkage design --crank A --rocker C --k K --swing DEG\n"
	      "                                [--branch near|far] [--json]\n"
	      "\n"
	      "Crank-rocker four-bar kinematics of the flapping mechanism (lengths\n"
	      "in mm: crank a, coupler b, rocker c, frame d between the pivots).\n"
	      "\n"
	      "The first form checks that the rods make a crank-rocker (the crank\n"
	      "the shortest link, Grashof's condition) and prints the quick-return\n"
	      "ratio k (slower stroke over faster), the flapping swing, the minimum\n"
	      "transmission angle and the crank angle between the dead centres.\n"
	      "\n"
	      "'design' finds the coupler and frame that give crank A, rocker C,\n"
	      "quick-return ratio K (> 1) and swing DEG, and prints them with the\n"
	      "resulting k, swing and minimum transmission angle as a check.\n"
	      "There are two solutions: near (default; the rocker pivot on the\n"
	      "crank pivot's side of the chord between the rocker's extreme tip\n"
	      "points: the shorter frame, as in the paper's Table 4) and far.\n"
	      "\n"
	      "  --crank A        crank length, mm\n"
	      "  --coupler B      coupler (connecting rod) length, mm\n"
	      "  --rocker C       rocker length, mm\n"
	      "  --frame D        distance between crank and rocker pivots, mm\n"
	      "  --k K            quick-return ratio, above 1 (design)\n"
	      "  --swing DEG      flapping swing, 0 < DEG < 180 (design)\n"
	      "  --branch near|far  which of the two designs (default near)\n"
	      "  --json           one JSON object on stdout instead of a table\n"
	      "  -h, --help       this text\n"
	      "\n"
	      "Example (the paper's Table 4):\n"
	      "  wingbench linkage --crank 3.48 --coupler 8.96 --rocker 10 --frame 10.04\n"
	      "  wingbench linkage design --crank 3.48 --rocker 10 --k 1.282 --swing 45\n",
	      f);
}

/* What the command line asked for. */
struct request {
	bool design, json;
	double crank_mm, coupler_mm, rocker_mm, frame_mm, k, swing_deg;
	bool have_crank, have_coupler, have_rocker, have_frame, have_k, have_swing, have_branch;
	enum wb_linkage_branch branch;
};

/* "wingbench: linkage: --crank: expected a number, got ..." */
static int opt_double(const char *opt, const char *arg, double *ret_value)
{
	char what[32];
	snprintf(what, sizeof(what), "linkage: %s", opt);
	return wb_opt_double(what, arg, ret_value);
}

static int opt_length(const char *opt, const char *arg, double *ret_value)
{
	double v;
	if (opt_double(opt, arg, &v) < 0)
		return -EINVAL;
	if (!(v > 0)) {
		wb_errorf("linkage: %s: expected a length above 0 mm, got \"%s\"", opt, arg);
		return -EINVAL;
	}
	*ret_value = v;
	return 0;
}

static int opt_failed(int c, char **argv)
{
	const char *arg = optind > 0 ? argv[optind - 1] : "?";
	if (c == ':')
		wb_errorf("linkage: %s: missing value (see wingbench linkage --help)", arg);
	else if (strncmp(arg, "--", 2) == 0 || optopt == 0)
		wb_errorf("linkage: %s: unknown option (see wingbench linkage --help)", arg);
	else
		wb_errorf("linkage: -%c: unknown option (see wingbench linkage --help)", optopt);
	return WB_EXIT_BAD_INPUT;
}

/* Returns -1 to go on, or the exit status. */
static int parse(int argc, char **argv, struct request *req)
{
	enum {
		OPT_CRANK = 0x100,
		OPT_COUPLER,
		OPT_ROCKER,
		OPT_FRAME,
		OPT_K,
		OPT_SWING,
		OPT_BRANCH,
		OPT_JSON
	};
	static const struct option options[] = {
		{ "crank", required_argument, NULL, OPT_CRANK },
		{ "coupler", required_argument, NULL, OPT_COUPLER },
		{ "rocker", required_argument, NULL, OPT_ROCKER },
		{ "frame", required_argument, NULL, OPT_FRAME },
		{ "k", required_argument, NULL, OPT_K },
		{ "swing", required_argument, NULL, OPT_SWING },
		{ "branch", required_argument, NULL, OPT_BRANCH },
		{ "json", no_argument, NULL, OPT_JSON },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	int c;

	opterr = 0;
	while ((c = getopt_long(argc, argv, ":h", options, NULL)) != -1) {
		int r = 0;
		switch (c) {
		case OPT_CRANK:
			r = opt_length("--crank", optarg, &req->crank_mm);
			req->have_crank = true;
			break;
		case OPT_COUPLER:
			r = opt_length("--coupler", optarg, &req->coupler_mm);
			req->have_coupler = true;
			break;
		case OPT_ROCKER:
			r = opt_length("--rocker", optarg, &req->rocker_mm);
			req->have_rocker = true;
			break;
		case OPT_FRAME:
			r = opt_length("--frame", optarg, &req->frame_mm);
			req->have_frame = true;
			break;
		case OPT_K:
			r = opt_double("--k", optarg, &req->k);
			if (r == 0 && !(req->k > 1)) {
				wb_errorf("linkage: --k: expected a quick-return ratio above 1 "
				          "(the slower stroke over the faster), got \"%s\"",
				          optarg);
				r = -EINVAL;
			}
			req->have_k = true;
			break;
		case OPT_SWING:
			r = opt_double("--swing", optarg, &req->swing_deg);
			if (r == 0 && !(req->swing_deg > 0 && req->swing_deg < 180)) {
				wb_errorf("linkage: --swing: expected an angle above 0 and below "
				          "180 deg, got \"%s\"",
				          optarg);
				r = -EINVAL;
			}
			req->have_swing = true;
			break;
		case OPT_BRANCH:
			req->have_branch = true;
			if (strcmp(optarg, "near") == 0) {
				req->branch = WB_LINKAGE_NEAR;
			} else if (strcmp(optarg, "far") == 0) {
				req->branch = WB_LINKAGE_FAR;
			} else {
				wb_errorf("linkage: --branch: expected near or far, got \"%s\"",
				          optarg);
				r = -EINVAL;
			}
			break;
		case OPT_JSON:
			req->json = true;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return opt_failed(c, argv);
		}
		if (r < 0)
			return WB_EXIT_BAD_INPUT;
	}
	if (optind < argc) {
		wb_errorf("linkage: %s: unexpected argument (see wingbench linkage --help)",
		          argv[optind]);
		return WB_EXIT_BAD_INPUT;
	}

	/* Each form takes its own options and needs them, but --branch. */
	const struct {
		const char *name;
		bool have, allowed, required;
	} opts[] = {
		{ "--crank", req->have_crank, true, true },
		{ "--coupler", req->have_coupler, !req->design, !req->design },
		{ "--rocker", req->have_rocker, true, true },
		{ "--frame", req->have_frame, !req->design, !req->design },
		{ "--k", req->have_k, req->design, req->design },
		{ "--swing", req->have_swing, req->design, req->design },
		{ "--branch", req->have_branch, req->design, false },
	};
	for (size_t i = 0; i < sizeof(opts) / sizeof(opts[0]); i++) {
		if (opts[i].have && !opts[i].allowed) {
			wb_errorf("linkage: %s: only for %s (see wingbench linkage --help)",
			          opts[i].name,
			          req->design ? "the rod-length form" : "linkage design");
			return WB_EXIT_BAD_INPUT;
		}
		if (!opts[i].have && opts[i].required) {
			wb_errorf("linkage: %s is required (see wingbench linkage --help)",
			          opts[i].name);
			return WB_EXIT_BAD_INPUT;
		}
	}
	return -1;
}

static const char *branch_name(enum wb_linkage_branch b)
{
	return b == WB_LINKAGE_FAR ? "far" : "near";
}

static int set_real(json_t *o, const char *key, double v)
{
	return json_object_set_new(o, key, json_real(v));
}

static json_t *kinematics_json(const struct wb_linkage_kinematics *kin)
{
	json_t *o = json_object();
	if (!o)
		return NULL;
	if (set_real(o, "k", kin->k) < 0 || set_real(o, "swing_deg", kin->swing_deg) < 0 ||
	    set_real(o, "gamma_min_deg", kin->gamma_min_deg) < 0 ||
	    set_real(o, "dead_centre_deg", kin->dead_centre_deg) < 0 ||
	    set_real(o, "gamma_deg", kin->gamma_deg) < 0 ||
	    set_real(o, "gamma_prime_deg", kin->gamma_prime_deg) < 0 ||
	    set_real(o, "crank_extended_deg", kin->crank_extended_deg) < 0 ||
	    set_real(o, "crank_folded_deg", kin->crank_folded_deg) < 0 ||
	    set_real(o, "rocker_extended_deg", kin->rocker_extended_deg) < 0 ||
	    set_real(o, "rocker_folded_deg", kin->rocker_folded_deg) < 0 ||
	    json_object_set_new(o, "branch", json_string(branch_name(kin->branch))) < 0) {
		json_decref(o);
		return NULL;
	}
	return o;
}

static int print_json(json_t *o)
{
	int rc = wb_report_json(o);

	json_decref(o);
	return rc;
}

/* A line of the text output: what it is in words, its value and unit
 * (the JSON output names it as lib/linkage.h does). */
static void line(const char *what, double x, const char *unit)
{
	printf("%-47s %.6g%s%s\n", what, x, *unit ? " " : "", unit);
}

static void print_kinematics(const struct wb_linkage_kinematics *kin)
{
	line("quick-return ratio k (slow stroke / fast)", kin->k, "");
	line("swing of the rocker (flapping amplitude)", kin->swing_deg, "deg");
	line("smallest transmission angle", kin->gamma_min_deg, "deg");
	line("crank angle between the dead centres", kin->dead_centre_deg, "deg");
	line("transmission angle, crank towards O2 (eq. 6)", kin->gamma_deg, "deg");
	line("transmission angle, crank away from O2 (eq. 7)", kin->gamma_prime_deg, "deg");
	line("crank angle at the extended dead centre", kin->crank_extended_deg, "deg");
	line("crank angle at the folded dead centre", kin->crank_folded_deg, "deg");
	line("rocker angle at the extended dead centre", kin->rocker_extended_deg, "deg");
	line("rocker angle at the folded dead centre", kin->rocker_folded_deg, "deg");
	printf("%-47s %s\n", "design branch", branch_name(kin->branch));
}

static int finish(void)
{
	if (fflush(stdout) != 0 || ferror(stdout)) {
		wb_errorf("stdout: %s", strerror(errno));
		return WB_EXIT_FAILURE;
	}
	return WB_EXIT_OK;
}

static int analyse(const struct request *req)
{
	const struct wb_linkage l = { req->crank_mm, req->coupler_mm, req->rocker_mm,
		                      req->frame_mm };
	struct wb_linkage_kinematics kin;
	wb_error err;

	if (wb_linkage_analyse(&l, &kin, &err) < 0) {
		wb_errorf("linkage: %s", err.message);
		return WB_EXIT_BAD_INPUT;
	}
	if (req->json) {
		/* the lengths, then what follows from them */
		json_t *o = json_object(), *kj = kinematics_json(&kin);
		if (!o || !kj || json_object_set_new(o, "crank_mm", json_real(l.crank_mm)) < 0 ||
		    json_object_set_new(o, "coupler_mm", json_real(l.coupler_mm)) < 0 ||
		    json_object_set_new(o, "rocker_mm", json_real(l.rocker_mm)) < 0 ||
		    json_object_set_new(o, "frame_mm", json_real(l.frame_mm)) < 0 ||
		    json_object_update(o, kj) < 0) {
			json_decref(o);
			o = NULL;
		}
		json_decref(kj);
		int r = print_json(o);
		if (r != WB_EXIT_OK)
			return r;
	} else {
		print_kinematics(&kin);
	}
	return finish();
}

static int design(const struct request *req)
{
	struct wb_linkage l;
	struct wb_linkage_kinematics kin;
	wb_error err;

	if (wb_linkage_design(req->crank_mm, req->rocker_mm, req->k, req->swing_deg, req->branch,
	                      &l, &err) < 0) {
		struct wb_linkage other;
		enum wb_linkage_branch ob = req->branch == WB_LINKAGE_NEAR ? WB_LINKAGE_FAR
		                                                           : WB_LINKAGE_NEAR;
		bool hint = err.code == EDOM &&
		            wb_linkage_design(req->crank_mm, req->rocker_mm, req->k, req->swing_deg,
		                              ob, &other, NULL) == 0;
		if (hint)
			wb_errorf("linkage: design: %s (the %s branch has one: --branch %s)",
			          err.message, branch_name(ob), branch_name(ob));
		else
			wb_errorf("linkage: design: %s", err.message);
		return WB_EXIT_BAD_INPUT;
	}
	/* wb_linkage_design() analysed it already; this cannot fail. */
	if (wb_linkage_analyse(&l, &kin, &err) < 0) {
		wb_errorf("linkage: design: %s", err.message);
		return WB_EXIT_FAILURE;
	}
	if (req->json) {
		json_t *o = json_object(), *check = kinematics_json(&kin);
		if (!o || !check ||
		    json_object_set_new(o, "coupler_mm", json_real(l.coupler_mm)) < 0 ||
		    json_object_set_new(o, "frame_mm", json_real(l.frame_mm)) < 0 ||
		    json_object_set_new(o, "crank_mm", json_real(l.crank_mm)) < 0 ||
		    json_object_set_new(o, "rocker_mm", json_real(l.rocker_mm)) < 0 ||
		    json_object_set_new(o, "branch", json_string(branch_name(req->branch))) < 0 ||
		    json_object_set(o, "check", check) < 0) {
			json_decref(o);
			o = NULL;
		}
		json_decref(check);
		int r = print_json(o);
		if (r != WB_EXIT_OK)
			return r;
	} else {
		line("coupler length", l.coupler_mm, "mm");
		line("frame length (crank pivot to rocker pivot)", l.frame_mm, "mm");
		print_kinematics(&kin);
	}
	return finish();
}

int wb_cmd_linkage(int argc, char **argv, const struct wb_globals *g)
{
	struct request req = { .branch = WB_LINKAGE_NEAR };

	(void)g;
	if (argc > 1 && strcmp(argv[1], "design") == 0) {
		req.design = true;
		argc--;
		argv++;
	}
	int r = parse(argc, argv, &req);
	if (r >= 0)
		return r;
	return req.design ? design(&req) : analyse(&req);
}
