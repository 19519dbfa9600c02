/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * wingbench plot: the pictures a lab puts in a paper, PNG or SVG, drawn by
 * gnuplot through a pipe.
 *
 *   plot run RUN      the filtered ensemble-averaged lift of a stored run over
 *                     one cycle or several, with a +-1 sd band across the
 *                     repetitions and the mean lift (the paper's Figs. 9, 11)
 *   plot compare      a metric against flapping frequency, one line per wing
 *                     layout or vein pair, 95 % CI bars (Figs. 10, 12-14)
 *
 * Everything is computed and checked before gnuplot starts: a bad option or
 * an unknown run leaves no file. The script and its data go down the pipe
 * (inline "$name << EOD" blocks), nothing is written to a temporary data
 * file. gnuplot draws into a temporary file beside the output, renamed over
 * it when gnuplot exits 0: a failure never leaves a half-written picture.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <spawn.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "analysis.h"
#include "commands.h"
#include "runstore.h"
#include "store.h"

extern char **environ;

#define MAX_FREQS 256
#define DEFAULT_WIDTH 1200
#define DEFAULT_HEIGHT 760

static void usage(FILE *f)
{
	fputs("Usage: wingbench [--db PATH] plot run RUN [--cycles N] [--phase]\n"
	      "                 [--order N] [--atten DB] [--cutoff-mult M | --cutoff-hz HZ]\n"
	      "                 [--title TEXT] [--size WxH] -o FILE\n"
	      "       wingbench [--db PATH] plot compare --by layout|veins [--metric NAME]\n"
	      "                 [--freq HZ[,HZ...]] [--wing NAME] [--veins IN,OUT]\n"
	      "                 [--amplitude DEG] [--k K] [--title TEXT] [--size WxH] -o FILE\n"
	      "\n"
	      "Draws a figure from the results database with gnuplot, as PNG or SVG\n"
	      "(by the extension of FILE: .png or .svg).\n"
	      "\n"
	      "plot run: the run's filtered ensemble-averaged lift against time over the\n"
	      "first N cycles (default 1), a band of +-1 standard deviation across the\n"
	      "repetitions, and the mean lift as a horizontal line. The filter options\n"
	      "analyse the run again with other settings (default: the rig's).\n"
	      "  --cycles N        how many cycles, 1 to the run's whole cycles\n"
	      "  --phase           phase t/T on the horizontal axis instead of ms\n"
	      "  --order N, --atten DB, --cutoff-mult M, --cutoff-hz HZ\n"
	      "                    the Chebyshev II filter, as in wingbench analyse\n"
	      "\n"
	      "plot compare: a metric against flapping frequency, one line per wing layout\n"
	      "(--by layout) or vein diameter pair (--by veins), from the newest done run\n"
	      "of each at each frequency and its default analysis (as wingbench compare);\n"
	      "error bars are the 95 % confidence interval where the database has one.\n"
	      "  --by layout|veins what a line is\n"
	      "  --metric NAME     mean_lift_n (default), peak_lift_n, lift_per_watt,\n"
	      "                    power_loading_g_per_w\n"
	      "  --freq HZ,...     these frequencies only (repeatable); default all\n"
	      "  --wing NAME, --veins IN,OUT, --amplitude DEG, --k K\n"
	      "                    only runs of that layout, vein pair (mm), amplitude, k\n"
	      "\n"
	      "Both:\n"
	      "  -o, --output FILE the picture: FILE.png or FILE.svg\n"
	      "  --title TEXT      the title instead of the one made from the run (\"\": none)\n"
	      "  --size WxH        size in pixels (default 1200x760)\n"
	      "  -h, --help        this text\n"
	      "\n"
	      "Needs gnuplot in PATH (Debian: gnuplot-nox).\n", f);
}

/* ---- output and gnuplot ---------------------------------------------- */

enum format { FORMAT_PNG, FORMAT_SVG };

struct output {
	const char *path;
	enum format format;
	unsigned width, height;
	const char *title; /* NULL: made from the data; "": none */
};

static int output_format(const char *path, enum format *ret)
{
	const char *dot = strrchr(path, '.');
	const char *slash = strrchr(path, '/');

	if (!dot || (slash && dot < slash) || dot == path || (slash && dot == slash + 1))
		return -EINVAL;
	if (strcasecmp(dot, ".png") == 0)
		*ret = FORMAT_PNG;
	else if (strcasecmp(dot, ".svg") == 0)
		*ret = FORMAT_SVG;
	else
		return -EINVAL;
	return 0;
}

static int parse_size(const char *arg, unsigned *ret_w, unsigned *ret_h)
{
	char *end;
	unsigned long w, h;

	if (*arg < '0' || *arg > '9')
		goto fail;
	w = strtoul(arg, &end, 10);
	if (*end != 'x' || end[1] < '0' || end[1] > '9')
		goto fail;
	h = strtoul(end + 1, &end, 10);
	if (*end || w < 200 || h < 150 || w > 10000 || h > 10000)
		goto fail;
	*ret_w = (unsigned)w;
	*ret_h = (unsigned)h;
	return 0;
fail:
	wb_error("--size: expected WIDTHxHEIGHT in pixels, 200x150 to 10000x10000, got \"%s\"", arg);
	return -EINVAL;
}

/* A gnuplot double-quoted string: backslash and quote escaped, a newline
 * gnuplot's \n (a line break in a title), other control characters made
 * spaces. */
static void gp_string(FILE *f, const char *s)
{
	fputc('"', f);
	for (; *s; s++) {
		unsigned char ch = (unsigned char)*s;
		if (ch == '"' || ch == '\\') {
			fputc('\\', f);
			fputc(ch, f);
		} else if (ch == '\n')
			fputs("\\n", f);
		else if (ch < 0x20 || ch == 0x7f)
			fputc(' ', f);
		else
			fputc(ch, f);
	}
	fputc('"', f);
}

/* A number as a data value: NaN is gnuplot's missing value. */
static void gp_number(FILE *f, double x)
{
	if (isfinite(x))
		fprintf(f, "%.9g", x);
	else
		fputs("NaN", f);
}

/*
 * The terminal and the house style. pngcairo when this gnuplot has it (it
 * antialiases; gnuplot-nox has it), else libgd's png; svg for .svg. Sizes
 * scale with the picture's height so that a bigger picture is the same
 * figure, not a smaller-looking one.
 */
static void gp_preamble(FILE *f, const struct output *o, const char *tmp_path)
{
	double scale = (double)o->height / DEFAULT_HEIGHT;
	/* The svg terminal takes the font size in pixels and draws its points
	 * bigger: the same figure as the PNG needs these. */
	double font = (o->format == FORMAT_SVG ? 21.0 : 16.0) * scale;
	double lw = 1.0 * scale;

	fputs("set encoding utf8\n", f);
	if (o->format == FORMAT_PNG)
		fprintf(f,
		        "if (strstrt(GPVAL_TERMINALS, 'pngcairo') > 0) {\n"
		        "    set terminal pngcairo size %u,%u noenhanced font 'DejaVu Sans,%.1f'"
		        " linewidth %.2f background rgb 'white'\n"
		        "} else {\n"
		        "    set terminal png size %u,%u noenhanced font 'DejaVu Sans' %.1f"
		        " linewidth %.2f background rgb 'white'\n"
		        "}\n",
		        o->width, o->height, font, lw, o->width, o->height, font * 0.9, lw);
	else
		fprintf(f,
		        "set terminal svg size %u,%u fixed noenhanced font 'DejaVu Sans,%.1f'"
		        " linewidth %.2f background rgb 'white'\n",
		        o->width, o->height, font, lw);
	fprintf(f, "pt_size = %.2f\n", o->format == FORMAT_SVG ? 0.8 : 1.5);
	fputs("set output ", f);
	gp_string(f, tmp_path);
	fputs("\n"
	      "set datafile missing NaN\n"
	      "set border 3 linewidth 1.5 linecolor rgb '#000000'\n"
	      "set tics out nomirror scale 0.8\n"
	      "set mxtics 2\n"
	      "set mytics 2\n"
	      "set grid xtics ytics linetype 1 linewidth 0.8 linecolor rgb '#d9d9d9' dashtype 3\n"
	      "set xzeroaxis linetype 1 linewidth 1 linecolor rgb '#7f7f7f'\n"
	      "set key noautotitle opaque box linecolor rgb '#bfbfbf' samplen 2.5 spacing 1.2\n",
	      f);
}

/*
 * Runs gnuplot on script (without its terminal and output lines, which
 * gp_preamble() writes) and puts the picture at o->path. Returns an exit
 * status; has said what went wrong.
 */
static int render(const struct output *o, const char *script, size_t script_len)
{
	char tmp[4096];
	int fd, in[2] = { -1, -1 }, rc = WB_EXIT_FAILURE, status;
	FILE *errf = NULL, *pipe_f = NULL;
	pid_t pid = -1;
	posix_spawn_file_actions_t fa;
	posix_spawnattr_t attr;
	sigset_t dflt;
	struct sigaction ign = { .sa_handler = SIG_IGN }, old_pipe;
	bool script_sent = false;
	char *const args[] = { (char *)"gnuplot", (char *)"--default-settings", NULL };

	if (snprintf(tmp, sizeof(tmp), "%s.XXXXXX", o->path) >= (int)sizeof(tmp)) {
		wb_error("%s: %s", o->path, strerror(ENAMETOOLONG));
		return WB_EXIT_FAILURE;
	}
	fd = mkostemp(tmp, O_CLOEXEC);
	if (fd < 0) {
		wb_error("%s: cannot create: %s", o->path, strerror(errno));
		return WB_EXIT_FAILURE;
	}
	/* mkstemp makes it 0600; the picture is an ordinary output file. */
	mode_t mask = umask(0);
	umask(mask);
	(void)fchmod(fd, 0666 & ~mask);
	close(fd);

	/* gnuplot's own messages: kept in memory (no file anywhere) and shown
	 * only when it fails, so that its warnings do not pass for ours. */
	fd = memfd_create("gnuplot-messages", MFD_CLOEXEC);
	errf = fd >= 0 ? fdopen(fd, "w+") : NULL;
	if (!errf || pipe2(in, O_CLOEXEC) < 0) {
		wb_error("plot: %s", strerror(errno));
		if (!errf && fd >= 0)
			close(fd);
		goto out;
	}
	sigemptyset(&dflt);
	sigaddset(&dflt, SIGPIPE);
	posix_spawn_file_actions_init(&fa);
	posix_spawnattr_init(&attr);
	posix_spawn_file_actions_adddup2(&fa, in[0], STDIN_FILENO);
	posix_spawn_file_actions_adddup2(&fa, fileno(errf), STDOUT_FILENO);
	posix_spawn_file_actions_adddup2(&fa, fileno(errf), STDERR_FILENO);
	posix_spawnattr_setsigdefault(&attr, &dflt);
	posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGDEF);
	int r = posix_spawnp(&pid, "gnuplot", &fa, &attr, args, environ);
	posix_spawn_file_actions_destroy(&fa);
	posix_spawnattr_destroy(&attr);
	close(in[0]);
	in[0] = -1;
	if (r != 0) {
		pid = -1;
		if (r == ENOENT)
			wb_error("plot: gnuplot not found in PATH: install gnuplot "
			         "(Debian: gnuplot-nox) to draw pictures");
		else
			wb_error("plot: cannot run gnuplot: %s", strerror(r));
		goto out;
	}

	/* A gnuplot that dies early must make write() fail, not kill us. */
	sigaction(SIGPIPE, &ign, &old_pipe);
	pipe_f = fdopen(in[1], "w");
	if (pipe_f) {
		in[1] = -1;
		gp_preamble(pipe_f, o, tmp);
		fwrite(script, 1, script_len, pipe_f);
		fputs("unset output\n", pipe_f);
		script_sent = !ferror(pipe_f);
		script_sent &= fclose(pipe_f) == 0;
	}
	sigaction(SIGPIPE, &old_pipe, NULL);
	if (in[1] >= 0) {
		close(in[1]);
		in[1] = -1;
	}

	while (waitpid(pid, &status, 0) < 0) {
		if (errno != EINTR) {
			wb_error("plot: gnuplot: %s", strerror(errno));
			goto out;
		}
	}
	pid = -1;
	if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !script_sent) {
		char line[512];
		int shown = 0;

		if (WIFSIGNALED(status))
			wb_error("plot: gnuplot failed: killed by signal %d", WTERMSIG(status));
		else if (WIFEXITED(status) && WEXITSTATUS(status) != 0)
			wb_error("plot: gnuplot failed with exit status %d%s", WEXITSTATUS(status),
			         ftell(errf) > 0 ? "; it said:" : "");
		else
			wb_error("plot: gnuplot stopped reading its script%s",
			         ftell(errf) > 0 ? "; it said:" : "");
		rewind(errf);
		while (shown < 40 && fgets(line, sizeof(line), errf)) {
			if (line[strspn(line, " \t\n")] == '\0')
				continue;
			fputs("  ", stderr);
			fputs(line, stderr);
			if (!strchr(line, '\n'))
				fputc('\n', stderr);
			shown++;
		}
		goto out;
	}
	struct stat st;
	if (stat(tmp, &st) < 0 || st.st_size == 0) {
		wb_error("plot: gnuplot exited without drawing %s", o->path);
		goto out;
	}
	if (rename(tmp, o->path) < 0) {
		wb_error("%s: %s", o->path, strerror(errno));
		goto out;
	}
	rc = WB_EXIT_OK;
