/* SPDX-License-Identifier: GPL-3.0-or-later */
/* compare and plot compare: their options and their table (comparison.h). */
#include "comparison.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "commands.h"

static int take_option(struct wb_compare_query *q, int c, const char *arg)
{
	static const char *const filter_opts[] = { "--order", "--atten", "--cutoff-mult",
		                                   "--cutoff-hz" };
	int v;

	switch (c) {
	case WB_CMP_OPT_BY:
		if (wb_opt_by(arg, &v) < 0)
			return -EINVAL;
		q->by = (enum wb_store_group)v;
		q->have_by = true;
		return 0;
	case WB_CMP_OPT_METRIC:
		if (wb_opt_metric(arg, &v) < 0)
			return -EINVAL;
		q->metric = (enum wb_store_metric)v;
		return 0;
	case WB_CMP_OPT_FREQ:
		return wb_opt_freqs(arg, &q->freqs, &q->nfreqs);
	case WB_CMP_OPT_WING:
		if (wb_store_layout_parse(arg, NULL, NULL) < 0) {
			wb_errorf("--wing: expected a layout name such as Wing8235 or Wing00, "
			          "got \"%s\"",
			          arg);
			return -EINVAL;
		}
		q->flt.layout = arg;
		return 0;
	case WB_CMP_OPT_VEINS:
		return wb_opt_veins("--veins", arg, &q->flt.inner_mm, &q->flt.outer_mm);
	case WB_CMP_OPT_AMPLITUDE:
		if (wb_opt_double("--amplitude", arg, &q->flt.amplitude_deg) < 0)
			return -EINVAL;
		if (!(q->flt.amplitude_deg > 0 && q->flt.amplitude_deg < 180)) {
			wb_errorf("--amplitude: expected 0 < DEG < 180, got \"%s\"", arg);
			return -EINVAL;
		}
		return 0;
	case WB_CMP_OPT_K:
		if (wb_opt_double("--k", arg, &q->flt.k) < 0)
			return -EINVAL;
		if (!(q->flt.k >= 1)) {
			wb_errorf("--k: expected 1 or more, got \"%s\"", arg);
			return -EINVAL;
		}
		return 0;
	case WB_CMP_OPT_SIM:
		q->include_sim = true;
		return 0;
	case WB_CMP_OPT_ORDER:
	case WB_CMP_OPT_ATTEN:
	case WB_CMP_OPT_MULT:
	case WB_CMP_OPT_HZ:
		q->have_fo = true;
		return wb_opt_filter(&q->fo, filter_opts[c - WB_CMP_OPT_ORDER], arg);
	default:
		return 1;
	}
}

int wb_compare_option(struct wb_compare_query *q, int c, const char *arg, const char *cmd,
                      char **argv)
{
	int r = take_option(q, c, arg);

	if (r > 0)
		return wb_opt_failed(cmd, c, argv);
	return r == -ENOMEM ? WB_EXIT_FAILURE : r < 0 ? WB_EXIT_BAD_INPUT : WB_EXIT_OK;
}

int wb_compare_query_check(const struct wb_compare_query *q, const char *cmd)
{
	wb_error e;

	if (!q->have_by) {
		wb_errorf("%s: --by is required: layout or veins", cmd);
		return -EINVAL;
	}
	if (q->by == WB_STORE_BY_LAYOUT && q->flt.layout) {
		wb_errorf("--wing: %s --by layout compares layouts; --wing chooses the layout "
		          "of --by veins (--veins chooses the vein pair of --by layout)",
		          cmd);
		return -EINVAL;
	}
	if (q->by == WB_STORE_BY_VEINS && q->flt.inner_mm > 0) {
		wb_errorf("--veins: %s --by veins compares vein pairs; --veins chooses the pair "
		          "of --by layout (--wing chooses the layout of --by veins)",
		          cmd);
		return -EINVAL;
	}
	if (q->have_fo && wb_filter_override_check(&q->fo, &e) < 0) {
		wb_fail(&e);
		return -EINVAL;
	}
	return 0;
}

void wb_compare_query_clear(struct wb_compare_query *q)
{
	free(q->freqs);
	q->freqs = NULL;
	q->nfreqs = 0;
}

static int collect(const struct wb_store_compare_row *in, void *userdata)
{
	struct wb_compare_table *t = userdata;
	struct wb_store_compare_row *r;
	struct wb_store_compare_cell *cells;

	if (!t->freqs_hz) {
		t->freqs_hz = malloc((in->ncols ? in->ncols : 1) * sizeof(double));
		if (!t->freqs_hz)
			return -ENOMEM;
		memcpy(t->freqs_hz, in->freqs_hz, in->ncols * sizeof(double));
		t->ncols = in->ncols;
	}
	if (t->n == t->cap) {
		size_t cap = t->cap ? 2 * t->cap : 16;
		struct wb_store_compare_row *v = realloc(t->rows, cap * sizeof(*v));
		if (!v)
			return -ENOMEM;
		t->rows = v;
		t->cap = cap;
	}
	cells = malloc((in->ncols ? in->ncols : 1) * sizeof(*cells));
	char *layout = strdup(in->layout);
	if (!cells || !layout) {
		free(cells);
		free(layout);
		return -ENOMEM;
	}
	memcpy(cells, in->cells, in->ncols * sizeof(*cells));
	r = &t->rows[t->n++];
	*r = *in;
	r->layout = layout;
	r->cells = cells;
	r->freqs_hz = t->freqs_hz;
	return 0;
}

int wb_compare_read(wb_store *s, const struct wb_compare_query *q, struct wb_compare_table *ret,
                    wb_error *ret_err)
{
	int r;

	*ret = (struct wb_compare_table){ 0 };
	struct wb_store_run_filter flt = q->flt;
	flt.no_sim = !q->include_sim;
	r = wb_store_compare(s, q->by, q->metric, &flt, q->freqs, q->nfreqs,
	                     q->have_fo ? &q->fo : NULL, collect, ret, ret_err);
	if (r == -ENOMEM)
		wb_error_errno(ret_err, ENOMEM, NULL);
	if (r == 0 && !ret->freqs_hz && q->nfreqs > 0) {
		/* No row: the columns asked for. */
		ret->freqs_hz = malloc(q->nfreqs * sizeof(double));
		if (!ret->freqs_hz)
			r = wb_error_errno(ret_err, ENOMEM, NULL);
		else {
			memcpy(ret->freqs_hz, q->freqs, q->nfreqs * sizeof(double));
			ret->ncols = q->nfreqs;
		}
	}
	if (r < 0)
		wb_compare_table_clear(ret);
	return r;
}

bool wb_compare_table_starts(const struct wb_compare_table *t, enum wb_store_group by, size_t i)
{
	return i == 0 || !wb_store_compare_same_table(by, &t->rows[i - 1], &t->rows[i]);
}

void wb_compare_table_name(const struct wb_store_compare_row *r, enum wb_store_group by, char *buf,
                           size_t size)
{
	if (by == WB_STORE_BY_LAYOUT)
		snprintf(buf, size, "veins %g/%g mm", r->inner_mm, r->outer_mm);
	else
		snprintf(buf, size, "%s", r->layout);
}

void wb_compare_table_clear(struct wb_compare_table *t)
{
	for (size_t i = 0; i < t->n; i++) {
		free((char *)t->rows[i].layout);
		free((struct wb_store_compare_cell *)t->rows[i].cells);
	}
	free(t->rows);
	free(t->freqs_hz);
	*t = (struct wb_compare_table){ 0 };
}
