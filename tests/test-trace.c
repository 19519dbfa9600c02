/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/trace: the byte layout against schemas/trace-format.md (decoded here
 * by hand, CRCs by a bitwise CRC-32 written from its definition), round
 * trips of random frames (1 to 16 channels, random chunk sizes, doubles
 * bit for bit), the sync policy on a fake clock, truncation at every byte
 * offset, a flipped bit in every block and in the header, newer versions,
 * blocks out of order, O_EXCL, appends after close, the read-only closed
 * file and its SHA-256, a write error that sticks, and the independent
 * NumPy reader tests/read_trace.py (skipped without /usr/bin/python3 and
 * numpy).
 *
 * Random data come from a seeded generator: WB_SEED=<n> repeats a run.
 * Files go to a mkdtemp() folder, removed at the end.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <jansson.h>
#include <math.h>
#include <signal.h>
#include <spawn.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "config.h"
#include "sha256.h"
#include "testutil.h"
#include "trace.h"

extern char **environ;

/* ---- helpers ------------------------------------------------------------ */

static char tmpdir[] = "/tmp/wb-test-trace-XXXXXX";
static unsigned file_counter;

/* A fresh path in the temporary folder (one of 32 static buffers, round
 * robin: a test uses fewer at a time). */
static const char *new_path(const char *what)
{
	static char bufs[32][128];
	static unsigned k;
	char *b = bufs[k++ % 32];

	snprintf(b, sizeof(bufs[0]), "%s/%03u-%s", tmpdir, file_counter++, what);
	return b;
}

static uint8_t *slurp(const char *path, size_t *ret_len)
{
	int fd = open(path, O_RDONLY | O_CLOEXEC);
	struct stat st;

	assert_true(fd >= 0);
	assert_int_equal(fstat(fd, &st), 0);
	size_t len = (size_t)st.st_size;
	uint8_t *b = malloc(len ? len : 1);
	assert_non_null(b);
	size_t got = 0;
	while (got < len) {
		ssize_t n = read(fd, b + got, len - got);
		assert_true(n > 0);
		got += (size_t)n;
	}
	close(fd);
	*ret_len = len;
	return b;
}

static void spit(const char *path, const void *buf, size_t len)
{
	int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	const uint8_t *p = buf;

	assert_true(fd >= 0);
	while (len > 0) {
		ssize_t n = write(fd, p, len);
		assert_true(n > 0);
		p += n;
		len -= (size_t)n;
	}
	assert_int_equal(close(fd), 0);
}

