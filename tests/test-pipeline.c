/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/pipeline, lib/import and lib/storedrun: the one path of a run. A run
 * analysed from its files, imported, and replayed from its stored traces
 * gives the same results to the bit; saving keeps every analysis beside
 * the others; a changed trace is refused before it is parsed; a failed
 * import leaves nothing; every error names its file, line and field.
 *
 * The repetitions are three of ../shared/golden's run (the numbers are the
 * golden and SciPy tests' business; here they only have to agree with
 * themselves), and variations written by the test.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "csv.h"
#include "import.h"
#include "params.h"
#include "pipeline.h"
#include "repfile.h"
#include "rig.h"
#include "store.h"
#include "storedrun.h"

static char dir[] = "/tmp/test-pipeline-XXXXXX";
static const char *golden;

static const char *path_of(const char *name)
{
	static char buf[8][512];
	static int k;
	k = (k + 1) % 8;
	snprintf(buf[k], sizeof(buf[k]), "%s/%s", dir, name);
	return buf[k];
}

static const char *golden_of(const char *name)
{
	static char buf[4][512];
	static int k;
	k = (k + 1) % 4;
	snprintf(buf[k], sizeof(buf[k]), "%s/run-wing8235-20hz/%s", golden, name);
	return buf[k];
}

static const struct wb_run_params params = {
	.wing = "Wing8235",
	.inner_mm = 0.5,
	.outer_mm = 0.8,
	.mass_g = 1.55,
	.freq_hz = 20,
	.amplitude_deg = 45,
	.k = 1.282,
	.operator_name = "test",
};

static wb_rig *golden_rig(void)
{
	wb_error e;
	wb_rig *rig = wb_rig_read_file(golden_of("rig.ini"), &e);
	if (!rig)
		fail_msg("%s: %s", e.file, e.message);
	return rig;
}

static wb_store *new_store(const char *name)
{
	wb_error e;
	wb_store *s = wb_store_open(path_of(name), WB_STORE_CREATE, &e);
	if (!s)
		fail_msg("%s: %s", e.file, e.message);
	return s;
}

/* The scalars of two results agree to the bit. */
static void same_results(const struct wb_result *a, const struct wb_result *b)
{
	const double x[] = { a->mean_lift_n,
		             a->peak_lift_n,
		             a->min_lift_n,
		             a->rep_sd_n,
		             a->ci95_n,
		             a->mean_power_w,
		             a->energy_per_cycle_j,
		             a->lift_per_watt,
		             a->power_loading_g_per_w,
		             a->peak_lift_ci95_n,
		             a->lift_per_watt_ci95,
		             a->power_loading_ci95_g_per_w,
		             a->stopband_hz };
	const double y[] = { b->mean_lift_n,
		             b->peak_lift_n,
		             b->min_lift_n,
		             b->rep_sd_n,
		             b->ci95_n,
		             b->mean_power_w,
		             b->energy_per_cycle_j,
		             b->lift_per_watt,
		             b->power_loading_g_per_w,
		             b->peak_lift_ci95_n,
		             b->lift_per_watt_ci95,
		             b->power_loading_ci95_g_per_w,
		             b->stopband_hz };
	for (size_t i = 0; i < sizeof(x) / sizeof(x[0]); i++)
		if (memcmp(&x[i], &y[i], sizeof(double)) != 0)
			fail_msg("result %zu: %.17g != %.17g", i, x[i], y[i]);
	assert_int_equal(a->cycles, b->cycles);
	assert_int_equal(a->samples_per_cycle, b->samples_per_cycle);
	assert_int_equal(a->reps, b->reps);
	assert_memory_equal(a->rep_mean_lift_n, b->rep_mean_lift_n, a->reps * sizeof(double));
}

static const char *const reps3[] = { NULL, NULL, NULL };

static void golden_reps(const char *paths[3])
{
	static char buf[3][512];
	for (int i = 0; i < 3; i++) {
		snprintf(buf[i], sizeof(buf[i]), "%s/run-wing8235-20hz/rep%02d.csv", golden, i + 1);
		paths[i] = buf[i];
	}
}

