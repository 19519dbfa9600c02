/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/*
 * The gnuplot driver of wingbench plot (tools/plot-run.c,
 * tools/plot-compare.c): the picture's file and terminal, gnuplot's
 * strings and numbers, the house style, and running gnuplot on a script.
 *
 * The script and its data go down a pipe (inline "$name << EOD" blocks):
 * nothing is written to a temporary data file. gnuplot draws into the
 * temporary file of lib/basic/atomicfile.h, made the picture when gnuplot
 * exits 0: a failure never leaves a half-written picture.
 */

#include <stdbool.h>
#include <stdio.h>

#define WB_PLOT_WIDTH 1200
#define WB_PLOT_HEIGHT 760

enum wb_plot_format { WB_PLOT_PNG, WB_PLOT_SVG };

/* The picture to draw. */
struct wb_plot_output {
	const char *path;
	enum wb_plot_format format;
	unsigned width, height;
	bool size_given;   /* --size */
	bool force;        /* --force: an existing picture is replaced */
	const char *title; /* NULL: made from the data; "": none */
};

/* The options both pictures take, after their own: --title, --size,
 * --force, -o/--output, --help. Option ids of their own stay below 0x200. */
enum { WB_PLOT_OPT_TITLE = 0x200, WB_PLOT_OPT_SIZE, WB_PLOT_OPT_FORCE };
#define WB_PLOT_OPTIONS \
	{ "title", required_argument, NULL, WB_PLOT_OPT_TITLE }, \
		{ "size", required_argument, NULL, WB_PLOT_OPT_SIZE }, \
		{ "force", no_argument, NULL, WB_PLOT_OPT_FORCE }, \
		{ "output", required_argument, NULL, 'o' }, { "help", no_argument, NULL, 'h' }, \
	{ \
		0 \
	}

/* Takes getopt's answer c for --title, --size, --force or -o: 0, or -EINVAL (said)
 * for a bad value; 1 for another c (the caller's own). */
int wb_plot_output_option(struct wb_plot_output *o, int c, const char *arg);

/* After the options, for subcommand cmd ("plot run"): -o given, naming
 * a .png or .svg. Prints what is wrong and returns -EINVAL. */
int wb_plot_output_check(struct wb_plot_output *o, const char *cmd);

/* "set title ..." of the picture: o->title when given, else made. */
void wb_gp_title(FILE *f, const struct wb_plot_output *o, const char *made);

/* The format a picture's name asks for: .png or .svg (any case);
 * -EINVAL for another. */
int wb_plot_output_format(const char *path, enum wb_plot_format *ret);

/* --size WxH, 200x150 to 10000x10000 pixels; prints and returns -EINVAL
 * for another. */
int wb_plot_parse_size(const char *arg, unsigned *ret_w, unsigned *ret_h);

/* A gnuplot double-quoted string: backslash and quote escaped, a newline
 * gnuplot's \n (a line break in a title), other control characters made
 * spaces. */
void wb_gp_string(FILE *f, const char *s);

/* A number as a data value: NaN is gnuplot's missing value. */
void wb_gp_number(FILE *f, double x);

/* "0.5" rather than "0.500000": angles, k, frequencies as a person writes
 * them; vein diameters as the paper writes them: [0.5, 1.0] mm. */
const char *wb_plot_num(double x, char buf[32]);
const char *wb_plot_num_mm(double x, char buf[32]);

/* A gnuplot script being written, in memory. */
struct wb_plot_script {
	FILE *f;
	char *text;
	size_t len;
};

/* Begins a script: the stream to write it to (without its terminal and
 * output lines, which the driver writes), or NULL (said). */
FILE *wb_plot_script_begin(struct wb_plot_script *sc);

/*
 * Ends the script and runs gnuplot on it, putting the picture at o->path
 * (an existing file only with o->force) and printing that path on
 * standard output; an SVG gets title as its <title> (gnuplot writes
 * "Gnuplot"). Frees the script. Returns an exit status; has said what went
 * wrong.
 */
int wb_plot_script_render(const struct wb_plot_output *o, struct wb_plot_script *sc,
                          const char *title);
