/* SPDX-License-Identifier: GPL-3.0-or-later */
/* The gnuplot driver of wingbench plot: see gnuplot.h. */
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <spawn.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "atomicfile.h"
#include "commands.h"
#include "gnuplot.h"

extern char **environ;

int wb_plot_output_format(const char *path, enum wb_plot_format *ret)
{
	const char *dot = strrchr(path, '.');
	const char *slash = strrchr(path, '/');

	if (!dot || (slash && dot < slash) || dot == path || (slash && dot == slash + 1))
		return -EINVAL;
	if (strcasecmp(dot, ".png") == 0)
		*ret = WB_PLOT_PNG;
	else if (strcasecmp(dot, ".svg") == 0)
		*ret = WB_PLOT_SVG;
	else
		return -EINVAL;
	return 0;
}

int wb_plot_parse_size(const char *arg, unsigned *ret_w, unsigned *ret_h)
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
	wb_errorf("--size: expected WIDTHxHEIGHT in pixels, 200x150 to 10000x10000, got \"%s\"",
	          arg);
	return -EINVAL;
}

void wb_gp_string(FILE *f, const char *s)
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

void wb_gp_number(FILE *f, double x)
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
static void gp_preamble(FILE *f, const struct wb_plot_output *o, const char *tmp_path)
{
	/* The smaller of height and width sets it: a taller picture of
	 * stacked panels keeps the letters of one. */
	double scale = fmin((double)o->height / WB_PLOT_HEIGHT, (double)o->width / WB_PLOT_WIDTH);
	/* The svg terminal takes the font size in pixels and draws its points
	 * bigger: the same figure as the PNG needs these. */
	double font = (o->format == WB_PLOT_SVG ? 21.0 : 16.0) * scale;
	double lw = 1.0 * scale;

	fputs("set encoding utf8\n", f);
	if (o->format == WB_PLOT_PNG)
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
	fprintf(f, "pt_size = %.2f\n", o->format == WB_PLOT_SVG ? 0.8 : 1.5);
	fputs("set output ", f);
	wb_gp_string(f, tmp_path);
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

int wb_plot_output_option(struct wb_plot_output *o, int c, const char *arg)
{
	switch (c) {
	case WB_PLOT_OPT_TITLE:
		o->title = arg;
		return 0;
	case WB_PLOT_OPT_SIZE:
		o->size_given = true;
		return wb_plot_parse_size(arg, &o->width, &o->height);
	case WB_PLOT_OPT_FORCE:
		o->force = true;
		return 0;
	case 'o':
		o->path = arg;
		return 0;
	default:
		return 1;
	}
}

int wb_plot_output_check(struct wb_plot_output *o, const char *cmd)
{
	if (!o->path) {
		wb_errorf("%s: -o FILE is required (FILE.png or FILE.svg)", cmd);
		return -EINVAL;
	}
	if (wb_plot_output_format(o->path, &o->format) < 0) {
		wb_errorf("%s: the picture's name must end in .png or .svg", o->path);
		return -EINVAL;
	}
	return 0;
}

void wb_gp_title(FILE *f, const struct wb_plot_output *o, const char *made)
{
	fputs("set title ", f);
	wb_gp_string(f, o->title ? o->title : made);
	fputc('\n', f);
}

/* The XML text of s, escaped, into f. */
static void xml_text(FILE *f, const char *s)
{
	for (; *s; s++) {
		unsigned char ch = (unsigned char)*s;
		if (ch == '&')
			fputs("&amp;", f);
		else if (ch == '<')
			fputs("&lt;", f);
		else if (ch == '>')
			fputs("&gt;", f);
		else if (ch == '\n')
			fputs(" - ", f);
		else if (ch >= 0x20 && ch != 0x7f)
			fputc(ch, f);
	}
}

/* gnuplot's svg terminal titles every picture "Gnuplot": the picture's
 * own title instead, in the file gnuplot wrote at path. 0 or -errno. */
static int svg_set_title(const char *path, const char *title)
{
	static const char tag[] = "<title>Gnuplot</title>";
	char *text = NULL, *at;
	size_t len = 0;
	FILE *f;
	int r = 0;

	f = fopen(path, "r");
	if (!f)
		return -errno;
	{
		FILE *m = open_memstream(&text, &len);
		char buf[65536];
		size_t n;
		if (!m) {
			fclose(f);
			return -ENOMEM;
		}
		while ((n = fread(buf, 1, sizeof(buf), f)) > 0)
			fwrite(buf, 1, n, m);
		r = ferror(f) ? -EIO : 0;
		if (fclose(m) != 0)
			r = -ENOMEM;
	}
	fclose(f);
	if (r == 0 && text && (at = strstr(text, tag))) {
		f = fopen(path, "w");
		if (!f)
			r = -errno;
		else {
			fwrite(text, 1, (size_t)(at - text), f);
			fputs("<title>", f);
			xml_text(f, title);
			fputs("</title>", f);
			fputs(at + sizeof(tag) - 1, f);
			r = ferror(f) | fclose(f) ? -EIO : 0;
		}
	}
	free(text);
	return r;
}

static int render(const struct wb_plot_output *o, const char *script, size_t script_len,
                  const char *title)
{
	wb_atomic_file *out;
	const char *tmp;
	wb_error e;
	int fd, in[2] = { -1, -1 }, rc = WB_EXIT_FAILURE, status;
	FILE *errf = NULL, *pipe_f = NULL;
	pid_t pid = -1;
	posix_spawn_file_actions_t fa;
	posix_spawnattr_t attr;
	sigset_t dflt;
	struct sigaction ign = { .sa_handler = SIG_IGN }, old_pipe;
	bool script_sent = false;
	char *const args[] = { (char *)"gnuplot", (char *)"--default-settings", NULL };

	out = wb_atomic_file_open(o->path, o->force ? 0 : WB_ATOMIC_NOREPLACE, &e);
	if (!out) {
		if (e.code == EEXIST) {
			wb_errorf("%s: exists, not overwritten (--force replaces it)", o->path);
			return WB_EXIT_BAD_INPUT;
		}
		return wb_fail(&e);
	}
	/* gnuplot writes the picture itself, by name. */
	tmp = wb_atomic_file_path(out);

	/* gnuplot's own messages: kept in memory (no file anywhere) and shown
	 * only when it fails, so that its warnings do not pass for ours. */
	fd = memfd_create("gnuplot-messages", MFD_CLOEXEC);
	errf = fd >= 0 ? fdopen(fd, "w+") : NULL;
	if (!errf || pipe2(in, O_CLOEXEC) < 0) {
		wb_errorf("plot: %s", strerror(errno));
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
			wb_errorf("plot: gnuplot not found in PATH: install gnuplot "
			          "(Debian: gnuplot-nox) to draw pictures");
		else
			wb_errorf("plot: cannot run gnuplot: %s", strerror(r));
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
			wb_errorf("plot: gnuplot: %s", strerror(errno));
			goto out;
		}
	}
	pid = -1;
	if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !script_sent) {
		char line[512];
		int shown = 0;

		if (WIFSIGNALED(status))
			wb_errorf("plot: gnuplot failed: killed by signal %d", WTERMSIG(status));
		else if (WIFEXITED(status) && WEXITSTATUS(status) != 0)
			wb_errorf("plot: gnuplot failed with exit status %d%s", WEXITSTATUS(status),
			          ftell(errf) > 0 ? "; it said:" : "");
		else
			wb_errorf("plot: gnuplot stopped reading its script%s",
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
	if (stat(tmp, &st) < 0 || (S_ISREG(st.st_mode) && st.st_size == 0)) {
		wb_errorf("plot: gnuplot exited without drawing %s", o->path);
		goto out;
	}
	if (o->format == WB_PLOT_SVG && S_ISREG(st.st_mode)) {
		int t = svg_set_title(tmp, o->title ? o->title : title);
		if (t < 0) {
			wb_errorf("plot: %s: %s", o->path, strerror(-t));
			goto out;
		}
	}
	r = wb_atomic_file_commit(out, &e);
	out = NULL;
	if (r < 0) {
		rc = wb_fail(&e);
		goto out;
	}
	/* What was written, as export says it. */
	printf("%s\n", o->path);
	rc = fflush(stdout) == 0 ? WB_EXIT_OK : WB_EXIT_FAILURE;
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
	wb_atomic_file_abort(out);
	return rc;
}

const char *wb_plot_num(double x, char buf[32])
{
	snprintf(buf, 32, "%.6g", x);
	return buf;
}

const char *wb_plot_num_mm(double x, char buf[32])
{
	snprintf(buf, 32, x == floor(x) && fabs(x) < 1e6 ? "%.1f" : "%.6g", x);
	return buf;
}

FILE *wb_plot_script_begin(struct wb_plot_script *sc)
{
	*sc = (struct wb_plot_script){ 0 };
	sc->f = open_memstream(&sc->text, &sc->len);
	if (!sc->f)
		wb_errorf("plot: %s", strerror(errno));
	return sc->f;
}

int wb_plot_script_render(const struct wb_plot_output *o, struct wb_plot_script *sc,
                          const char *title)
{
	int rc;

	if (ferror(sc->f) | fclose(sc->f)) {
		wb_errorf("plot: %s", strerror(ENOMEM));
		rc = WB_EXIT_FAILURE;
	} else {
		rc = render(o, sc->text, sc->len, title);
	}
	free(sc->text);
	*sc = (struct wb_plot_script){ 0 };
	return rc;
}