static uint32_t rd32(const uint8_t *p)
{
	return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t rd64(const uint8_t *p)
{
	return (uint64_t)rd32(p) | (uint64_t)rd32(p + 4) << 32;
}

static void wr32(uint8_t *p, uint32_t v)
{
	for (unsigned i = 0; i < 4; i++)
		p[i] = (uint8_t)(v >> (8 * i));
}

static double rdf64(const uint8_t *p)
{
	uint64_t v = rd64(p);
	double x;

	memcpy(&x, &v, sizeof(x));
	return x;
}

static bool all_zero_test(const uint8_t *p, size_t n)
{
	for (size_t i = 0; i < n; i++)
		if (p[i])
			return false;
	return true;
}

/* CRC-32/ISO-HDLC bit by bit, straight from its definition, to check the
 * library's table-driven one through the files it writes. */
static uint32_t ref_crc(const uint8_t *p, size_t n)
{
	uint32_t c = 0xFFFFFFFFu;

	for (size_t i = 0; i < n; i++) {
		c ^= p[i];
		for (int k = 0; k < 8; k++)
			c = (c & 1) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
	}
	return ~c;
}

/* A double with random bits: NaNs with payloads, infinities, subnormals,
 * -0: the trace keeps them all. */
static double random_bits_double(void)
{
	uint64_t b = tu_next();
	double x;

	switch (tu_int(0, 9)) {
	case 0:
		b = 0x8000000000000000u; /* -0 */
		break;
	case 1:
		b &= 0x800FFFFFFFFFFFFFu; /* subnormal */
		break;
	default:
		break;
	}
	memcpy(&x, &b, sizeof(x));
	return x;
}

/* A voltage-like finite double. */
static double random_volts(void)
{
	return tu_uniform(-10, 10);
}

static double *random_frames(size_t nframes, size_t nch, bool bits)
{
	size_t n = nframes * nch;
	double *f = malloc((n > 0 ? n : 1) * sizeof(double));

	assert_non_null(f);
	for (size_t i = 0; i < nframes * nch; i++)
		f[i] = bits ? random_bits_double() : random_volts();
	return f;
}

/* The fake time source of the sync tests. */
struct fake_clock {
	int64_t mono_ns;
	int64_t real_ns;
	unsigned calls;
};

static int64_t fake_clock_fn(enum wb_trace_clock clock, void *userdata)
{
	struct fake_clock *f = userdata;

	f->calls++;
	return clock == WB_TRACE_CLOCK_REALTIME ? f->real_ns : f->mono_ns;
}

static struct wb_trace_channel chan_pool[WB_TRACE_CHANNELS_MAX];

static const char test_params[] =
	"{\"wing\":\"Wing8235\",\"veins_mm\":[0.5,0.8],\"freq_hz\":20,"
	"\"amplitude_deg\":45,\"k\":1.282,\"repetition\":3,\"tare_s\":0.5,"
	"\"settle_s\":1.0,\"measure_s\":4.0}";
static const char test_rig[] = "# rig configuration \xc2\xb5 (UTF-8)\n[daq]\nrate_hz = 2000\n"
			       "[channels]\ngauges = 0,1,2,3,4,5\nmotor_voltage = 6\nshunt = 7\n"
			       "trigger = 8\n[sensor]\ncalibration = FT90017.cal\n";

static void make_info(struct wb_trace_info *info, size_t nch, uint32_t fpb)
{
	memset(info, 0, sizeof(*info));
	info->n_channels = nch;
	info->channels = chan_pool;
	info->sample_rate_hz = 2000;
	info->oversampling = 4;
	info->start_time_ns = INT64_C(1765539296123456789);
	wb_sha256_digest("calibration file", 16, info->calibration_sha256);
	info->calibration_serial = "FT90017";
	info->params_json = test_params;
	info->rig_text = test_rig;
	info->software_version = "wingbench-test 9.8.7";
	info->frames_per_block = fpb;
}

static const struct wb_trace_writer_options *frozen_clock(struct fake_clock *f)
{
	static struct wb_trace_writer_options o;

	memset(f, 0, sizeof(*f));
	f->mono_ns = INT64_C(1000000000000);
	f->real_ns = INT64_C(1765539300000000000);
	o.sync_interval_ns = 0;
	o.clock = fake_clock_fn;
	o.clock_userdata = f;
	return &o;
}

/* Writes nframes frames in random chunks of at most max_chunk frames;
 * closes when ret_sha is not NULL. */
static wb_trace_writer *write_trace(const char *path, const struct wb_trace_info *info,
                                    const struct wb_trace_writer_options *opts,
                                    const double *frames, size_t nframes, size_t max_chunk,
                                    uint8_t *ret_sha)
{
	wb_trace_writer *w = wb_trace_create(path, info, opts);

	assert_non_null(w);
	size_t done = 0;
	while (done < nframes) {
		size_t n = tu_int(0, (unsigned)max_chunk);
		if (n > nframes - done)
			n = nframes - done;
		assert_int_equal(wb_trace_append(w, frames + done * info->n_channels, n), 0);
		done += n;
	}
	if (ret_sha) {
		assert_int_equal(wb_trace_close(w, ret_sha), 0);
		w = wb_trace_writer_free(w);
	}
	return w;
}

static void check_info_equal(const struct wb_trace_info *got, const struct wb_trace_info *want)
{
	assert_int_equal(got->n_channels, want->n_channels);
	for (size_t c = 0; c < want->n_channels; c++) {
		assert_string_equal(got->channels[c].name, want->channels[c].name);
		assert_string_equal(got->channels[c].unit, want->channels[c].unit);
		assert_int_equal(got->channels[c].daq_channel, want->channels[c].daq_channel);
	}
	assert_memory_equal(&got->sample_rate_hz, &want->sample_rate_hz, sizeof(double));
	assert_int_equal(got->oversampling, want->oversampling);
	assert_true(got->start_time_ns == want->start_time_ns);
	assert_memory_equal(got->calibration_sha256, want->calibration_sha256, 32);
	assert_string_equal(got->calibration_serial,
	                    want->calibration_serial ? want->calibration_serial : "");
	assert_string_equal(got->params_json, want->params_json ? want->params_json : "");
	assert_string_equal(got->rig_text, want->rig_text ? want->rig_text : "");
	assert_string_equal(got->software_version,
	                    want->software_version ? want->software_version : WB_VERSION);
	if (want->frames_per_block)
		assert_int_equal(got->frames_per_block, want->frames_per_block);
	else
		assert_int_equal(got->frames_per_block, WB_TRACE_FRAMES_PER_BLOCK_DEFAULT);
}

/* The first nframes frames of t equal those given, bit for bit. */
static void check_frames(const wb_trace *t, const double *frames, size_t nframes, size_t nch)
{
	assert_int_equal(wb_trace_frames(t), nframes);
	for (size_t c = 0; c < nch; c++) {
		const double *col = wb_trace_channel(t, c);
		assert_non_null(col);
		for (size_t i = 0; i < nframes; i++)
			if (memcmp(&col[i], &frames[i * nch + c], sizeof(double)) != 0)
				fail_msg("frame %zu channel %zu differs", i, c);
	}
	assert_null(wb_trace_channel(t, nch));
}

/* The block an error names ("block 12 at byte 49216"), and its offset. */
static bool is_block(const wb_error *e)
{
	unsigned long long b, o;

	return sscanf(e->field, "block %llu at byte %llu", &b, &o) == 2;
}

static uint64_t err_block(const wb_error *e)
{
	unsigned long long b = 0, o = 0;

	if (sscanf(e->field, "block %llu at byte %llu", &b, &o) != 2)
		fail_msg("not a block's error: \"%s\": %s", e->field, e->message);
	return b;
}

static uint64_t err_offset(const wb_error *e)
{
	unsigned long long b = 0, o = 0;

	if (sscanf(e->field, "block %llu at byte %llu", &b, &o) != 2)
		fail_msg("not a block's error: \"%s\": %s", e->field, e->message);
	return o;
}

/* The error as a command shows it, for the input named file. */
static void format_as(wb_error *e, const char *file, char *buf, size_t size)
{
	wb_error_set_file(e, file);
	wb_error_format(e, buf, size);
}

static wb_trace *parse_ok(const uint8_t *b, size_t len, unsigned flags)
{
	wb_error e;

	memset(&e, 0, sizeof(e));
	wb_trace *t = wb_trace_parse(b, len, flags, NULL, &e);
	if (!t) {
		char msg[256];
		format_as(&e, "buffer", msg, sizeof(msg));
		fail_msg("parse failed: %s", msg);
	}
	return t;
}

static void parse_fails(const uint8_t *b, size_t len, wb_error *ret_err)
{
	wb_error e;

	memset(&e, 0, sizeof(e));
	errno = 0;
	wb_trace *t = wb_trace_parse(b, len, 0, NULL, &e);
	if (t) {
		wb_trace_free(t);
		fail_msg("parse of %zu bytes succeeded, expected an error", len);
	}
	assert_int_equal(errno, e.code);
	assert_true(e.message[0] != '\0');
	*ret_err = e;
}

/* Byte offsets of the blocks of a file (and of the end block, last). */
static size_t block_offsets(const uint8_t *b, size_t len, size_t *offs, size_t max)
{
	size_t p = rd32(b + 16), n = 0, nch = rd32(b + 20);

	while (p + 32 <= len && n < max) {
		offs[n++] = p;
		if (memcmp(b + p, "WBEN", 4) == 0)
			break;
		p += 32 + 8 * nch * rd32(b + p + 4);
	}
	return n;
}

/* ---- group setup: the temporary folder --------------------------------- */

static int setup(void **state)
{
	(void)state;
	if (!mkdtemp(tmpdir))
		return -1;
	for (size_t c = 0; c < WB_TRACE_CHANNELS_MAX; c++) {
		static const char *names[] = { "sg0", "sg1",     "sg2",     "sg3",    "sg4",
			                       "sg5", "v_motor", "v_shunt", "trigger" };
		if (c < 9)
			snprintf(chan_pool[c].name, sizeof(chan_pool[c].name), "%s", names[c]);
		else
			snprintf(chan_pool[c].name, sizeof(chan_pool[c].name), "aux%zu", c);
		snprintf(chan_pool[c].unit, sizeof(chan_pool[c].unit), "V");
		chan_pool[c].daq_channel = (uint32_t)c;
	}
	return 0;
}

static int teardown(void **state)
{
	(void)state;
	DIR *d = opendir(tmpdir);
	struct dirent *de;

	if (!d)
		return -1;
	while ((de = readdir(d))) {
		char p[sizeof(tmpdir) + sizeof(de->d_name) + 1];
		if (de->d_name[0] == '.')
			continue;
		snprintf(p, sizeof(p), "%s/%s", tmpdir, de->d_name);
		unlink(p);
	}
	closedir(d);
	return rmdir(tmpdir);
}

/* ---- tests -------------------------------------------------------------- */

static void test_crc_reference(void **state)
{
	(void)state;
	/* the catalogue's check value of CRC-32/ISO-HDLC */
	assert_int_equal(ref_crc((const uint8_t *)"123456789", 9), 0xCBF43926u);
	assert_int_equal(ref_crc(NULL, 0), 0);
}

/* Every field where schemas/trace-format.md puts it. */
static void test_layout(void **state)
{
	(void)state;
	struct wb_trace_channel ch[2] = { { "sg0", "V", 3 }, { "trigger", "V", 8 } };
	struct wb_trace_info info;
	struct fake_clock f;
	const struct wb_trace_writer_options *o = frozen_clock(&f);
	const char *path = new_path("layout.wbt");
	double frames[6] = { 1.5, -2.25, 0.0, -0.0, 3e-310, 1e300 };
	uint8_t sha[32], file_sha[32];

	make_info(&info, 2, 2);
	info.channels = ch;
	wb_trace_writer *w = wb_trace_create(path, &info, o);
	assert_non_null(w);
	f.mono_ns += 123; /* no sync: the interval has not passed */
	assert_int_equal(wb_trace_append(w, frames, 3), 0);
	f.mono_ns += 4567;
	assert_int_equal(wb_trace_close(w, sha), 0);
	wb_trace_writer_free(w);

	size_t len;
	uint8_t *b = slurp(path, &len);
	wb_sha256_digest(b, len, file_sha);
	assert_memory_equal(sha, file_sha, 32);

	/* file header */
	assert_memory_equal(b, "WBTRACE\0", 8);
	assert_int_equal(rd32(b + 8), 1);
	assert_int_equal(rd32(b + 12), 0);
	uint32_t H = rd32(b + 16);
	assert_int_equal(H % 8, 0);
	assert_int_equal(rd32(b + 20), 2);
	assert_true(rdf64(b + 24) == 2000.0);
	assert_int_equal(rd32(b + 32), 4);
	assert_int_equal(rd32(b + 36), 2);
	assert_true((int64_t)rd64(b + 40) == info.start_time_ns);
	assert_memory_equal(b + 48, info.calibration_sha256, 32);
	assert_string_equal((const char *)b + 80, "sg0");
	assert_true(all_zero_test(b + 80 + 3, 29));
	assert_string_equal((const char *)b + 80 + 32, "V");
	assert_int_equal(rd32(b + 80 + 48), 3);
	assert_true(all_zero_test(b + 80 + 52, 12));
	assert_string_equal((const char *)b + 144, "trigger");
	assert_int_equal(rd32(b + 144 + 48), 8);
	size_t p = 80 + 2 * 64;
	const char *texts[4] = { info.calibration_serial, info.software_version, info.params_json,
		                 info.rig_text };
	for (int k = 0; k < 4; k++) {
		uint32_t n = rd32(b + p);
		assert_int_equal(n, strlen(texts[k]));
		assert_memory_equal(b + p + 4, texts[k], n);
		p += 4 + n;
	}
	assert_true(p + 4 <= H && H - (p + 4) < 8);
	assert_true(all_zero_test(b + p, H - 4 - p));
	assert_int_equal(rd32(b + H - 4), ref_crc(b, H - 4));

	/* block 0: two frames */
	const uint8_t *k0 = b + H;
	assert_memory_equal(k0, "WBDA", 4);
	assert_int_equal(rd32(k0 + 4), 2);
	assert_int_equal(rd64(k0 + 8), 0);
	assert_int_equal(rd64(k0 + 16), 0);
	assert_int_equal(rd32(k0 + 24), ref_crc(k0, 24));
	assert_int_equal(rd32(k0 + 28), ref_crc(k0 + 32, 32));
	for (int i = 0; i < 4; i++)
		assert_memory_equal(k0 + 32 + 8 * i, &frames[i], 8); /* little-endian host */
	/* block 1: the third frame, written by close */
	const uint8_t *k1 = k0 + 64;
	assert_memory_equal(k1, "WBDA", 4);
	assert_int_equal(rd32(k1 + 4), 1);
	assert_int_equal(rd64(k1 + 8), 1);
	assert_int_equal(rd64(k1 + 16), 2);
	assert_int_equal(rd32(k1 + 24), ref_crc(k1, 24));
	assert_int_equal(rd32(k1 + 28), ref_crc(k1 + 32, 16));
	assert_true(rdf64(k1 + 32) == 3e-310 && rdf64(k1 + 40) == 1e300);
	/* end block */
	const uint8_t *e = k1 + 48;
	assert_memory_equal(e, "WBEN", 4);
	assert_int_equal(rd32(e + 4), 0);
	assert_int_equal(rd64(e + 8), 2);
	assert_int_equal(rd64(e + 16), 3);
	assert_int_equal(rd32(e + 24), ref_crc(e, 24));
	assert_int_equal(rd32(e + 28), ref_crc(e + 32, 16));
	assert_true((int64_t)rd64(e + 32) == f.real_ns);
	assert_true((int64_t)rd64(e + 40) == 123 + 4567);
	assert_int_equal(len, (size_t)(e + 48 - b));

	/* and the reader says the same */
	wb_trace *t = parse_ok(b, len, 0);
	struct wb_trace_status st;
	wb_trace_get_status(t, &st);
	assert_int_equal(st.tail, WB_TRACE_TAIL_CLOSED);
	assert_false(st.truncated);
	assert_int_equal(st.blocks, 2);
	assert_int_equal(st.frames, 3);
	assert_int_equal(st.valid_bytes, len);
	assert_int_equal(st.file_bytes, len);
	assert_true(st.end_time_ns == f.real_ns);
	assert_true(st.elapsed_ns == 123 + 4567);
	assert_memory_equal(st.sha256, sha, 32);
	check_frames(t, frames, 3, 2);
	char msg[128];
	wb_trace_format_tail(t, msg, sizeof(msg));
	assert_string_equal(msg, "closed after block 1, 3 frames");
	wb_trace_free(t);
	free(b);
}

static void random_text(char *buf, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		unsigned r = tu_int(0, 99);
		buf[i] = r < 5 ? '\n' : r < 8 ? (char)0xc3 : (char)tu_int(0x20, 0x7e);
		if (r >= 5 && r < 8 && i + 1 < n)
			buf[++i] = (char)0xa9; /* é */
	}
	buf[n] = '\0';
}

