/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * The Chebyshev II design and both executions against SciPy's reference
 * in golden/filters (cases.json and one CSV a case). Accuracy as
 * golden/README.md requires: outputs within 1e-5 of the reference's peak,
 * responses within 0.01 dB where the reference is above -60 dB.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cheby2.h"
#include "sosfilt.h"

static char golden[4096];

struct ref {
	size_t n;
	double *x, *causal, *zero_phase;
};

static void ref_load(struct ref *r, const char *file)
{
	char path[4200], line[256];
	size_t cap = 1024;
	FILE *f;

	snprintf(path, sizeof(path), "%s/filters/%s", golden, file);
	f = fopen(path, "r");
	assert_non_null(f);
	assert_non_null(fgets(line, sizeof(line), f));
	assert_string_equal(line, "x,causal,zero_phase\n");
	r->n = 0;
	r->x = malloc(cap * sizeof(double));
	r->causal = malloc(cap * sizeof(double));
	r->zero_phase = malloc(cap * sizeof(double));
	while (fgets(line, sizeof(line), f)) {
		if (r->n == cap) {
			cap *= 2;
			r->x = realloc(r->x, cap * sizeof(double));
			r->causal = realloc(r->causal, cap * sizeof(double));
			r->zero_phase = realloc(r->zero_phase, cap * sizeof(double));
		}
		assert_int_equal(sscanf(line, "%lf,%lf,%lf", &r->x[r->n], &r->causal[r->n],
		                        &r->zero_phase[r->n]),
		                 3);
		r->n++;
	}
	fclose(f);
	assert_true(r->n > 100);
}

static void ref_free(struct ref *r)
{
	free(r->x);
	free(r->causal);
	free(r->zero_phase);
}

/* max |y - ref| / max |ref| */
static double rel_err(const double *y, const double *ref, size_t n)
{
	double e = 0, m = 0;
	for (size_t i = 0; i < n; i++) {
		e = fmax(e, fabs(y[i] - ref[i]));
		m = fmax(m, fabs(ref[i]));
	}
	return e / m;
}

static void check_case(json_t *c)
{
	unsigned order = (unsigned)json_integer_value(json_object_get(c, "order"));
	double as = json_number_value(json_object_get(c, "atten_db"));
	double fc = json_number_value(json_object_get(c, "stopband_hz"));
	double fs = json_number_value(json_object_get(c, "rate_hz"));
	const char *file = json_string_value(json_object_get(c, "file"));
	json_t *sos = json_object_get(c, "sos"), *resp = json_object_get(c, "response_db");
	wb_cheby2 *f = wb_cheby2_new(order, as, fc, fs);
	struct ref r;
	const char *key;
	json_t *v;

	assert_non_null(file);
	print_message("case %s: order %u, As %g dB, edge %g Hz, rate %g Hz\n", file, order, as, fc,
	              fs);
	assert_non_null(f);

	/* Same sections as SciPy, to rounding: the pairing and their order
	 * match, not only the transfer function. */
	assert_int_equal(wb_cheby2_sections(f), json_array_size(sos));
	for (size_t s = 0; s < json_array_size(sos); s++)
		for (size_t k = 0; k < 6; k++) {
			double want = json_number_value(json_array_get(json_array_get(sos, s), k));
			double got = wb_cheby2_sos(f)[s * 6 + k];
			if (fabs(got - want) > 1e-9 * fmax(1, fabs(want)))
				fail_msg("%s: sos[%zu][%zu] = %.17g, SciPy %.17g", file, s, k, got,
				         want);
		}

	json_object_foreach (resp, key, v) {
		double hz = strtod(key, NULL), want = json_number_value(v);
		double got = wb_cheby2_response_db(f, hz);
		if (want > -60 && fabs(got - want) > 0.01)
			fail_msg("%s: response at %g Hz %.6f dB, SciPy %.6f dB", file, hz, got,
			         want);
	}

	ref_load(&r, file);
	double *y = malloc(r.n * sizeof(double));
	assert_non_null(y);

	wb_sosfilt *s = wb_sosfilt_new(f);
	assert_non_null(s);
	wb_sosfilt_run(s, r.x, y, r.n);
	double e = rel_err(y, r.causal, r.n);
	print_message("  causal     max error %.3g of peak\n", e);
	assert_true(e <= 1e-5);

	/* One sample at a time gives the same as a block. */
	wb_sosfilt_reset(s);
	for (size_t i = 0; i < r.n; i++)
		y[i] = wb_sosfilt_step(s, r.x[i]);
	assert_true(rel_err(y, r.causal, r.n) <= 1e-5);
	wb_sosfilt_free(s);

	wb_filtfilt *z = wb_filtfilt_new(f, r.n);
	assert_non_null(z);
	assert_int_equal(wb_filtfilt_run(z, r.x, y, r.n), 0);
	e = rel_err(y, r.zero_phase, r.n);
	print_message("  zero-phase max error %.3g of peak\n", e);
	assert_true(e <= 1e-5);
	wb_filtfilt_free(z);

	free(y);
	ref_free(&r);
	wb_cheby2_free(f);
}

static void test_golden_cases(void **state)
{
	char path[4200];
	json_error_t err;
	json_t *cases, *c;
	size_t i;

	snprintf(path, sizeof(path), "%s/filters/cases.json", golden);
	cases = json_load_file(path, 0, &err);
	if (!cases)
		fail_msg("%s:%d: %s", path, err.line, err.text);
	assert_true(json_array_size(cases) >= 5);
	json_array_foreach (cases, i, c)
		check_case(c);
	json_decref(cases);
}

int main(void)
{
	const char *g = getenv("WB_GOLDEN");
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_golden_cases),
	};

	snprintf(golden, sizeof(golden), "%s", g ? g : "../shared/golden");
	return cmocka_run_group_tests(tests, NULL, NULL);
}