static void test_analyse_import_replay(void **state)
{
	const char *paths[3];
	struct wb_result direct, replayed;
	struct wb_store_analysis_record rec;
	wb_rig *rig = golden_rig();
	wb_pipeline *p;
	wb_store *s = new_store("same.db");
	wb_stored_run *sr;
	int64_t run_id;
	wb_error e;

	(void)state;
	(void)reps3;
	golden_reps(paths);
	p = wb_pipeline_new_from_rig(rig, 20, &e);
	assert_non_null(p);
	assert_int_equal(wb_pipeline_add_files(p, paths, 3, 0, &e), 0);
	assert_int_equal(wb_pipeline_reps(p), 3);
	assert_true(wb_pipeline_file_rate_hz(p, 2) == 2000);
	assert_int_equal(wb_pipeline_run(p, NULL, &direct, &e), 0);
	assert_non_null(direct.rep);

	assert_int_equal(wb_run_import(s, rig, paths, 3, &params, &run_id, &e), 0);
	assert_int_equal(run_id, 1);
	/* The default analysis that import recorded is this one. */
	assert_int_equal(wb_store_analysis_newest(s, run_id, true, &rec, &e), 0);
	assert_true(rec.settings.is_default);
	assert_true(rec.result.freq_hz == 20);
	same_results(&direct, &rec.result);
	wb_store_analysis_record_clear(&rec);

	/* The stored traces give the same, to the bit. */
	sr = wb_stored_run_load(s, run_id, 0, &e);
	if (!sr)
		fail_msg("%s: %s", e.file, e.message);
	assert_int_equal(wb_pipeline_run(wb_stored_run_pipeline(sr), NULL, &replayed, &e), 0);
	same_results(&direct, &replayed);
	for (size_t i = 0; i < 3; i++) {
		assert_int_equal(replayed.rep[i].cycles, direct.rep[i].cycles);
		assert_int_equal(replayed.rep[i].saturated_samples,
		                 direct.rep[i].saturated_samples);
	}
	assert_string_equal(wb_stored_run_info(sr)->layout, "Wing8235");

	/* Another filter, saved beside the default; the default one again is
	 * marked so. */
	struct wb_filter_settings fs;
	struct wb_filter_override o = {
		.has_order = true, .order = 6, .has_cutoff_hz = true, .cutoff_hz = 100
	};
	int64_t aid1, aid2;
	wb_pipeline_default_filter(wb_stored_run_pipeline(sr), &fs);
	assert_int_equal(wb_filter_override_apply(&o, &fs, &fs, &e), 0);
	assert_int_equal(fs.order, 6);
	assert_true(fs.cutoff_hz == 100 && fs.cutoff_mult == 0);
	assert_int_equal(wb_pipeline_run(wb_stored_run_pipeline(sr), &fs, &replayed, &e), 0);
	assert_true(replayed.stopband_hz == 100);
	assert_int_equal(wb_pipeline_save(wb_stored_run_pipeline(sr), s, run_id, &fs, &replayed,
	                                  &aid1, &e),
	                 0);
	assert_int_equal(wb_store_analysis_get(s, aid1, &rec, &e), 0);
	assert_false(rec.settings.is_default);
	assert_true(rec.settings.filter.cutoff_hz == 100);
	same_results(&replayed, &rec.result);
	wb_store_analysis_record_clear(&rec);
	wb_pipeline_default_filter(wb_stored_run_pipeline(sr), &fs);
	assert_int_equal(wb_pipeline_run(wb_stored_run_pipeline(sr), &fs, &replayed, &e), 0);
	assert_int_equal(wb_pipeline_save(wb_stored_run_pipeline(sr), s, run_id, &fs, &replayed,
	                                  &aid2, &e),
	                 0);
	assert_int_equal(wb_store_analysis_newest(s, run_id, true, &rec, &e), 0);
	assert_int_equal(rec.id, aid2);
	wb_store_analysis_record_clear(&rec);

	wb_stored_run_free(sr);
	wb_pipeline_free(p);
	wb_store_close(s);
	wb_rig_free(rig);
}

/* Byte offset of the first data block of the trace at path. */
static void flip_byte(const char *path, off_t at)
{
	int fd;
	unsigned char b;

	assert_int_equal(chmod(path, 0644), 0);
	fd = open(path, O_RDWR);
	assert_true(fd >= 0);
	assert_int_equal(pread(fd, &b, 1, at), 1);
	b ^= 0x40;
	assert_int_equal(pwrite(fd, &b, 1, at), 1);
	close(fd);
}