/* Random traces written in random chunks read back bit for bit. */
static void test_roundtrip_random(void **state)
{
	(void)state;
	struct wb_trace_channel ch[16];

	for (unsigned trial = 0; trial < 40; trial++) {
		size_t nch = tu_int(1, 16);
		uint32_t fpb = tu_int(0, 3) == 0 ? 0 : tu_int(1, 300);
		size_t nframes = trial == 0 ? 0 : tu_int(0, 3000);
		size_t max_chunk = tu_int(1, 4) == 1 ? 1 : tu_int(1, 700);
		struct wb_trace_info info;
		char serial[16], rig[3001];
		struct fake_clock f;
		const struct wb_trace_writer_options *o = frozen_clock(&f);

		for (size_t c = 0; c < nch; c++) {
			snprintf(ch[c].name, sizeof(ch[c].name), "ch%zu_%u", c, tu_int(0, 9999));
			snprintf(ch[c].unit, sizeof(ch[c].unit), "%s", c % 3 ? "V" : "");
			ch[c].daq_channel = tu_int(0, 64);
		}
		make_info(&info, nch, fpb);
		info.channels = ch;
		info.sample_rate_hz = tu_uniform(1, 100000);
		info.oversampling = tu_int(1, 64);
		info.start_time_ns = (int64_t)tu_next();
		for (int i = 0; i < 32; i++)
			info.calibration_sha256[i] = (uint8_t)tu_next();
		snprintf(serial, sizeof(serial), "FT%05u", tu_int(0, 99999));
		info.calibration_serial = tu_int(0, 4) ? serial : NULL;
		random_text(rig, tu_int(0, 3000));
		info.rig_text = rig;
		info.params_json = tu_int(0, 4) ? test_params : NULL;
		info.software_version = tu_int(0, 1) ? "x" : NULL;

		double *frames = random_frames(nframes, nch, true);
		const char *path = new_path("roundtrip.wbt");
		uint8_t sha[32], file_sha[32];
		if (tu_int(0, 1))
			o = NULL; /* the real clock, now and then */
		write_trace(path, &info, o, frames, nframes, max_chunk, sha);

		wb_error e;
		wb_trace *t = wb_trace_open(path, 0, &e);
		if (!t)
			fail_msg("trial %u: %s", trial, e.message);
		check_info_equal(wb_trace_get_info(t), &info);
		check_frames(t, frames, nframes, nch);
		assert_false(wb_trace_truncated(t));
		for (size_t c = 0; c < nch; c++)
			assert_int_equal(wb_trace_find_channel(t, ch[c].name), (long)c);
		assert_int_equal(wb_trace_find_channel(t, "nope"), -ENOENT);
		assert_int_equal(wb_trace_find_channel(t, NULL), -ENOENT);
		assert_null(wb_trace_damage(t));

		struct wb_trace_status st;
		wb_trace_get_status(t, &st);
		assert_int_equal(st.version_major, 1);
		assert_int_equal(st.version_minor, 0);
		assert_int_equal(st.tail, WB_TRACE_TAIL_CLOSED);
		assert_int_equal(st.frames, nframes);
		uint32_t used_fpb = fpb ? fpb : WB_TRACE_FRAMES_PER_BLOCK_DEFAULT;
		if (o) /* frozen clock: full blocks but the last */
			assert_int_equal(st.blocks, (nframes + used_fpb - 1) / used_fpb);
		assert_memory_equal(st.sha256, sha, 32);
		assert_int_equal(wb_sha256_file(path, file_sha), 0);
		assert_memory_equal(file_sha, sha, 32);
		wb_trace_free(t);
		free(frames);
		unlink(path);
	}
}

/* Frames appended at time t are synced by the first call at t + interval
 * or later; syncs come no oftener than the interval; the file on disk
 * always holds every whole block written so far. */
static void test_sync_policy(void **state)
{
	(void)state;

	for (unsigned trial = 0; trial < 12; trial++) {
		struct fake_clock f;
		struct wb_trace_writer_options o;
		struct wb_trace_info info;
		size_t nch = tu_int(1, 9);
		int64_t interval = trial == 0 ? 0 : (int64_t)tu_uniform(1e6, 1e9);
		int64_t eff = interval ? interval : WB_TRACE_SYNC_INTERVAL_DEFAULT_NS;
		const char *path = new_path("sync.wbt");

		make_info(&info, nch, tu_int(1, 200));
		memset(&f, 0, sizeof(f));
		f.mono_ns = 5000000000;
		f.real_ns = 1;
		o.sync_interval_ns = interval;
		o.clock = fake_clock_fn;
		o.clock_userdata = &f;
		wb_trace_writer *w = wb_trace_create(path, &info, &o);
		assert_non_null(w);

		struct wb_trace_writer_stats st;
		wb_trace_writer_get_stats(w, &st);
		assert_int_equal(st.syncs, 1); /* the header's */
		assert_int_equal(st.frames_appended, 0);
		assert_true(st.last_sync_ns == f.mono_ns);
		assert_true(wb_trace_writer_sync_deadline_ns(w) == INT64_MAX);

		enum { CALLS = 150 };
		int64_t call_time[CALLS];
		uint64_t call_frames[CALLS]; /* frames appended up to that call */
		uint64_t total = 0, last_syncs = st.syncs;
		int64_t last_sync_time = f.mono_ns;
		size_t due = 0; /* calls whose frames must be synced by now */
		double *frames = random_frames(300, nch, true);

		for (size_t k = 0; k < CALLS; k++) {
			/* gaps mostly shorter than the interval, some longer */
			double g = tu_int(0, 9) == 0 ? tu_uniform(0, 3) : tu_uniform(0, 0.4);
			f.mono_ns += (int64_t)(g * (double)eff);
			size_t n = tu_int(0, 4) == 0 ? 0 : tu_int(1, 300);
			int64_t deadline = wb_trace_writer_sync_deadline_ns(w);
			assert_int_equal(wb_trace_append(w, frames, n), 0);
			total += n;
			call_time[k] = f.mono_ns;
			call_frames[k] = total;

			wb_trace_writer_get_stats(w, &st);
			assert_int_equal(st.frames_appended, total);
			assert_true(st.frames_synced <= st.frames_written);
			assert_true(st.frames_written <= total);
			while (due < k && call_time[due] <= f.mono_ns - eff)
				due++;
			/* every call at or before now - interval is synced */
			if (due > 0 && call_time[due - 1] <= f.mono_ns - eff)
				assert_true(st.frames_synced >= call_frames[due - 1]);
			if (st.syncs != last_syncs) {
				assert_int_equal(st.syncs, last_syncs + 1);
				assert_true(f.mono_ns - last_sync_time >= eff);
				/* a sync writes everything appended */
				assert_int_equal(st.frames_synced, total);
				assert_true(st.last_sync_ns == f.mono_ns);
				if (deadline != INT64_MAX)
					assert_true(deadline <= f.mono_ns);
				last_syncs = st.syncs;
				last_sync_time = f.mono_ns;
			} else if (total > st.frames_synced) {
				assert_true(f.mono_ns - last_sync_time < eff);
				assert_true(wb_trace_writer_sync_deadline_ns(w) ==
				            last_sync_time + eff);
			}

			/* the reader sees every whole block written, as truncated */
			if (k % 25 == 0) {
				wb_trace *t = wb_trace_open(path, 0, NULL);
				assert_non_null(t);
				assert_true(wb_trace_truncated(t));
				struct wb_trace_status ts;
				wb_trace_get_status(t, &ts);
				assert_int_equal(ts.tail, WB_TRACE_TAIL_OPEN);
				assert_int_equal(ts.frames, st.frames_written);
				assert_int_equal(ts.blocks, st.blocks_written);
				assert_int_equal(ts.file_bytes, st.bytes_written);
				wb_trace_free(t);
			}
		}

		/* flush syncs now, whatever the clock says */
		assert_int_equal(wb_trace_append(w, frames, 1), 0);
		assert_int_equal(wb_trace_flush(w), 0);
		wb_trace_writer_get_stats(w, &st);
		assert_int_equal(st.frames_synced, total + 1);
		assert_true(wb_trace_writer_sync_deadline_ns(w) == INT64_MAX);
		uint64_t s = st.syncs;
		assert_int_equal(wb_trace_flush(w), 0); /* nothing waits: no sync */
		wb_trace_writer_get_stats(w, &st);
		assert_int_equal(st.syncs, s);

		uint8_t sha[32];
		assert_int_equal(wb_trace_close(w, sha), 0);
		wb_trace_writer_get_stats(w, &st);
		assert_int_equal(st.syncs, s + 1);
		assert_true(wb_trace_writer_sync_deadline_ns(w) == INT64_MAX);
		wb_trace_writer_free(w);
		free(frames);
		unlink(path);
	}
}