out:
	if (pid > 0)
		while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
			;
	if (in[0] >= 0)
		close(in[0]);
	if (in[1] >= 0)
		close(in[1]);
	if (errf)
		fclose(errf);
	if (rc != WB_EXIT_OK)
		unlink(tmp);
	return rc;
}

/* ---- the database ----------------------------------------------------- */

static int parse_id(const char *arg, int64_t *ret)
{
	int64_t v = 0;
	const char *p = arg;

	if (*p == '\0')
		return -EINVAL;
	for (; *p; p++) {
		if (*p < '0' || *p > '9' || v > (INT64_MAX - 9) / 10)
			return -EINVAL;
		v = v * 10 + (*p - '0');
	}
	if (v <= 0)
		return -EINVAL;
	*ret = v;
	return 0;
}

/* "0.5" rather than "0.500000": angles, k, frequencies as a person writes
 * them. */
static const char *num(double x, char buf[32])
{
	snprintf(buf, 32, "%.6g", x);
	return buf;
}

/* Vein diameters as the paper writes them: [0.5, 1.0] mm. */
static const char *num_mm(double x, char buf[32])
{
	snprintf(buf, 32, x == floor(x) && fabs(x) < 1e6 ? "%.1f" : "%.6g", x);
	return buf;
}

/* ---- plot run ---------------------------------------------------------- */