static void test_changed_trace(void **state)
{
	const char *paths[3];
	wb_rig *rig = golden_rig();
	wb_store *s = new_store("changed.db");
	int64_t run_id;
	wb_error e;
	char trace[600];

	(void)state;
	golden_reps(paths);
	assert_int_equal(wb_run_import(s, rig, paths, 3, &params, &run_id, &e), 0);
	snprintf(trace, sizeof(trace), "%s/run-%06lld/rep-02.wbt", wb_store_trace_dir(s),
	         (long long)run_id);

	/* In the magic: a parse would say "not a trace"; the hash says it was
	 * changed, before anything is parsed. */
	flip_byte(trace, 0);
	assert_null(wb_stored_run_load(s, run_id, 0, &e));
	assert_int_equal(e.code, EBADMSG);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_string_equal(e.file, trace);
	assert_non_null(strstr(e.message, "the trace was changed after it was recorded"));
	flip_byte(trace, 0);

	/* Restored, it loads again. */
	wb_stored_run *sr = wb_stored_run_load(s, run_id, 0, &e);
	assert_non_null(sr);
	wb_stored_run_free(sr);

	/* A run that does not exist is bad input, named. */
	assert_null(wb_stored_run_load(s, 99, 0, &e));
	assert_int_equal(e.code, ENOENT);
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	wb_store_close(s);
	wb_rig_free(rig);
}

/*
 * A stored trace cut short while recording (a crash), recorded so: replay
 * refuses it, saying so, unless asked to use its whole blocks.
 */
static void test_truncated_trace(void **state)
{
	const char *paths[3];
	wb_rig *rig = golden_rig();
	wb_store *s = new_store("truncated.db");
	struct wb_store_run run;
	struct wb_store_rep *reps;
	size_t nreps;
	int64_t run_id, id2;
	wb_error e;

	(void)state;
	golden_reps(paths);
	assert_int_equal(wb_run_import(s, rig, paths, 3, &params, &run_id, &e), 0);
	assert_int_equal(wb_store_run_get(s, run_id, &run, &e), 0);
	assert_int_equal(wb_store_reps_get(s, run_id, &reps, &nreps, &e), 0);
	/* A second run of the same wing and rig, its one repetition the
	 * first run's trace less its end: as a crash leaves it. */
	struct wb_store_run run2 = run;
	run2.reps_planned = 1;
	run2.state = WB_STORE_RUN_ABORTED;
	run2.state_reason = "the daemon was killed";
	assert_int_equal(wb_store_run_add(s, &run2, &id2, &e), 0);
	char *rel, *abs, src[700];
	assert_int_equal(wb_store_rep_trace_path(s, id2, 1, &rel, &abs, &e), 0);
	snprintf(src, sizeof(src), "%s/%s", wb_store_trace_dir(s), reps[0].trace_path);
	FILE *in = fopen(src, "rb"), *out = fopen(abs, "wb");
	assert_non_null(in);
	assert_non_null(out);
	fseek(in, 0, SEEK_END);
	long size = ftell(in);
	rewind(in);
	char *buf = malloc((size_t)size);
	assert_int_equal(fread(buf, 1, (size_t)size, in), (size_t)size);
	assert_int_equal(fwrite(buf, 1, (size_t)size - 30000, out), (size_t)size - 30000);
	fclose(in);
	fclose(out);
	free(buf);
	struct wb_store_rep r2 = reps[0];
	uint8_t sha[WB_SHA256_DIGEST_SIZE];
	assert_int_equal(wb_sha256_file(abs, sha), 0);
	wb_sha256_to_hex(sha, r2.sha256_hex);
	r2.rep = 1;
	r2.trace_path = rel;
	r2.source_name = NULL;
	assert_int_equal(wb_store_rep_add(s, id2, &r2, &e), 0);

	memset(&e, 0, sizeof(e));
	assert_null(wb_stored_run_load(s, id2, 0, &e));
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_string_equal(e.file, abs);
	assert_non_null(strstr(e.message, "cut short while recording"));
	assert_non_null(strstr(e.message, "--allow-truncated"));
	wb_stored_run *sr = wb_stored_run_load(s, id2, WB_REPFILE_ALLOW_TRUNCATED, &e);
	assert_non_null(sr);
	wb_stored_run_free(sr);
	free(rel);
	free(abs);
	wb_store_reps_free(reps, nreps);
	wb_store_run_clear(&run);
	wb_store_close(s);
	wb_rig_free(rig);
}