/* With the default interval and the daemon's way of calling (every 100 ms),
 * the file is synced at least once a second. */
static void test_sync_default_once_a_second(void **state)
{
	(void)state;
	struct fake_clock f;
	struct wb_trace_writer_options o = { 0 };
	struct wb_trace_info info;
	const char *path = new_path("sync1s.wbt");
	double frames[9 * 200];

	make_info(&info, 9, 0);
	memset(&f, 0, sizeof(f));
	o.clock = fake_clock_fn;
	o.clock_userdata = &f;
	for (size_t i = 0; i < sizeof(frames) / sizeof(frames[0]); i++)
		frames[i] = random_volts();
	wb_trace_writer *w = wb_trace_create(path, &info, &o);
	assert_non_null(w);
	int64_t last = 0;
	uint64_t syncs = 1;
	for (int k = 0; k < 600; k++) { /* 60 s at 2 kHz */
		f.mono_ns += 100000000;
		assert_int_equal(wb_trace_append(w, frames, 200), 0);
		struct wb_trace_writer_stats st;
		wb_trace_writer_get_stats(w, &st);
		if (st.syncs != syncs) {
			syncs = st.syncs;
			last = st.last_sync_ns;
		}
		assert_true(f.mono_ns - last <= WB_TRACE_SYNC_INTERVAL_MAX_NS);
		assert_true(st.frames_appended - st.frames_synced <= 2000);
	}
	assert_int_equal(wb_trace_close(w, NULL), 0);
	wb_trace_writer_free(w);
	unlink(path);
}

/* A small closed trace: 2 channels, 3 frames a block, 10 frames. */
static uint8_t *small_trace(size_t *ret_len, double **ret_frames, bool closed)
{
	struct wb_trace_info info;
	struct fake_clock f;
	const struct wb_trace_writer_options *o = frozen_clock(&f);
	const char *path = new_path("small.wbt");
	double *frames = random_frames(10, 2, true);

	make_info(&info, 2, 3);
	info.rig_text = "[daq]\nrate_hz = 2000\n";
	info.params_json = "{}";
	wb_trace_writer *w = write_trace(path, &info, o, frames, 10, 4, NULL);
	if (closed)
		assert_int_equal(wb_trace_close(w, NULL), 0);
	else
		assert_int_equal(wb_trace_flush(w), 0);
	wb_trace_writer_free(w);
	uint8_t *b = slurp(path, ret_len);
	unlink(path);
	*ret_frames = frames;
	return b;
}

/* Cut anywhere, a trace reads back up to its last whole block, flagged;
 * cut within the header, it is an error. */
static void test_truncation_every_byte(void **state)
{
	(void)state;
	size_t len;
	double *frames;
	uint8_t *b = small_trace(&len, &frames, true);
	size_t offs[16];
	size_t nb = block_offsets(b, len, offs, 16);
	uint32_t H = rd32(b + 16);

	assert_int_equal(nb, 5); /* 3 + 3 + 3 + 1 frames, end */
	assert_int_equal(len, offs[4] + 48);
	for (size_t cut = 0; cut <= len; cut++) {
		if (cut < H) {
			wb_error e;
			parse_fails(b, cut, &e);
			assert_int_equal(e.code, EBADMSG);
			assert_string_equal(e.field, cut == 0 ? "" : "header");
			continue;
		}
		wb_trace *t = parse_ok(b, cut, 0);
		struct wb_trace_status st;
		wb_trace_get_status(t, &st);
		/* whole data blocks within cut */
		size_t whole = 0, fr = 0;
		while (whole < 4 && offs[whole + 1] <= cut) {
			fr += whole < 3 ? 3 : 1;
			whole++;
		}
		assert_int_equal(st.blocks, whole);
		assert_int_equal(st.frames, fr);
		assert_int_equal(st.file_bytes, cut);
		check_frames(t, frames, fr, 2);
		if (cut == len) {
			assert_int_equal(st.tail, WB_TRACE_TAIL_CLOSED);
			assert_false(st.truncated);
		} else {
			assert_true(st.truncated);
			assert_true(wb_trace_truncated(t));
			bool at_boundary = cut == H;
			for (size_t k = 0; k < nb; k++)
				at_boundary |= cut == offs[k];
			assert_int_equal(st.tail,
			                 at_boundary ? WB_TRACE_TAIL_OPEN : WB_TRACE_TAIL_PARTIAL);
			assert_int_equal(st.valid_bytes, whole ? offs[whole] : H);
		}
		uint8_t sha[32];
		wb_sha256_digest(b, cut, sha);
		assert_memory_equal(st.sha256, sha, 32);
		wb_trace_free(t);

		/* now and then through a real file */
		if (cut % 13 == 0) {
			const char *path = new_path("cut.wbt");
			spit(path, b, cut);
			t = wb_trace_open(path, 0, NULL);
			assert_non_null(t);
			assert_int_equal(wb_trace_frames(t), fr);
			assert_int_equal(wb_trace_truncated(t), cut != len);
			wb_trace_free(t);
			unlink(path);
		}
	}

	/* the words for it */
	wb_trace *t = parse_ok(b, offs[3], 0);
	char msg[160];
	wb_trace_format_tail(t, msg, sizeof(msg));
	assert_string_equal(msg, "truncated after block 2 of an unclosed trace");
	wb_trace_free(t);
	t = parse_ok(b, offs[3] + 40, 0);
	wb_trace_format_tail(t, msg, sizeof(msg));
	assert_string_equal(msg, "truncated after block 2 of an unclosed trace: the file "
	                         "ends 40 bytes into block 3");
	wb_trace_free(t);
	t = parse_ok(b, H, 0);
	wb_trace_format_tail(t, msg, sizeof(msg));
	assert_string_equal(msg, "truncated after the header of an unclosed trace");
	wb_trace_free(t);
	free(b);
	free(frames);
}

/* Zeros after the last whole block of an unclosed trace are a crash's
 * leftovers; after an end block, or not all zero, they are damage. */
static void test_zero_tail(void **state)
{
	(void)state;
	size_t len;
	double *frames;
	uint8_t *b = small_trace(&len, &frames, false);
	static const size_t extra[] = { 1, 31, 32, 33, 4096 };

	for (size_t i = 0; i < sizeof(extra) / sizeof(extra[0]); i++) {
		uint8_t *z = calloc(1, len + extra[i]);
		assert_non_null(z);
		memcpy(z, b, len);
		wb_trace *t = parse_ok(z, len + extra[i], 0);
		struct wb_trace_status st;
		wb_trace_get_status(t, &st);
		assert_int_equal(st.tail, WB_TRACE_TAIL_ZEROS);
		assert_true(st.truncated);
		assert_int_equal(st.frames, 10);
		assert_int_equal(st.valid_bytes, len);
		check_frames(t, frames, 10, 2);
		char msg[160], want[160];
		wb_trace_format_tail(t, msg, sizeof(msg));
		snprintf(want, sizeof(want),
		         "truncated after block 3 of an unclosed trace: "
		         "%zu zero bytes follow",
		         extra[i]);
		assert_string_equal(msg, want);
		wb_trace_free(t);

		/* one nonzero byte in 32 or more: damage, not a tail */
		if (extra[i] >= 32) {
			z[len + extra[i] - 1] = 1;
			wb_error e;
			parse_fails(z, len + extra[i], &e);
			assert_int_equal(e.code, EBADMSG);
			assert_true(is_block(&e));
			assert_int_equal(err_block(&e), 4);
			assert_int_equal(err_offset(&e), len);
			assert_string_equal(e.message, "block header checksum mismatch");
		}
		free(z);
	}
	free(b);
	free(frames);

	/* after an end block, even zeros are too much */
	b = small_trace(&len, &frames, true);
	uint8_t *z = calloc(1, len + 8);
	assert_non_null(z);
	memcpy(z, b, len);
	wb_error e;
	parse_fails(z, len + 8, &e);
	assert_true(is_block(&e));
	assert_int_equal(err_block(&e), 4);
	assert_int_equal(err_offset(&e), len - 48);
	assert_string_equal(e.message, "8 bytes follow the end block");
	free(z);
	free(b);
	free(frames);
}

/* A flipped bit anywhere in a block is a checksum error naming that block
 * and its offset, the last block of an unclosed trace included. */
