/* SPDX-License-Identifier: GPL-3.0-or-later */
#pragma once

/* The two pictures of wingbench plot (tools/cmd-plot.c dispatches):
 * argv[0] is "run" or "compare", the rest their options. */

#include <stdio.h>

#include "commands.h"

/* The --help text of both. */
void wb_plot_usage(FILE *f);

int wb_plot_run(int argc, char **argv, const struct wb_globals *g);
int wb_plot_compare(int argc, char **argv, const struct wb_globals *g);