static int count_entries(const char *path)
{
	DIR *d = opendir(path);
	struct dirent *de;
	int n = 0;

	if (!d)
		return -1;
	while ((de = readdir(d)))
		n += de->d_name[0] != '.';
	closedir(d);
	return n;
}

static int count_runs(const struct wb_store_run *run, void *user)
{
	(void)run;
	(*(int *)user)++;
	return 0;
}

static void test_import_failure(void **state)
{
	const char *paths[3];
	wb_rig *rig = golden_rig();
	wb_store *s = new_store("fail.db");
	int64_t run_id = 0;
	int runs = 0;
	wb_error e;
	FILE *f;

	(void)state;
	golden_reps(paths);
	f = fopen(path_of("bad.csv"), "w");
	assert_non_null(f);
	fputs("t_s,sg0,sg1,sg2,sg3,sg4,sg5,v_motor,v_shunt,trigger\n0,1,2,3,4,5,6,7,8,9\n"
	      "0.0005,1,2,3,x,5,6,7,8,9\n",
	      f);
	fclose(f);
	paths[2] = path_of("bad.csv");
	assert_int_equal(wb_run_import(s, rig, paths, 3, &params, &run_id, &e), -EBADMSG);
	assert_int_equal(run_id, 0);
	assert_string_equal(e.file, path_of("bad.csv"));
	assert_int_equal(e.line, 3);
	assert_string_equal(e.field, "column 5 (sg3)");
	/* No row, no file. */
	assert_int_equal(wb_store_runs_list(s, NULL, count_runs, &runs, &e), 0);
	assert_int_equal(runs, 0);
	assert_int_equal(count_entries(wb_store_trace_dir(s)), 0);

	/* Bad parameters are refused before anything is read, named. */
	struct wb_run_params bad = params;
	bad.k = 0.5;
	assert_int_equal(wb_run_import(s, rig, paths, 3, &bad, &run_id, &e), -EINVAL);
	assert_string_equal(e.field, "k");
	bad = params;
	bad.wing = "wing8235";
	assert_int_equal(wb_run_params_check(&bad, &e), -EINVAL);
	assert_string_equal(e.field, "wing");
	wb_store_close(s);
	wb_rig_free(rig);
}

static void test_rig_errors(void **state)
{
	const char *text = "[daq]\nrate_hz = 2000\n[sensor]\ncalibration = nothere.cal\n";
	wb_error e;
	wb_rig *rig;
	FILE *f = fopen(path_of("rig.ini"), "w");

	(void)state;
	assert_non_null(f);
	fputs(text, f);
	fclose(f);
	rig = wb_rig_read_file(path_of("rig.ini"), &e);
	assert_non_null(rig);
	assert_null(wb_pipeline_new_from_rig(rig, 20, &e));
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_string_equal(e.file, path_of("rig.ini"));
	assert_int_equal(e.line, 4);
	assert_string_equal(e.field, "sensor.calibration");
	assert_non_null(strstr(e.message, "nothere.cal: No such file or directory"));
	wb_rig_free(rig);

	/* A rig without a calibration file at all. */
	f = fopen(path_of("rig.ini"), "w");
	fputs("[daq]\nrate_hz = 2000\n", f);
	fclose(f);
	rig = wb_rig_read_file(path_of("rig.ini"), &e);
	assert_non_null(rig);
	assert_null(wb_pipeline_new_from_rig(rig, 20, &e));
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_string_equal(e.field, "sensor.calibration");
	wb_rig_free(rig);

	/* A frequency the rate cannot carry names the run parameter. */
	rig = golden_rig();
	assert_null(wb_pipeline_new_from_rig(rig, 900, &e));
	assert_string_equal(e.field, "freq_hz");
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	wb_rig_free(rig);
}

/*
 * The same repetition twice, by name or by its samples, is refused and
 * changes nothing; one sample changed is another repetition.
 */