static void test_bitflip_blocks(void **state)
{
	(void)state;

	for (int closed = 1; closed >= 0; closed--) {
		size_t len;
		double *frames;
		uint8_t *b = small_trace(&len, &frames, closed);
		size_t offs[16];
		size_t nb = block_offsets(b, len, offs, 16);

		for (size_t k = 0; k < nb; k++) {
			size_t end = k + 1 < nb ? offs[k + 1] : len;
			for (size_t at = offs[k]; at < end; at++) {
				/* every bit of block 1, a random one elsewhere */
				unsigned lo = 0, hi = 7;
				if (k != 1)
					lo = hi = tu_int(0, 7);
				for (unsigned bit = lo; bit <= hi; bit++) {
					b[at] ^= (uint8_t)(1u << bit);
					wb_error e;
					parse_fails(b, len, &e);
					assert_int_equal(e.code, EBADMSG);
					assert_true(is_block(&e));
					assert_int_equal(err_block(&e), k);
					assert_int_equal(err_offset(&e), offs[k]);
					size_t rel = at - offs[k];
					assert_string_equal(e.message,
					                    rel < 28
					                            ? "block header checksum mismatch"
					                            : "checksum mismatch");
					if (rel >= 32 && bit == lo) {
						char msg[200], want[200];
						format_as(&e, "rep.wbt", msg, sizeof(msg));
						snprintf(want, sizeof(want),
						         "rep.wbt: block %zu at byte %zu: "
						         "checksum mismatch",
						         k, offs[k]);
						assert_string_equal(msg, want);
					}
					b[at] ^= (uint8_t)(1u << bit);
				}
			}
		}

		/* salvage: the blocks before the damage */
		size_t at = offs[2] + 32 + tu_int(0, 47);
		b[at] ^= 0x10;
		wb_trace *t = parse_ok(b, len, WB_TRACE_SALVAGE);
		struct wb_trace_status st;
		wb_trace_get_status(t, &st);
		assert_int_equal(st.tail, WB_TRACE_TAIL_DAMAGED);
		assert_true(st.truncated);
		assert_int_equal(st.blocks, 2);
		assert_int_equal(st.valid_bytes, offs[2]);
		check_frames(t, frames, 6, 2);
		const wb_error *d = wb_trace_damage(t);
		assert_non_null(d);
		assert_int_equal(d->code, EBADMSG);
		assert_int_equal(err_block(d), 2);
		assert_int_equal(err_offset(d), offs[2]);
		char msg[200], want[200];
		wb_trace_format_tail(t, msg, sizeof(msg));
		snprintf(want, sizeof(want),
		         "damaged after block 1, salvaged 6 frames: block 2 "
		         "at byte %zu: checksum mismatch",
		         offs[2]);
		assert_string_equal(msg, want);
		wb_trace_free(t);
		b[at] ^= 0x10;
		/* an intact trace reads the same with or without salvage */
		t = parse_ok(b, len, WB_TRACE_SALVAGE);
		assert_int_equal(wb_trace_frames(t), 10);
		assert_null(wb_trace_damage(t));
		wb_trace_free(t);
		free(b);
		free(frames);
	}
}

/* A damaged header is an error, never a trace. */
static void test_header_damage(void **state)
{
	(void)state;
	size_t len;
	double *frames;
	uint8_t *b = small_trace(&len, &frames, true);
	uint32_t H = rd32(b + 16);

	for (size_t at = 0; at < H; at++) {
		unsigned bit = tu_int(0, 7);
		b[at] ^= (uint8_t)(1u << bit);
		wb_error e;
		parse_fails(b, len, &e);
		assert_string_equal(e.field, "header");
		if (at >= 8 && at < 12 && rd32(b + 8) > 1)
			assert_int_equal(e.code, EPROTONOSUPPORT);
		else
			assert_int_equal(e.code, EBADMSG);
		if (at < 8)
			assert_string_equal(e.message, "not a wingbench trace (bad magic)");
		else if (at >= 20)
			assert_string_equal(e.message, "checksum mismatch");
		/* salvage does not help with a header */
		assert_null(wb_trace_parse(b, len, WB_TRACE_SALVAGE, NULL, NULL));
		b[at] ^= (uint8_t)(1u << bit);
	}
	wb_trace *t = parse_ok(b, len, 0);
	wb_trace_free(t);

	/* checksum right, contents wrong (a foreign writer) */
	struct {
		size_t at;
		uint32_t value;
		const char *message;
	} bad[] = {
		{ 20, 0, "channel count 0 is out of range (1 to 256)" },
		{ 20, 300, "channel count 300 is out of range (1 to 256)" },
		{ 32, 0, "oversampling factor is 0" },
		{ 36, 0, "frames per block 0 is out of range" },
		{ 80, 0, "channel 0: empty name" },
		{ 144, 0, "channels 0 and 1 have the same name" },
		{ 24, 0, "sample rate is not a positive number" },
	};
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		uint8_t *c = malloc(len);
		assert_non_null(c);
		memcpy(c, b, len);
		if (bad[i].at == 24) {
			memset(c + 24, 0xff, 8); /* a NaN rate */
		} else if (bad[i].at == 144) {
			memcpy(c + 144, "sg0\0\0\0\0", 8);
		} else {
			wr32(c + bad[i].at, bad[i].value);
		}
		wr32(c + H - 4, ref_crc(c, H - 4));
		wb_error e;
		parse_fails(c, len, &e);
		assert_int_equal(e.code, EBADMSG);
		assert_string_equal(e.field, "header");
		assert_string_equal(e.message, bad[i].message);
		free(c);
	}
	free(b);
	free(frames);
}

/* A newer major version is refused with its number; a newer minor version
 * of ours is read, extra header fields and all. */
static void test_versions(void **state)
{
	(void)state;
	size_t len;
	double *frames;
	uint8_t *b = small_trace(&len, &frames, true);
	uint32_t H = rd32(b + 16);
	wb_error e;
	char msg[200];

	wr32(b + 8, 3);
	wr32(b + H - 4, ref_crc(b, H - 4));
	parse_fails(b, len, &e);
	assert_int_equal(e.code, EPROTONOSUPPORT);
	assert_string_equal(e.field, "header");
	format_as(&e, "rep01.wbt", msg, sizeof(msg));
	assert_string_equal(msg, "rep01.wbt: header: format version 3 is newer than this "
	                         "reader (1)");
	/* even with a header this reader could not make sense of */
	wr32(b + 16, 7);
	parse_fails(b, len, &e);
	assert_int_equal(e.code, EPROTONOSUPPORT);

	wr32(b + 16, H);
	wr32(b + 8, 0);
	wr32(b + H - 4, ref_crc(b, H - 4));
	parse_fails(b, len, &e);
	assert_int_equal(e.code, EBADMSG);
	assert_string_equal(e.message, "format version 0 is invalid");

	/* version 1.7 with 16 more header bytes, non-zero, before the CRC */
	wr32(b + 8, 1);
	wr32(b + 12, 7);
	uint8_t *n = malloc(len + 16);
	assert_non_null(n);
	memcpy(n, b, H - 4);
	memset(n + H - 4, 0xab, 16);
	memcpy(n + H + 12, b + H - 4, len - (H - 4));
	wr32(n + 16, H + 16);
	wr32(n + H + 12, ref_crc(n, H + 12));
	wb_trace *t = parse_ok(n, len + 16, 0);
	struct wb_trace_status st;
	wb_trace_get_status(t, &st);
	assert_int_equal(st.version_major, 1);
	assert_int_equal(st.version_minor, 7);
	assert_int_equal(st.tail, WB_TRACE_TAIL_CLOSED);
	check_frames(t, frames, 10, 2);
	assert_string_equal(wb_trace_get_info(t)->params_json, "{}");
	wb_trace_free(t);
	free(n);
	free(b);
	free(frames);
}

/* A block with valid checksums, as a foreign writer might make it:
 * 32 header bytes then plen payload bytes at dst. Returns its size. */
static size_t craft_block(uint8_t *dst, const char *type, uint32_t n, uint64_t seq, uint64_t first,
                          const uint8_t *payload, size_t plen)
{
	memcpy(dst, type, 4);
	wr32(dst + 4, n);
	for (int i = 0; i < 8; i++) {
		dst[8 + i] = (uint8_t)(seq >> (8 * i));
		dst[16 + i] = (uint8_t)(first >> (8 * i));
	}
	wr32(dst + 24, ref_crc(dst, 24));
	memcpy(dst + 32, payload, plen);
	wr32(dst + 28, ref_crc(dst + 32, plen));
	return 32 + plen;
}

/* Blocks whose checksums hold but whose fields do not fit: a foreign
 * writer's, or a reader's bug. */