/*
 * The script for the lift of one run: data block $lift with x, lift, lift
 * - sd, lift + sd (sd NaN when unknown: one repetition), then the plot.
 */
static void script_run(FILE *f, const struct output *o, const struct wb_store_run *run,
                       int64_t run_id, const struct wb_filter_settings *fs,
                       const struct wb_result *res, unsigned ncycles, bool phase)
{
	size_t m = res->samples_per_cycle;
	/* One cycle more than the ensemble has cannot be drawn; where there is
	 * a next cycle, its first point closes the last one shown. */
	size_t npts = ncycles * m + (ncycles < res->cycles ? 1 : 0);
	double period_ms = 1000.0 / res->freq_hz;
	double xmax = phase ? ncycles : ncycles * period_ms;
	bool band = res->lift_sd_n && res->reps > 1;

	fputs("$lift << EOD\n", f);
	for (size_t i = 0; i < npts; i++) {
		double x = phase ? (double)i / (double)m : (double)i * 1000.0 / res->ensemble_rate_hz;
		double y = res->lift_n[i];
		double sd = band ? res->lift_sd_n[i] : (double)NAN;
		gp_number(f, x);
		fputc(' ', f);
		gp_number(f, y);
		fputc(' ', f);
		gp_number(f, y - sd);
		fputc(' ', f);
		gp_number(f, y + sd);
		fputc('\n', f);
	}
	fputs("EOD\n", f);

	if (o->title) {
		fputs("set title ", f);
		gp_string(f, o->title);
		fputc('\n', f);
	} else {
		char title[1024], filter[256], inner[32], outer[32], freq[32], ampl[32], k[32],
		        atten[32], edge[32], mult[32];
		num(res->stopband_hz, edge);
		if (fs->cutoff_hz > 0)
			snprintf(filter, sizeof(filter), "%s Hz", edge);
		else
			snprintf(filter, sizeof(filter), "%s Hz (%s f)", edge, num(fs->cutoff_mult, mult));
		snprintf(title, sizeof(title),
		         "%s, veins [%s, %s] mm, %s Hz, amplitude %s°, k = %s (run %lld)\n"
		         "Chebyshev II, order %u, %s dB from %s, zero-phase; %zu repetitions",
		         run->layout ? run->layout : "?", num_mm(run->inner_mm, inner),
		         num_mm(run->outer_mm, outer), num(run->freq_hz, freq),
		         num(run->amplitude_deg, ampl), num(run->k, k), (long long)run_id, res->order,
		         num(res->atten_db, atten), filter, res->reps);
		fputs("set title ", f);
		gp_string(f, title);
		fputc('\n', f);
	}

	fprintf(f, "set xrange [0:%.9g]\n", xmax);
	if (phase) {
		fputs("set xlabel 't / T'\n", f);
		if (ncycles == 1)
			fputs("set xtics 0.1\n", f);
		else if (ncycles <= 4)
			fputs("set xtics 0.5\n", f);
		else if (ncycles <= 10)
			fputs("set xtics 1\n", f);
	} else
		fputs("set xlabel 'Time (ms)'\n", f);
	fputs("set ylabel 'Lift (N)'\n", f);
	fputs("set offsets 0, 0, graph 0.06, graph 0.06\n", f);
	/* Cycle boundaries, where several cycles are drawn. */
	for (unsigned j = 1; j < ncycles && ncycles <= 40; j++)
		fprintf(f,
		        "set arrow from %.9g, graph 0 to %.9g, graph 1 nohead back"
		        " linewidth 1 linecolor rgb '#9a9a9a' dashtype 2\n",
		        phase ? (double)j : j * period_ms, phase ? (double)j : j * period_ms);
	/* Under the plot, two columns: a lift curve fills the plot's width and
	 * height, and one row would not fit. */
	fputs("set key below center horizontal Left reverse maxcols 2 noopaque nobox width 2"
	      " samplen 2.5\n", f);
	fputs("set style line 1 linetype 1 linewidth 2 linecolor rgb '#000000'\n"
	      "set style line 2 linetype 1 linewidth 2 linecolor rgb '#4d4d4d' dashtype (9, 6)\n"
	      "set style fill solid 1.0 noborder\n",
	      f);
	fprintf(f, "mean_lift = %.9g\n", res->mean_lift_n);
	fputs("plot ", f);
	if (band) {
		/* Where repetitions agree the band hides under the curve: its
		 * widest point, in the key, says how wide it is. */
		double sd_max = 0;
		char label[128];
		for (size_t i = 0; i < npts; i++)
			if (isfinite(res->lift_sd_n[i]) && res->lift_sd_n[i] > sd_max)
				sd_max = res->lift_sd_n[i];
		snprintf(label, sizeof(label), "±1 sd, %zu reps (≤ %.2g N)", res->reps, sd_max);
		fputs("$lift using 1:3:4 with filledcurves linecolor rgb '#bdbdbd' title ", f);
		gp_string(f, label);
		fputs(", \\\n     ", f);
	}
	fputs("$lift using 1:2 with lines linestyle 1 title 'Ensemble average', \\\n"
	      "     mean_lift with lines linestyle 2 title ", f);
	{
		char label[128];
		if (isfinite(res->ci95_n))
			snprintf(label, sizeof(label), "Mean %.4g ± %.2g N (95 %%)",
			         res->mean_lift_n, res->ci95_n);
		else
			snprintf(label, sizeof(label), "Mean %.4g N", res->mean_lift_n);
		gp_string(f, label);
	}
	fputc('\n', f);
}