static void test_duplicate(void **state)
{
	wb_rig *rig = golden_rig();
	struct wb_repfile t;
	wb_pipeline *p = wb_pipeline_new_from_rig(rig, 20, NULL);
	wb_error e;

	(void)state;
	assert_int_equal(wb_repfile_load(golden_of("rep01.csv"), 2000, 0, &t, &e), 0);
	assert_int_equal(wb_pipeline_add(p, &t, "a/rep01.csv", &e), 0);
	memset(&e, 0, sizeof(e));
	assert_int_equal(wb_pipeline_add(p, &t, "a/rep01.csv", &e), -EINVAL);
	assert_string_equal(e.file, "a/rep01.csv");
	assert_string_equal(e.message, "repetition 2: the same file given twice (repetition 1)");
	assert_int_equal(e.kind, WB_ERROR_INPUT);
	assert_int_equal(wb_pipeline_add(p, &t, "b/copy.csv", &e), -EINVAL);
	assert_string_equal(e.message, "repetition 2: the same samples as a/rep01.csv (repetition "
	                               "1): a repetition given twice");
	assert_int_equal(wb_pipeline_reps(p), 1);
	/* One sample of one channel changed (the trigger's last). */
	double *trig = malloc(t.file_n * sizeof(double));
	memcpy(trig, t.file_ch[8], t.file_n * sizeof(double));
	trig[t.file_n - 1] = nextafter(trig[t.file_n - 1], 1e9);
	const double *saved = t.file_ch[8];
	t.ch[8] = t.file_ch[8] = trig;
	assert_int_equal(wb_pipeline_add(p, &t, "b/copy.csv", &e), 0);
	t.ch[8] = t.file_ch[8] = saved;
	assert_int_equal(wb_pipeline_reps(p), 2);
	free(trig);
	wb_repfile_clear(&t);
	wb_pipeline_free(p);
	wb_rig_free(rig);
}

/* Samples at a rail are counted, repetition by repetition. */
static void test_saturation(void **state)
{
	wb_rig *rig = golden_rig();
	struct wb_repfile t;
	struct wb_result res;
	struct wb_rep_result rr;
	wb_pipeline *p = wb_pipeline_new_from_rig(rig, 20, NULL);
	wb_error e;

	(void)state;
	assert_non_null(p);
	assert_int_equal(wb_repfile_load(golden_of("rep01.csv"), 2000, 0, &t, &e), 0);
	assert_int_equal(wb_pipeline_add(p, &t, "rep01.csv", &e), 0);
	/* the same samples with 7 of them at the rail */
	double *g2 = malloc(t.n * sizeof(double));
	assert_non_null(g2);
	memcpy(g2, t.ch[2], t.n * sizeof(double));
	for (size_t i = 0; i < 7; i++)
		g2[2000 + 100 * i] = rig->daq.range_v;
	const double *saved = t.ch[2];
	t.ch[2] = t.file_ch[2] = g2;
	assert_int_equal(wb_pipeline_add(p, &t, "rep01-railed.csv", &e), 0);
	t.ch[2] = t.file_ch[2] = saved;
	assert_int_equal(wb_pipeline_rep(p, 0, &rr), 0);
	size_t base = rr.saturated_samples;
	assert_int_equal(wb_pipeline_rep(p, 1, &rr), 0);
	assert_true(rr.saturated_samples >= base + 7);
	assert_int_equal(wb_pipeline_rep(p, 2, &rr), -ERANGE);
	assert_int_equal(wb_pipeline_run(p, NULL, &res, &e), 0);
	assert_int_equal(res.rep[1].saturated_samples, rr.saturated_samples);
	free(g2);
	wb_repfile_clear(&t);
	wb_pipeline_free(p);
	wb_rig_free(rig);
}

static int setup(void **state)
{
	(void)state;
	golden = getenv("WB_GOLDEN");
	if (!golden)
		golden = "../shared/golden";
	return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
	char cmd[600];
	(void)state;
	snprintf(cmd, sizeof(cmd), "chmod -R u+w '%s'; rm -rf '%s'", dir, dir);
	return system(cmd) == 0 ? 0 : -1;
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_analyse_import_replay),
		cmocka_unit_test(test_changed_trace),
		cmocka_unit_test(test_import_failure),
		cmocka_unit_test(test_rig_errors),
		cmocka_unit_test(test_saturation),
		cmocka_unit_test(test_truncated_trace),
		cmocka_unit_test(test_duplicate),
	};
	return cmocka_run_group_tests(tests, setup, teardown);
}