static void test_crafted_blocks(void **state)
{
	(void)state;
	size_t len;
	double *frames;
	uint8_t *b = small_trace(&len, &frames, true); /* 2 channels, F = 3 */
	uint32_t H = rd32(b + 16);
	uint8_t *c = malloc(H + 4 * 80 + 128);
	uint8_t payload[64];
	wb_error e;

	assert_non_null(c);
	for (size_t i = 0; i < sizeof(payload); i++)
		payload[i] = (uint8_t)tu_next();
	memcpy(c, b, H);

	size_t n = craft_block(c + H, "WBDA", 4, 0, 0, payload, 64);
	parse_fails(c, H + n, &e);
	assert_int_equal(err_block(&e), 0);
	assert_int_equal(err_offset(&e), H);
	assert_string_equal(e.message, "frame count 4 is out of range (1 to 3)");

	n = craft_block(c + H, "WBDA", 0, 0, 0, payload, 0);
	parse_fails(c, H + n, &e);
	assert_string_equal(e.message, "frame count 0 is out of range (1 to 3)");

	n = craft_block(c + H, "WBXX", 1, 0, 0, payload, 16);
	parse_fails(c, H + n, &e);
	assert_string_equal(e.message, "unknown block type 57 42 58 58");

	n = craft_block(c + H, "WBDA", 1, 0, 7, payload, 16);
	parse_fails(c, H + n, &e);
	assert_string_equal(e.message, "first frame 7, expected 0");

	/* one good block of 2 frames, then end blocks that do not fit it */
	size_t k = craft_block(c + H, "WBDA", 2, 0, 0, payload, 32);
	n = craft_block(c + H + k, "WBEN", 0, 1, 5, payload, 16);
	parse_fails(c, H + k + n, &e);
	assert_int_equal(err_block(&e), 1);
	assert_int_equal(err_offset(&e), H + k);
	assert_string_equal(e.message, "end block counts 5 frames, the blocks hold 2");
	n = craft_block(c + H + k, "WBEN", 1, 1, 2, payload, 16);
	parse_fails(c, H + k + n, &e);
	assert_string_equal(e.message, "end block has a frame count (1)");
	n = craft_block(c + H + k, "WBEN", 0, 1, 2, payload, 16);
	wb_trace *t = parse_ok(c, H + k + n, 0);
	struct wb_trace_status st;
	wb_trace_get_status(t, &st);
	assert_int_equal(st.tail, WB_TRACE_TAIL_CLOSED);
	assert_int_equal(st.frames, 2);
	assert_true(st.end_time_ns == (int64_t)rd64(payload));
	assert_true(st.elapsed_ns == (int64_t)rd64(payload + 8));
	for (size_t i = 0; i < 2; i++)
		for (size_t ch = 0; ch < 2; ch++)
			assert_true(memcmp(&wb_trace_channel(t, ch)[i], payload + 16 * i + 8 * ch,
			                   8) == 0);
	wb_trace_free(t);
	free(c);
	free(b);
	free(frames);
}

/* Blocks lost, repeated or moved are corruption, named. */
static void test_block_order(void **state)
{
	(void)state;
	size_t len;
	double *frames;
	uint8_t *b = small_trace(&len, &frames, true);
	size_t offs[16];
	block_offsets(b, len, offs, 16);
	size_t bs = offs[1] - offs[0]; /* blocks 0..2 are alike in size */
	uint8_t *c = malloc(len + bs);
	wb_error e;

	assert_non_null(c);
	/* swap blocks 1 and 2 */
	memcpy(c, b, len);
	memcpy(c + offs[1], b + offs[2], bs);
	memcpy(c + offs[2], b + offs[1], bs);
	parse_fails(c, len, &e);
	assert_int_equal(err_block(&e), 1);
	assert_int_equal(err_offset(&e), offs[1]);
	assert_string_equal(e.message, "sequence number 2, expected 1");
	/* block 1 lost */
	memcpy(c, b, offs[1]);
	memcpy(c + offs[1], b + offs[2], len - offs[2]);
	parse_fails(c, len - bs, &e);
	assert_int_equal(err_block(&e), 1);
	assert_string_equal(e.message, "sequence number 2, expected 1");
	/* block 1 twice */
	memcpy(c, b, offs[2]);
	memcpy(c + offs[2], b + offs[1], bs);
	memcpy(c + offs[2] + bs, b + offs[2], len - offs[2]);
	parse_fails(c, len + bs, &e);
	assert_int_equal(err_block(&e), 2);
	assert_int_equal(err_offset(&e), offs[2]);
	assert_string_equal(e.message, "sequence number 1, expected 2");
	free(c);
	free(b);
	free(frames);
}

static void test_append_after_close(void **state)
{
	(void)state;
	struct wb_trace_info info;
	const char *path = new_path("closed.wbt");
	double frame[3] = { 1, 2, 3 };
	uint8_t sha[32], keep[32];

	make_info(&info, 3, 0);
	wb_trace_writer *w = wb_trace_create(path, &info, NULL);
	assert_non_null(w);
	assert_int_equal(wb_trace_append(w, frame, 1), 0);
	assert_int_equal(wb_trace_append(w, NULL, 0), 0);
	assert_int_equal(wb_trace_append(w, NULL, 1), -EINVAL);
	assert_int_equal(wb_trace_close(w, sha), 0);
	size_t len;
	uint8_t *before = slurp(path, &len);

	memcpy(keep, sha, 32);
	assert_int_equal(wb_trace_append(w, frame, 1), -EBADF);
	assert_int_equal(wb_trace_append(w, frame, 0), -EBADF);
	assert_int_equal(wb_trace_flush(w), -EBADF);
	assert_int_equal(wb_trace_close(w, sha), -EBADF);
	assert_memory_equal(sha, keep, 32);
	assert_int_equal(wb_trace_append(NULL, frame, 1), -EINVAL);
	assert_int_equal(wb_trace_close(NULL, sha), -EINVAL);
	assert_null(wb_trace_writer_free(w));
	assert_null(wb_trace_writer_free(NULL));
	assert_null(wb_trace_free(NULL));

	size_t len2;
	uint8_t *after = slurp(path, &len2);
	assert_int_equal(len, len2);
	assert_memory_equal(before, after, len);
	free(before);
	free(after);
}

/* O_EXCL: an existing file, trace or not, is never touched. */
static void test_excl(void **state)
{
	(void)state;
	struct wb_trace_info info;
	const char *path = new_path("precious");
	double frame[2] = { 1, 2 };

	spit(path, "precious data", 13);
	make_info(&info, 2, 0);
	errno = 0;
	assert_null(wb_trace_create(path, &info, NULL));
	assert_int_equal(errno, EEXIST);
	size_t len;
	uint8_t *b = slurp(path, &len);
	assert_int_equal(len, 13);
	assert_memory_equal(b, "precious data", 13);
	free(b);

	const char *tp = new_path("trace.wbt");
	wb_trace_writer *w = wb_trace_create(tp, &info, NULL);
	assert_non_null(w);
	assert_int_equal(wb_trace_append(w, frame, 1), 0);
	assert_int_equal(wb_trace_close(w, NULL), 0);
	wb_trace_writer_free(w);
	uint8_t sha1[32], sha2[32];
	assert_int_equal(wb_sha256_file(tp, sha1), 0);
	errno = 0;
	assert_null(wb_trace_create(tp, &info, NULL));
	assert_int_equal(errno, EEXIST);
	assert_int_equal(wb_sha256_file(tp, sha2), 0);
	assert_memory_equal(sha1, sha2, 32);

	/* nowhere to create */
	errno = 0;
	assert_null(wb_trace_create("/nonexistent-folder/x.wbt", &info, NULL));
	assert_int_equal(errno, ENOENT);
}

/* Closed: mode 0444, and the digest close returns is the file's. */
static void test_closed_file(void **state)
{
	(void)state;
	struct wb_trace_info info;
	const char *path = new_path("ro.wbt");
	double *frames = random_frames(5000, 9, false);
	uint8_t sha[32], file_sha[32];
	struct stat st;

	make_info(&info, 9, 0);
	write_trace(path, &info, NULL, frames, 5000, 333, sha);
	assert_int_equal(stat(path, &st), 0);
	assert_int_equal(st.st_mode & 07777, 0444);
	assert_true(S_ISREG(st.st_mode));
	assert_int_equal(wb_sha256_file(path, file_sha), 0);
	assert_memory_equal(sha, file_sha, 32);
	wb_trace *t = wb_trace_open(path, 0, NULL);
	assert_non_null(t);
	struct wb_trace_status ts;
	wb_trace_get_status(t, &ts);
	assert_memory_equal(ts.sha256, sha, 32);
	assert_int_equal(ts.file_bytes, (uint64_t)st.st_size);
	assert_true(ts.elapsed_ns >= 0);
	check_frames(t, frames, 5000, 9);
	wb_trace_free(t);
	if (geteuid() != 0) { /* root may write anyway */
		errno = 0;
		assert_true(open(path, O_WRONLY | O_CLOEXEC) < 0);
		assert_int_equal(errno, EACCES);
	}
	free(frames);
}

/* A writer freed without close keeps its frames, as a truncated trace. */
static void test_free_unclosed(void **state)
{
	(void)state;
	struct wb_trace_info info;
	struct fake_clock f;
	const struct wb_trace_writer_options *o = frozen_clock(&f);
	const char *path = new_path("unclosed.wbt");
	double *frames = random_frames(10, 3, true);
	struct stat st;

	make_info(&info, 3, 4);
	wb_trace_writer *w = write_trace(path, &info, o, frames, 10, 10, NULL);
	struct wb_trace_writer_stats ws;
	wb_trace_writer_get_stats(w, &ws);
	assert_int_equal(ws.frames_written, 8);
	assert_int_equal(ws.frames_synced, 0);
	wb_trace_writer_free(w);
	assert_int_equal(stat(path, &st), 0);
	assert_int_equal(st.st_mode & 07777, 0444);
	wb_trace *t = wb_trace_open(path, 0, NULL);
	assert_non_null(t);
	struct wb_trace_status ts;
	wb_trace_get_status(t, &ts);
	assert_int_equal(ts.tail, WB_TRACE_TAIL_OPEN);
	assert_int_equal(ts.blocks, 3);
	check_frames(t, frames, 10, 3);
	wb_trace_free(t);
	free(frames);
}