static int cmd_plot_run(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_CYCLES = 256, OPT_PHASE, OPT_ORDER, OPT_ATTEN, OPT_MULT, OPT_HZ, OPT_TITLE,
	       OPT_SIZE };
	static const struct option options[] = {
		{ "cycles", required_argument, NULL, OPT_CYCLES },
		{ "phase", no_argument, NULL, OPT_PHASE },
		{ "order", required_argument, NULL, OPT_ORDER },
		{ "atten", required_argument, NULL, OPT_ATTEN },
		{ "cutoff-mult", required_argument, NULL, OPT_MULT },
		{ "cutoff-hz", required_argument, NULL, OPT_HZ },
		{ "title", required_argument, NULL, OPT_TITLE },
		{ "size", required_argument, NULL, OPT_SIZE },
		{ "output", required_argument, NULL, 'o' },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct output o = { .width = DEFAULT_WIDTH, .height = DEFAULT_HEIGHT };
	static const char *const names[] = { "--order", "--atten", "--cutoff-mult", "--cutoff-hz" };
	struct wb_filter_opts fo = { 0 };
	unsigned ncycles = 1;
	bool phase = false;
	int64_t run_id;
	wb_store *s = NULL;
	wb_stored_run *sr = NULL;
	struct wb_filter_settings fs = { 0 };
	struct wb_result res;
	char *script = NULL;
	size_t script_len = 0;
	FILE *mem;
	int c, rc = WB_EXIT_BAD_INPUT;
	char why[1024];

	while ((c = getopt_long(argc, argv, ":ho:", options, NULL)) != -1) {
		switch (c) {
		case OPT_CYCLES:
			if (wb_opt_unsigned("--cycles", optarg, &ncycles) < 0)
				return WB_EXIT_BAD_INPUT;
			if (ncycles == 0) {
				wb_error("--cycles: expected 1 or more, got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			break;
		case OPT_PHASE:
			phase = true;
			break;
		case OPT_ORDER:
		case OPT_ATTEN:
		case OPT_MULT:
		case OPT_HZ:
			if (wb_filter_opts_set(&fo, names[c - OPT_ORDER], optarg) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_TITLE:
			o.title = optarg;
			break;
		case OPT_SIZE:
			if (parse_size(optarg, &o.width, &o.height) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case 'o':
			o.path = optarg;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("plot run", c, argv);
		}
	}
	if (argc - optind != 1) {
		wb_error("plot run: %s (see wingbench plot --help)",
		         argc - optind < 1 ? "missing RUN, the run's id" : "one RUN only");
		return WB_EXIT_BAD_INPUT;
	}
	if (parse_id(argv[optind], &run_id) < 0) {
		wb_error("plot run: RUN: expected a run id (a whole number above 0), got \"%s\"",
		         argv[optind]);
		return WB_EXIT_BAD_INPUT;
	}
	if (!o.path) {
		wb_error("plot run: -o FILE is required (FILE.png or FILE.svg)");
		return WB_EXIT_BAD_INPUT;
	}
	if (output_format(o.path, &o.format) < 0) {
		wb_error("%s: the picture's name must end in .png or .svg", o.path);
		return WB_EXIT_BAD_INPUT;
	}
	/* Checked before the database is opened; laid over the run's defaults
	 * once it is loaded. */
	if (wb_filter_opts_apply("plot run", &fo, &fs) < 0)
		return WB_EXIT_BAD_INPUT;

	s = wb_cmd_open_store(g, WB_STORE_READONLY);
	if (!s)
		return WB_EXIT_FAILURE;
	why[0] = '\0';
	sr = wb_stored_run_load(s, run_id, why, sizeof(why));
	if (!sr) {
		int e = errno;
		/* As replay: an unknown run, a run without repetitions, a trace
		 * missing or changed are bad input; the rest is a failure. */
		wb_error("plot run: %s", why[0] ? why : strerror(e));
		rc = e == EBADMSG || e == ENOENT || e == ENODATA ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
		goto out;
	}
	wb_stored_run_default_filter(sr, &fs);
	wb_filter_opts_apply("plot run", &fo, &fs);
	if (wb_analysis_run(wb_stored_run_analysis(sr), &fs, &res) < 0) {
		wb_error("plot run: run %lld: %s", (long long)run_id,
		         wb_analysis_error(wb_stored_run_analysis(sr)));
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}
	if (ncycles > res.cycles) {
		wb_error("plot run: --cycles %u: run %lld has %zu whole cycles (the fewest of any "
		         "repetition)",
		         ncycles, (long long)run_id, res.cycles);
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}

	mem = open_memstream(&script, &script_len);
	if (!mem) {
		wb_error("plot: %s", strerror(errno));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	script_run(mem, &o, wb_stored_run_info(sr), run_id, &fs, &res, ncycles, phase);
	if (ferror(mem) | fclose(mem)) {
		wb_error("plot: %s", strerror(ENOMEM));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	rc = render(&o, script, script_len);
out:
	free(script);
	wb_stored_run_free(sr);
	wb_store_close(s);
	return rc;
}

/* ---- plot compare ------------------------------------------------------ */

struct point {
	double freq_hz, value, ci95;
};

struct series {
	char *label;
	size_t n;
	struct point *pts;
};

struct collect {
	enum wb_store_group by;
	struct series *v;
	size_t n;
};

static int collect_row(const struct wb_store_compare_row *row, void *userdata)
{
	struct collect *c = userdata;
	struct series *v = realloc(c->v, (c->n + 1) * sizeof(*v)), *sr;
	char label[256], a[32], b[32];

	if (!v)
		return -ENOMEM;
	c->v = v;
	sr = &v[c->n];
	*sr = (struct series){ 0 };
	if (c->by == WB_STORE_BY_LAYOUT)
		snprintf(label, sizeof(label), "%s", row->layout ? row->layout : "?");
	else
		snprintf(label, sizeof(label), "[%s, %s] mm", num_mm(row->inner_mm, a),
		         num_mm(row->outer_mm, b));
	sr->label = strdup(label);
	sr->pts = calloc(row->ncols ? row->ncols : 1, sizeof(*sr->pts));
	if (!sr->label || !sr->pts) {
		free(sr->label);
		free(sr->pts);
		return -ENOMEM;
	}
	c->n++;
	for (size_t i = 0; i < row->ncols; i++) {
		const struct wb_store_compare_cell *cell = &row->cells[i];
		if (cell->run_id <= 0 || !isfinite(cell->value))
			continue;
		sr->pts[sr->n++] = (struct point){ row->freqs_hz[i], cell->value, cell->ci95 };
	}
	return 0;
}

static const char *metric_label(enum wb_store_metric m)
{
	switch (m) {
	case WB_STORE_METRIC_MEAN_LIFT_N:
		return "Mean lift (N)";
	case WB_STORE_METRIC_PEAK_LIFT_N:
		return "Peak lift (N)";
	case WB_STORE_METRIC_LIFT_PER_WATT:
		return "Lift per watt (N/W)";
	case WB_STORE_METRIC_POWER_LOADING_G_PER_W:
		return "Power loading (g/W)";
	default:
		return "?";
	}
}

static const char *metric_title(enum wb_store_metric m)
{
	switch (m) {
	case WB_STORE_METRIC_MEAN_LIFT_N:
		return "Mean lift";
	case WB_STORE_METRIC_PEAK_LIFT_N:
		return "Peak lift";
	case WB_STORE_METRIC_LIFT_PER_WATT:
		return "Lift per watt";
	case WB_STORE_METRIC_POWER_LOADING_G_PER_W:
		return "Power loading";
	default:
		return "?";
	}
}

/*
 * Line styles that stay apart in grey print: eight colours (black and
 * Okabe-Ito's) that differ in lightness, and twelve point shapes, filled
 * then open, so that no two of the first 24 lines look alike. Lines stay
 * solid: a dash pattern would dash the error bars too.
 */
static const char *const series_rgb[] = {
	"#000000", "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#666666",
};
/* circle, square, triangle, diamond, inverted triangle, pentagon; filled,
 * then open. */
static const int series_pt[] = { 7, 5, 9, 13, 11, 15, 6, 4, 8, 12, 10, 14 };
#define N_SERIES_STYLES 24

static void gp_series_styles(FILE *f, size_t n)
{
	size_t ncol = sizeof(series_rgb) / sizeof(series_rgb[0]);
	size_t npt = sizeof(series_pt) / sizeof(series_pt[0]);

	for (size_t i = 0; i < n && i < N_SERIES_STYLES; i++)
		fprintf(f,
		        "set style line %zu linetype 1 linewidth 2 linecolor rgb '%s'"
		        " pointtype %d pointsize pt_size\n",
		        i + 1, series_rgb[i % ncol], series_pt[i % npt]);
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return (x > y) - (x < y);
}

static void script_compare(FILE *f, const struct output *o, const struct collect *c,
                           enum wb_store_metric metric, const struct wb_store_run_filter *flt)
{
	double ticks[MAX_FREQS], gap = INFINITY, dodge = 0;
	size_t nticks = 0;
	bool any_ci = false;
	char a[32], b[32];

	/* The columns that have a point, in order. */
	for (size_t i = 0; i < c->n; i++)
		for (size_t j = 0; j < c->v[i].n; j++) {
			const struct point *p = &c->v[i].pts[j];
			bool seen = false;
			any_ci |= isfinite(p->ci95);
			for (size_t k = 0; k < nticks; k++)
				seen |= fabs(ticks[k] - p->freq_hz) <= WB_STORE_REL_TOL * p->freq_hz;
			if (!seen && nticks < MAX_FREQS)
				ticks[nticks++] = p->freq_hz;
		}
	qsort(ticks, nticks, sizeof(ticks[0]), cmp_double);
	for (size_t k = 1; k < nticks; k++)
		gap = fmin(gap, ticks[k] - ticks[k - 1]);
	double lo = ticks[0], hi = ticks[nticks - 1];
	double span = hi - lo;
	if (!(span > 0))
		span = hi > 4 ? 0.5 * hi : 2;
	if (!isfinite(gap))
		gap = span;
	/* Groups measured at the same frequencies would hide each other's
	 * bars: each line is moved sideways a little, at most 4 % of the
	 * spacing of the frequencies, the whole spread within 16 % of it. */
	if (c->n > 1)
		dodge = fmin(0.04 * gap, 0.16 * gap / (double)(c->n - 1));

	for (size_t i = 0; i < c->n; i++) {
		const struct series *sr = &c->v[i];
		double dx = ((double)i - 0.5 * (double)(c->n - 1)) * dodge;
		fprintf(f, "$s%zu << EOD\n", i + 1);
		for (size_t j = 0; j < sr->n; j++) {
			const struct point *p = &sr->pts[j];
			gp_number(f, p->freq_hz + dx);
			fputc(' ', f);
			gp_number(f, p->value);
			fputc(' ', f);
			gp_number(f, p->ci95);
			fputc('\n', f);
		}
		fputs("EOD\n", f);
	}

	if (o->title) {
		fputs("set title ", f);
		gp_string(f, o->title);
		fputc('\n', f);
	} else {
		char title[1024], only[512] = "";
		size_t len = 0;
		if (flt->layout)
			len += (size_t)snprintf(only + len, sizeof(only) - len, ", %s", flt->layout);
		if (flt->inner_mm > 0 && len < sizeof(only))
			len += (size_t)snprintf(only + len, sizeof(only) - len, ", veins [%s, %s] mm",
			                        num_mm(flt->inner_mm, a), num_mm(flt->outer_mm, b));
		if (flt->amplitude_deg > 0 && len < sizeof(only))
			len += (size_t)snprintf(only + len, sizeof(only) - len, ", amplitude %s°",
			                        num(flt->amplitude_deg, a));
		if (flt->k > 0 && len < sizeof(only))
			snprintf(only + len, sizeof(only) - len, ", k = %s", num(flt->k, a));
		snprintf(title, sizeof(title), "%s by %s%s\n%s", metric_title(metric),
		         c->by == WB_STORE_BY_LAYOUT ? "wing layout" : "vein diameters", only,
		         any_ci ? "newest run per frequency, default analysis; bars: 95 % CI (Student t)"
		                : "newest run per frequency, default analysis");
		fputs("set title ", f);
		gp_string(f, title);
		fputc('\n', f);
	}

	/* The measured frequencies as the ticks, as the paper has them, when
	 * they are few; a margin so that the end points and their bars are not
	 * on the axes. */
	fprintf(f, "set xrange [%.9g:%.9g]\n", lo - 0.08 * span, hi + 0.08 * span);
	if (nticks <= 12) {
		fputs("set xtics (", f);
		for (size_t i = 0; i < nticks; i++)
			fprintf(f, "%s%.6g", i ? ", " : "", ticks[i]);
		fputs(")\nunset mxtics\n", f);
	}
	fputs("set xlabel 'Flapping frequency (Hz)'\n", f);
	fputs("set ylabel ", f);
	gp_string(f, metric_label(metric));
	fputc('\n', f);
	fputs("set offsets 0, 0, graph 0.08, graph 0.08\n", f);
	fputs("set bars 1.5\n", f);
	/* Beside the plot: a legend of ten layouts (Fig. 13 b) inside it would
	 * sit on the data. */
	fputs("set key outside right top vertical Left reverse width 1\n", f);
	gp_series_styles(f, c->n);

	fputs("plot ", f);
	for (size_t i = 0; i < c->n; i++) {
		const struct series *sr = &c->v[i];
		bool all_ci = sr->n > 0;
		size_t ls = i % N_SERIES_STYLES + 1;

		for (size_t j = 0; j < sr->n; j++)
			all_ci &= isfinite(sr->pts[j].ci95);
		if (i)
			fputs(", \\\n     ", f);
		/* yerrorlines where every point has its interval; else the line
		 * with points and bars where there are some (one repetition, or a
		 * metric without an interval): a NaN would break the line. */
		if (all_ci)
			fprintf(f, "$s%zu using 1:2:3 with yerrorlines linestyle %zu title ", i + 1, ls);
		else
			fprintf(f, "$s%zu using 1:2 with linespoints linestyle %zu title ", i + 1, ls);
		gp_string(f, sr->label);
		if (!all_ci && any_ci)
			fprintf(f, ", \\\n     $s%zu using 1:2:3 with yerrorbars linestyle %zu notitle",
			        i + 1, ls);
	}
	fputc('\n', f);
}

/* --freq HZ[,HZ...]: appends to freqs[*n]; repeatable. */
static int parse_freqs(const char *arg, double *freqs, size_t *n)
{
	const char *p = arg;

	for (;;) {
		const char *comma = strchr(p, ',');
		size_t len = comma ? (size_t)(comma - p) : strlen(p);
		char item[64];
		double v;

		if (len == 0 || len >= sizeof(item)) {
			wb_error("--freq: expected HZ[,HZ...], got \"%s\"", arg);
			return -EINVAL;
		}
		memcpy(item, p, len);
		item[len] = '\0';
		if (wb_opt_double("--freq", item, &v) < 0)
			return -EINVAL;
		if (!(v > 0)) {
			wb_error("--freq: a frequency must be above 0 Hz, got \"%s\"", item);
			return -EINVAL;
		}
		if (*n >= MAX_FREQS) {
			wb_error("--freq: at most %d frequencies", MAX_FREQS);
			return -EINVAL;
		}
		freqs[(*n)++] = v;
		if (!comma)
			return 0;
		p = comma + 1;
	}
}

static int cmd_plot_compare(int argc, char **argv, const struct wb_globals *g)
{
	enum { OPT_BY = 256, OPT_METRIC, OPT_FREQ, OPT_WING, OPT_VEINS, OPT_AMPLITUDE, OPT_K,
	       OPT_TITLE, OPT_SIZE };
	static const struct option options[] = {
		{ "by", required_argument, NULL, OPT_BY },
		{ "metric", required_argument, NULL, OPT_METRIC },
		{ "freq", required_argument, NULL, OPT_FREQ },
		{ "wing", required_argument, NULL, OPT_WING },
		{ "veins", required_argument, NULL, OPT_VEINS },
		{ "amplitude", required_argument, NULL, OPT_AMPLITUDE },
		{ "k", required_argument, NULL, OPT_K },
		{ "title", required_argument, NULL, OPT_TITLE },
		{ "size", required_argument, NULL, OPT_SIZE },
		{ "output", required_argument, NULL, 'o' },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct output o = { .width = DEFAULT_WIDTH, .height = DEFAULT_HEIGHT };
	struct wb_store_run_filter flt = { 0 };
	struct collect col = { 0 };
	enum wb_store_metric metric = WB_STORE_METRIC_MEAN_LIFT_N;
	bool have_by = false;
	double freqs[MAX_FREQS];
	size_t nfreqs = 0, npoints = 0;
	wb_store *s = NULL;
	char *script = NULL;
	size_t script_len = 0;
	FILE *mem;
	int c, r, rc = WB_EXIT_BAD_INPUT;

	while ((c = getopt_long(argc, argv, ":ho:", options, NULL)) != -1) {
		switch (c) {
		case OPT_BY:
			if (strcmp(optarg, "layout") == 0)
				col.by = WB_STORE_BY_LAYOUT;
			else if (strcmp(optarg, "veins") == 0)
				col.by = WB_STORE_BY_VEINS;
			else {
				wb_error("--by: expected layout or veins, got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			have_by = true;
			break;
		case OPT_METRIC:
			if (wb_store_metric_from_name(optarg, &metric) < 0) {
				wb_error("--metric: expected mean_lift_n, peak_lift_n, lift_per_watt or "
				         "power_loading_g_per_w, got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			break;
		case OPT_FREQ:
			if (parse_freqs(optarg, freqs, &nfreqs) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_WING:
			if (wb_store_layout_parse(optarg, NULL, NULL) < 0) {
				wb_error("--wing: expected a layout name such as Wing8235 or Wing00, "
				         "got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			flt.layout = optarg;
			break;
		case OPT_VEINS:
			if (wb_opt_veins("--veins", optarg, &flt.inner_mm, &flt.outer_mm) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case OPT_AMPLITUDE:
			if (wb_opt_double("--amplitude", optarg, &flt.amplitude_deg) < 0)
				return WB_EXIT_BAD_INPUT;
			if (!(flt.amplitude_deg > 0 && flt.amplitude_deg < 180)) {
				wb_error("--amplitude: expected 0 < DEG < 180, got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			break;
		case OPT_K:
			if (wb_opt_double("--k", optarg, &flt.k) < 0)
				return WB_EXIT_BAD_INPUT;
			if (!(flt.k >= 1)) {
				wb_error("--k: expected 1 or more, got \"%s\"", optarg);
				return WB_EXIT_BAD_INPUT;
			}
			break;
		case OPT_TITLE:
			o.title = optarg;
			break;
		case OPT_SIZE:
			if (parse_size(optarg, &o.width, &o.height) < 0)
				return WB_EXIT_BAD_INPUT;
			break;
		case 'o':
			o.path = optarg;
			break;
		case 'h':
			usage(stdout);
			return WB_EXIT_OK;
		default:
			return wb_opt_failed("plot compare", c, argv);
		}
	}
	if (optind < argc) {
		wb_error("plot compare: unexpected argument \"%s\" (see wingbench plot --help)",
		         argv[optind]);
		return WB_EXIT_BAD_INPUT;
	}
	if (!have_by) {
		wb_error("plot compare: --by layout or --by veins is required");
		return WB_EXIT_BAD_INPUT;
	}
	if (!o.path) {
		wb_error("plot compare: -o FILE is required (FILE.png or FILE.svg)");
		return WB_EXIT_BAD_INPUT;
	}
	if (output_format(o.path, &o.format) < 0) {
		wb_error("%s: the picture's name must end in .png or .svg", o.path);
		return WB_EXIT_BAD_INPUT;
	}

	s = wb_cmd_open_store(g, WB_STORE_READONLY);
	if (!s)
		return WB_EXIT_FAILURE;
	r = wb_store_compare(s, col.by, metric, &flt, nfreqs ? freqs : NULL, nfreqs, collect_row,
	                     &col);
	if (r < 0) {
		wb_error("plot compare: %s", r == -ENOMEM ? strerror(ENOMEM) : wb_store_error(s));
		rc = r == -EINVAL ? WB_EXIT_BAD_INPUT : WB_EXIT_FAILURE;
		goto out;
	}
	for (size_t i = 0; i < col.n; i++)
		npoints += col.v[i].n;
	if (npoints == 0) {
		wb_error("plot compare: nothing to draw: no done run with a default analysis%s in %s",
		         flt.layout || flt.inner_mm > 0 || flt.amplitude_deg > 0 || flt.k > 0 || nfreqs
		                 ? " matches" : "",
		         wb_store_path(s));
		rc = WB_EXIT_BAD_INPUT;
		goto out;
	}

	mem = open_memstream(&script, &script_len);
	if (!mem) {
		wb_error("plot: %s", strerror(errno));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	script_compare(mem, &o, &col, metric, &flt);
	if (ferror(mem) | fclose(mem)) {
		wb_error("plot: %s", strerror(ENOMEM));
		rc = WB_EXIT_FAILURE;
		goto out;
	}
	rc = render(&o, script, script_len);
out:
	free(script);
	for (size_t i = 0; i < col.n; i++) {
		free(col.v[i].label);
		free(col.v[i].pts);
	}
	free(col.v);
	wb_store_close(s);
	return rc;
}

int wb_cmd_plot(int argc, char **argv, const struct wb_globals *g)
{
	if (argc < 2) {
		wb_error("plot: expected run or compare (see wingbench plot --help)");
		return WB_EXIT_BAD_INPUT;
	}
	if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
		usage(stdout);
		return WB_EXIT_OK;
	}
	/* The subcommand's options are its own: getopt starts after it. */
	if (strcmp(argv[1], "run") == 0)
		return cmd_plot_run(argc - 1, argv + 1, g);
	if (strcmp(argv[1], "compare") == 0)
		return cmd_plot_compare(argc - 1, argv + 1, g);
	wb_error("plot: %s: expected run or compare (see wingbench plot --help)", argv[1]);
	return WB_EXIT_BAD_INPUT;
}