static void test_invalid_info(void **state)
{
	(void)state;
	struct wb_trace_info info, bad;
	struct wb_trace_channel ch[3] = { { "a", "V", 0 }, { "b", "V", 1 }, { "c", "V", 2 } };
	struct wb_trace_writer_options o = { 0 };
	const char *path = new_path("invalid.wbt");
	char *big = malloc(WB_TRACE_TEXT_MAX + 1);

	assert_non_null(big);
	memset(big, 'x', WB_TRACE_TEXT_MAX);
	big[WB_TRACE_TEXT_MAX] = '\0';
	make_info(&info, 3, 0);
	info.channels = ch;

	for (int k = 0; k < 19; k++) {
		struct wb_trace_channel c2[3];
		memcpy(c2, ch, sizeof(c2));
		bad = info;
		bad.channels = c2;
		const struct wb_trace_writer_options *opts = NULL;
		const char *p = path;
		switch (k) {
		case 0:
			bad.n_channels = 0;
			break;
		case 1:
			bad.n_channels = WB_TRACE_CHANNELS_MAX + 1;
			break;
		case 2:
			bad.channels = NULL;
			break;
		case 3:
			c2[1].name[0] = '\0';
			break;
		case 4:
			memcpy(c2[1].name, "a", 2);
			break; /* twice "a" */
		case 5:
			memset(c2[1].name, 'n', sizeof(c2[1].name));
			break; /* no NUL */
		case 6:
			memset(c2[1].unit, 'u', sizeof(c2[1].unit));
			break;
		case 7:
			memcpy(c2[1].name, "a,b", 4);
			break; /* CSV-unsafe */
		case 8:
			memcpy(c2[1].name, "a\nb", 4);
			break;
		case 9:
			bad.sample_rate_hz = 0;
			break;
		case 10:
			bad.sample_rate_hz = (double)NAN;
			break;
		case 11:
			bad.sample_rate_hz = (double)INFINITY;
			break;
		case 12:
			bad.oversampling = 0;
			break;
		case 13:
			bad.frames_per_block = WB_TRACE_BLOCK_PAYLOAD_MAX;
			break;
		case 14:
			bad.rig_text = big;
			break;
		case 15:
			o.sync_interval_ns = -1;
			opts = &o;
			break;
		case 16:
			o.sync_interval_ns = WB_TRACE_SYNC_INTERVAL_MAX_NS + 1;
			opts = &o;
			break;
		case 17:
			p = NULL;
			break;
		case 18:
			p = "";
			break;
		}
		errno = 0;
		assert_null(wb_trace_create(p, &bad, opts));
		if (errno != EINVAL)
			fail_msg("case %d: errno %d", k, errno);
		assert_int_equal(access(path, F_OK), -1);
	}
	errno = 0;
	assert_null(wb_trace_create(path, NULL, NULL));
	assert_int_equal(errno, EINVAL);

	/* at the limits: fine */
	bad = info;
	bad.rig_text = big + 1; /* WB_TRACE_TEXT_MAX - 1 bytes */
	bad.frames_per_block = WB_TRACE_BLOCK_PAYLOAD_MAX / (3 * 8);
	memcpy(ch[2].name, "0123456789012345678901234567890", 32);
	memcpy(ch[2].unit, "012345678901234", 16);
	wb_trace_writer *w = wb_trace_create(path, &bad, NULL);
	assert_non_null(w);
	assert_int_equal(wb_trace_close(w, NULL), 0);
	wb_trace_writer_free(w);
	wb_trace *t = wb_trace_open(path, 0, NULL);
	assert_non_null(t);
	assert_int_equal(strlen(wb_trace_get_info(t)->rig_text), WB_TRACE_TEXT_MAX - 1);
	assert_string_equal(wb_trace_get_info(t)->channels[2].name, ch[2].name);
	assert_int_equal(wb_trace_frames(t), 0);
	assert_non_null(wb_trace_channel(t, 0));
	wb_trace_free(t);
	unlink(path);
	free(big);
}

static void test_open_errors(void **state)
{
	(void)state;
	wb_error e;
	char msg[200];

	memset(&e, 0, sizeof(e));
	errno = 0;
	assert_null(wb_trace_open("/nonexistent/rep01.wbt", 0, &e));
	assert_int_equal(errno, ENOENT);
	assert_int_equal(e.code, ENOENT);
	assert_string_equal(e.field, "");
	assert_string_equal(e.file, "/nonexistent/rep01.wbt");
	format_as(&e, "rep01.wbt", msg, sizeof(msg));
	assert_string_equal(msg, "rep01.wbt: No such file or directory");

	assert_null(wb_trace_open(tmpdir, 0, &e));
	assert_int_equal(e.code, EISDIR);
	assert_null(wb_trace_open(NULL, 0, &e));
	assert_int_equal(e.code, EINVAL);

	const char *path = new_path("empty.wbt");
	spit(path, "", 0);
	assert_null(wb_trace_open(path, 0, &e));
	assert_int_equal(e.code, EBADMSG);
	assert_string_equal(e.field, "");
	assert_string_equal(e.message, "empty file");
	assert_string_equal(e.file, path);

	path = new_path("text.csv");
	spit(path, "t_s,sg0\n0,1\n", 12);
	assert_null(wb_trace_open(path, 0, &e));
	assert_int_equal(e.code, EBADMSG);
	format_as(&e, "text.csv", msg, sizeof(msg));
	assert_string_equal(msg, "text.csv: header: not a wingbench trace (bad magic)");

	/* left alone on success */
	memset(&e, 0x5a, sizeof(e));
	wb_error keep = e;
	size_t len;
	double *frames;
	uint8_t *b = small_trace(&len, &frames, true);
	wb_trace *t = wb_trace_parse(b, len, 0, NULL, &e);
	assert_non_null(t);
	assert_memory_equal(&e, &keep, sizeof(e));
	wb_trace_free(t);
	assert_null(wb_trace_parse(NULL, 5, 0, NULL, &e));
	assert_int_equal(e.code, EINVAL);
	free(b);
	free(frames);
}

/* A write that fails (here: the file size limit) sticks; the file reads
 * back up to its last whole block. Run in a child, which may lower its
 * limits. */
static void test_write_error_sticks(void **state)
{
	(void)state;
	struct wb_trace_info info;
	const char *path = new_path("efbig.wbt");
	double frames[4 * 8];

	for (size_t i = 0; i < 32; i++)
		frames[i] = (double)i;
	make_info(&info, 4, 8);
	fflush(NULL);
	pid_t pid = fork();
	assert_true(pid >= 0);
	if (pid == 0) {
		struct fake_clock f;
		const struct wb_trace_writer_options *o = frozen_clock(&f);
		signal(SIGXFSZ, SIG_IGN);
		/* header + one block of 8 frames (288 bytes) + 100 bytes */
		wb_trace_writer *w = wb_trace_create(path, &info, o);
		if (!w)
			_exit(10);
		struct wb_trace_writer_stats st;
		wb_trace_writer_get_stats(w, &st);
		struct rlimit rl = { st.bytes_written + 288 + 100, st.bytes_written + 288 + 100 };
		if (setrlimit(RLIMIT_FSIZE, &rl) < 0)
			_exit(11);
		if (wb_trace_append(w, frames, 8) != 0)
			_exit(12);
		if (wb_trace_append(w, frames, 8) != -EFBIG)
			_exit(13);
		if (wb_trace_append(w, frames, 1) != -EFBIG || wb_trace_flush(w) != -EFBIG)
			_exit(14);
		uint8_t sha[32] = { 0 };
		if (wb_trace_close(w, sha) != -EFBIG || sha[0] != 0 || sha[31] != 0)
			_exit(15);
		if (wb_trace_append(w, frames, 1) != -EBADF)
			_exit(16);
		wb_trace_writer_free(w);
		_exit(0);
	}
	int status;
	assert_int_equal(waitpid(pid, &status, 0), pid);
	assert_true(WIFEXITED(status));
	assert_int_equal(WEXITSTATUS(status), 0);

	struct stat st;
	assert_int_equal(stat(path, &st), 0);
	assert_int_equal(st.st_mode & 07777, 0444);
	wb_trace *t = wb_trace_open(path, 0, NULL);
	assert_non_null(t);
	struct wb_trace_status ts;
	wb_trace_get_status(t, &ts);
	assert_int_equal(ts.tail, WB_TRACE_TAIL_PARTIAL);
	assert_int_equal(ts.blocks, 1);
	assert_int_equal(ts.file_bytes, ts.valid_bytes + 100);
	check_frames(t, frames, 8, 4);
	wb_trace_free(t);
}

/* ---- the NumPy reader --------------------------------------------------- */

static char *read_text(const char *path)
{
	size_t len;
	uint8_t *b = slurp(path, &len);
	char *s = realloc(b, len + 1);

	assert_non_null(s);
	s[len] = '\0';
	return s;
}

/* Runs /usr/bin/python3 with args, stdout and stderr to files; returns the
 * exit status, or -1 when it did not exit. */
static int run_python(const char *const *args, const char *out, const char *err)
{
	posix_spawn_file_actions_t fa;
	const char *argv[16];
	size_t n = 0;
	pid_t pid;
	int status;

	argv[n++] = "/usr/bin/python3";
	while (*args && n < 15)
		argv[n++] = *args++;
	argv[n] = NULL;
	assert_int_equal(posix_spawn_file_actions_init(&fa), 0);
	posix_spawn_file_actions_addopen(&fa, 1, out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
	posix_spawn_file_actions_addopen(&fa, 2, err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
	fflush(NULL);
	assert_int_equal(posix_spawn(&pid, argv[0], &fa, NULL, (char *const *)argv, environ), 0);
	posix_spawn_file_actions_destroy(&fa);
	assert_int_equal(waitpid(pid, &status, 0), pid);
	return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* The same, failing the test with what it said unless it exits want. */
static void expect_python(const char *const *args, const char *out, const char *err, int want)
{
	int rc = run_python(args, out, err);

	if (rc != want) {
		char *e = read_text(err);
		fail_msg("%s exited %d, expected %d: %s", args[0], rc, want, e);
	}
}

static void write_csv(const char *path, const double *frames, size_t nframes, size_t nch,
                      double rate_hz)
{
	FILE *f = fopen(path, "we");

	assert_non_null(f);
	fprintf(f, "t_s");
	for (size_t c = 0; c < nch; c++)
		fprintf(f, ",%s", chan_pool[c].name);
	fprintf(f, "\n");
	for (size_t i = 0; i < nframes; i++) {
		fprintf(f, "%.17g", (double)i / rate_hz);
		for (size_t c = 0; c < nch; c++)
			fprintf(f, ",%.17g", frames[i * nch + c]);
		fprintf(f, "\n");
	}
	assert_int_equal(fclose(f), 0);
}

static void test_python_reader(void **state)
{
	(void)state;
	const char *src = getenv("WB_SOURCE");
	char script[512], doc[512];
	const char *out = new_path("py.out"), *err = new_path("py.err");

	if (!src || access("/usr/bin/python3", X_OK) != 0) {
		fprintf(stderr, "# no /usr/bin/python3 or WB_SOURCE: skipped\n");
		skip();
	}
	snprintf(script, sizeof(script), "%s/tests/read_trace.py", src);
	snprintf(doc, sizeof(doc), "%s/schemas/trace-format.md", src);
	const char *probe[] = { "-c", "import numpy", NULL };
	if (run_python(probe, out, err) != 0) {
		fprintf(stderr, "# no numpy for /usr/bin/python3: skipped\n");
		skip();
	}

	/* 9 channels, 5000 frames, random chunks, the real clock */
	struct wb_trace_info info;
	const size_t nch = 9, nframes = 5000;
	double *frames = random_frames(nframes, nch, false);
	const char *path = new_path("py.wbt"), *csv = new_path("py.csv");
	uint8_t sha[32];
	char hex[65];

	make_info(&info, nch, 700);
	frames[7] = -0.0;
	frames[8] = 4.9e-324;
	write_trace(path, &info, NULL, frames, nframes, 450, sha);
	write_csv(csv, frames, nframes, nch, info.sample_rate_hz);
	wb_sha256_to_hex(sha, hex);

	const char *a1[] = { script, "--csv", csv, "--check-recipe", doc, path, NULL };
	expect_python(a1, out, err, 0);
	json_error_t je;
	json_t *j = json_load_file(out, 0, &je);
	if (!j)
		fail_msg("read_trace.py output is not JSON: %s", je.text);
	json_t *chans = json_object_get(j, "channels");
	assert_int_equal(json_array_size(chans), nch);
	for (size_t c = 0; c < nch; c++) {
		json_t *cj = json_array_get(chans, c);
		assert_string_equal(json_string_value(json_object_get(cj, "name")),
		                    chan_pool[c].name);
		assert_string_equal(json_string_value(json_object_get(cj, "unit")), "V");
		assert_int_equal(json_integer_value(json_object_get(cj, "daq_channel")), c);
	}
	assert_true(json_real_value(json_object_get(j, "sample_rate_hz")) == 2000.0);
	assert_int_equal(json_integer_value(json_object_get(j, "oversampling")), 4);
	assert_int_equal(json_integer_value(json_object_get(j, "frames_per_block")), 700);
	assert_true(json_integer_value(json_object_get(j, "start_time_ns")) == info.start_time_ns);
	assert_string_equal(json_string_value(json_object_get(j, "calibration_serial")), "FT90017");
	char cal[65];
	wb_sha256_to_hex(info.calibration_sha256, cal);
	assert_string_equal(json_string_value(json_object_get(j, "calibration_sha256")), cal);
	assert_string_equal(json_string_value(json_object_get(j, "software_version")),
	                    info.software_version);
	assert_string_equal(json_string_value(json_object_get(j, "params_json")), test_params);
	assert_string_equal(json_string_value(
				    json_object_get(json_object_get(j, "params"), "wing")),
	                    "Wing8235");
	assert_string_equal(json_string_value(json_object_get(j, "rig_text")), test_rig);
	assert_int_equal(json_integer_value(json_object_get(j, "frames")), nframes);
	assert_true(json_is_true(json_object_get(j, "closed")));
	assert_true(json_is_false(json_object_get(j, "truncated")));
	assert_string_equal(json_string_value(json_object_get(j, "tail")), "closed");
	assert_string_equal(json_string_value(json_object_get(j, "sha256")), hex);
	json_t *cmp = json_object_get(j, "csv");
	assert_true(json_is_true(json_object_get(cmp, "equal")));
	assert_int_equal(json_integer_value(json_object_get(cmp, "rows")), nframes);
	assert_true(json_is_true(json_object_get(j, "recipe_agrees")));
	json_decref(j);

	/* one value off in the CSV: exit 1 */
	frames[1234 * nch + 5] = nextafter(frames[1234 * nch + 5], 100);
	write_csv(csv, frames, nframes, nch, info.sample_rate_hz);
	const char *a2[] = { script, "--csv", csv, path, NULL };
	expect_python(a2, out, err, 1);

	/* cut short: the same frames as the C reader, flagged */
	size_t len;
	uint8_t *b = slurp(path, &len);
	size_t offs[64];
	size_t nb = block_offsets(b, len, offs, 64);
	assert_true(nb >= 4);
	const char *cut = new_path("py-cut.wbt");
	spit(cut, b, offs[3] + 100);
	wb_trace *t = wb_trace_open(cut, 0, NULL);
	assert_non_null(t);
	const char *a3[] = { script, "--check-recipe", doc, cut, NULL };
	expect_python(a3, out, err, 0);
	j = json_load_file(out, 0, &je);
	assert_non_null(j);
	assert_int_equal(json_integer_value(json_object_get(j, "frames")), wb_trace_frames(t));
	assert_true(json_is_true(json_object_get(j, "truncated")));
	assert_string_equal(json_string_value(json_object_get(j, "tail")), "partial");
	assert_int_equal(json_integer_value(json_object_get(j, "blocks")), 3);
	assert_true(json_is_true(json_object_get(j, "recipe_agrees")));
	json_decref(j);
	wb_trace_free(t);

	/* damaged: exit 2, the C reader's words */
	b[offs[2] + 40] ^= 4;
	const char *bad = new_path("py-bad.wbt");
	spit(bad, b, len);
	const char *a4[] = { script, bad, NULL };
	expect_python(a4, out, err, 2);
	wb_error e;
	assert_null(wb_trace_open(bad, 0, &e));
	char *etext = read_text(err);
	if (!strstr(etext, e.message) || !strstr(etext, "block 2 at byte"))
		fail_msg("read_trace.py said: %s", etext);
	free(etext);
	b[offs[2] + 40] ^= 4;

	/* newer version */
	uint32_t H = rd32(b + 16);
	wr32(b + 8, 3);
	wr32(b + H - 4, ref_crc(b, H - 4));
	spit(bad, b, len);
	expect_python(a4, out, err, 2);
	etext = read_text(err);
	if (!strstr(etext, "format version 3 is newer than this reader (1)"))
		fail_msg("read_trace.py said: %s", etext);
	free(etext);
	free(b);
	free(frames);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_crc_reference),
		cmocka_unit_test(test_layout),
		cmocka_unit_test(test_roundtrip_random),
		cmocka_unit_test(test_sync_policy),
		cmocka_unit_test(test_sync_default_once_a_second),
		cmocka_unit_test(test_truncation_every_byte),
		cmocka_unit_test(test_zero_tail),
		cmocka_unit_test(test_bitflip_blocks),
		cmocka_unit_test(test_header_damage),
		cmocka_unit_test(test_versions),
		cmocka_unit_test(test_block_order),
		cmocka_unit_test(test_crafted_blocks),
		cmocka_unit_test(test_append_after_close),
		cmocka_unit_test(test_excl),
		cmocka_unit_test(test_closed_file),
		cmocka_unit_test(test_free_unclosed),
		cmocka_unit_test(test_invalid_info),
		cmocka_unit_test(test_open_errors),
		cmocka_unit_test(test_write_error_sticks),
		cmocka_unit_test(test_python_reader),
	};

	tu_seed();
	return cmocka_run_group_tests(tests, setup, teardown);
}
