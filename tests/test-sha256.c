/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lib/sha256: the example vectors of FIPS 180-4 (NIST's "abc", the 448-
 * and 896-bit messages, one million 'a'), the empty message, lengths around
 * the padding boundaries, incremental updates at random split points
 * against one-shot, the hex helpers and the file helper across its chunk
 * size.
 *
 * Random messages come from a seeded generator: WB_SEED=<n> repeats a run.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "sha256.h"
#include "testutil.h"

static void assert_digest_hex(const uint8_t d[WB_SHA256_DIGEST_SIZE], const char *expected)
{
	char hex[WB_SHA256_HEX_SIZE];

	wb_sha256_to_hex(d, hex);
	assert_string_equal(hex, expected);
}

static void check_oneshot(const void *msg, size_t len, const char *expected)
{
	uint8_t d[WB_SHA256_DIGEST_SIZE];

	wb_sha256_digest(msg, len, d);
	assert_digest_hex(d, expected);
}

/* FIPS 180-4 / NIST CSRC examples (SHA256.pdf, "abc" and the two-block
 * message) and the long-message vector of FIPS 180-2 appendix B.3. */
static void test_fips_vectors(void **state)
{
	(void)state;
	check_oneshot("abc", 3, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
	const char *m448 = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
	assert_int_equal(strlen(m448) * 8, 448);
	check_oneshot(m448, strlen(m448),
	              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
	const char *m896 = "abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmn"
			   "hijklmnoijklmnopjklmnopqklmnopqrlmnopqrsmnopqrstnopqrstu";
	assert_int_equal(strlen(m896) * 8, 896);
	check_oneshot(m896, strlen(m896),
	              "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
}

static void test_empty(void **state)
{
	(void)state;
	const char *e = "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855";
	uint8_t d[WB_SHA256_DIGEST_SIZE];

	check_oneshot(NULL, 0, e);
	check_oneshot("", 0, e);

	wb_sha256 *h = wb_sha256_new();
	assert_non_null(h);
	wb_sha256_final(h, d);
	assert_digest_hex(d, e);
	wb_sha256_update(h, NULL, 0);
	wb_sha256_update(h, "", 0);
	wb_sha256_final(h, d);
	assert_digest_hex(d, e);
	assert_null(wb_sha256_free(h));
	assert_null(wb_sha256_free(NULL));
}

static void test_million_a(void **state)
{
	(void)state;
	const char *expected = "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0";
	size_t n = 1000000;
	char *a = malloc(n);
	uint8_t d[WB_SHA256_DIGEST_SIZE];

	assert_non_null(a);
	memset(a, 'a', n);
	check_oneshot(a, n, expected);

	/* The same in pieces of 1000, 1 and 7 bytes. */
	wb_sha256 *h = wb_sha256_new();
	assert_non_null(h);
	for (size_t i = 0; i < n / 1000; i++)
		wb_sha256_update(h, a, 1000);
	wb_sha256_final(h, d);
	assert_digest_hex(d, expected);
	for (size_t i = 0; i < n; i++)
		wb_sha256_update(h, "a", 1);
	wb_sha256_final(h, d);
	assert_digest_hex(d, expected);
	for (size_t i = 0; i < n; i += 7)
		wb_sha256_update(h, a, n - i < 7 ? n - i : 7);
	wb_sha256_final(h, d);
	assert_digest_hex(d, expected);
	wb_sha256_free(h);
	free(a);
}

/* Around the padding boundaries: 55 bytes still fit the length in the
 * last block, 56 do not; 64 is one whole block. References: sha256sum. */
static void test_padding_boundaries(void **state)
{
	(void)state;
	static const struct {
		size_t n;
		const char *hex;
	} v[] = {
		{ 55, "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318" },
		{ 56, "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a" },
		{ 63, "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34" },
		{ 64, "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb" },
		{ 65, "635361c48bb9eab14198e76ea8ab7f1a41685d6ad62aa9146d301d4f17eb0ae0" },
		{ 119, "31eba51c313a5c08226adf18d4a359cfdfd8d2e816b13f4af952f7ea6584dcfb" },
		{ 120, "2f3d335432c70b580af0e8e1b3674a7c020d683aa5f73aaaedfdc55af904c21c" },
		{ 127, "c57e9278af78fa3cab38667bef4ce29d783787a2f731d4e12200270f0c32320a" },
		{ 128, "6836cf13bac400e9105071cd6af47084dfacad4e5e302c94bfed24e013afb73e" },
	};
	char a[128];

	memset(a, 'a', sizeof(a));
	for (size_t i = 0; i < sizeof(v) / sizeof(v[0]); i++)
		check_oneshot(a, v[i].n, v[i].hex);
}

static uint8_t *random_bytes(size_t n)
{
	uint8_t *p = malloc(n ? n : 1);

	assert_non_null(p);
	for (size_t i = 0; i < n; i++)
		p[i] = (uint8_t)tu_next();
	return p;
}

/* Any split of a message into updates (empty ones too) gives the one-shot
 * digest; final() leaves the context ready for the next message. */
static void test_random_splits(void **state)
{
	(void)state;
	wb_sha256 *h = wb_sha256_new();

	assert_non_null(h);
	for (unsigned trial = 0; trial < 400; trial++) {
		size_t n = trial < 300 ? tu_int(0, 300) : tu_int(0, 20000);
		uint8_t *msg = random_bytes(n);
		uint8_t want[WB_SHA256_DIGEST_SIZE], got[WB_SHA256_DIGEST_SIZE];

		wb_sha256_digest(msg, n, want);
		size_t pos = 0;
		while (pos < n) {
			size_t max = tu_int(0, 3) == 0 ? 3 : 200;
			size_t take = tu_int(0, (unsigned)max);
			if (take > n - pos)
				take = n - pos;
			wb_sha256_update(h, msg + pos, take);
			pos += take;
		}
		wb_sha256_final(h, got);
		if (memcmp(want, got, sizeof(want)) != 0)
			fail_msg("length %zu, trial %u: incremental differs from one-shot", n,
			         trial);

		/* reset() forgets a half-fed message */
		wb_sha256_update(h, msg, n / 2);
		wb_sha256_update(h, "x", 1);
		wb_sha256_reset(h);
		wb_sha256_update(h, msg, n);
		wb_sha256_final(h, got);
		assert_memory_equal(want, got, sizeof(want));
		free(msg);
	}
	wb_sha256_free(h);
}

/* The SHA-extension code and the portable code agree (on a processor
 * without the extensions both runs take the portable path), on the
 * vectors and on random messages of every length around whole blocks. */
static void test_implementations_agree(void **state)
{
	static uint8_t msg[20000];
	uint8_t a[WB_SHA256_DIGEST_SIZE], b[WB_SHA256_DIGEST_SIZE];

	(void)state;
	wb_sha256_force_portable(true);
	test_fips_vectors(NULL);
	test_million_a(NULL);
	wb_sha256_force_portable(false);
	for (int trial = 0; trial < 400; trial++) {
		size_t n = trial < 200 ? (size_t)trial : tu_int(0, sizeof(msg));
		for (size_t i = 0; i < n; i++)
			msg[i] = (uint8_t)tu_next();
		wb_sha256_force_portable(true);
		wb_sha256_digest(msg, n, a);
		wb_sha256_force_portable(false);
		wb_sha256_digest(msg, n, b);
		assert_memory_equal(a, b, sizeof(a));
	}
}

static void test_hex(void **state)
{
	(void)state;
	uint8_t d[WB_SHA256_DIGEST_SIZE], back[WB_SHA256_DIGEST_SIZE];
	char hex[WB_SHA256_HEX_SIZE];
	const char *abc = "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
	const char *abc_upper = "BA7816BF8F01CFEA414140DE5DAE2223B00361A396177A9CB410FF61F20015AD";

	wb_sha256_digest("abc", 3, d);
	wb_sha256_to_hex(d, hex);
	assert_int_equal(strlen(hex), 64);
	assert_string_equal(hex, abc);

	assert_int_equal(wb_sha256_from_hex(abc, 64, back), 0);
	assert_memory_equal(d, back, sizeof(d));
	memset(back, 0, sizeof(back));
	assert_int_equal(wb_sha256_from_hex(abc_upper, 64, back), 0);
	assert_memory_equal(d, back, sizeof(d));

	/* Wrong length, a non-digit anywhere: refused, output untouched. */
	uint8_t keep[WB_SHA256_DIGEST_SIZE];
	memset(back, 0x5a, sizeof(back));
	memcpy(keep, back, sizeof(back));
	assert_int_equal(wb_sha256_from_hex(abc, 63, back), -EINVAL);
	assert_int_equal(wb_sha256_from_hex(abc, 0, back), -EINVAL);
	assert_int_equal(wb_sha256_from_hex(NULL, 64, back), -EINVAL);
	for (size_t i = 0; i < 64; i++) {
		char bad[65];
		memcpy(bad, abc, 65);
		bad[i] = (i % 3 == 0) ? 'g' : (i % 3 == 1) ? ' ' : '\0';
		assert_int_equal(wb_sha256_from_hex(bad, 64, back), -EINVAL);
	}
	assert_memory_equal(back, keep, sizeof(back));

	/* Random digests round-trip. */
	for (unsigned i = 0; i < 100; i++) {
		for (unsigned k = 0; k < sizeof(d); k++)
			d[k] = (uint8_t)tu_next();
		wb_sha256_to_hex(d, hex);
		assert_int_equal(wb_sha256_from_hex(hex, 64, back), 0);
		assert_memory_equal(d, back, sizeof(d));
	}
}

static void write_file(const char *path, const uint8_t *p, size_t n)
{
	int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);

	assert_true(fd >= 0);
	while (n > 0) {
		ssize_t w = write(fd, p, n);
		assert_true(w > 0);
		p += w;
		n -= (size_t)w;
	}
	assert_int_equal(close(fd), 0);
}

static void test_file(void **state)
{
	(void)state;
	char dir[] = "/tmp/wb-test-sha256-XXXXXX";
	char path[64];
	/* around the 64 KiB chunk of the file helper */
	static const size_t sizes[] = { 0, 1, 63, 64, 65535, 65536, 65537, 3 * 65536 + 17 };

	assert_non_null(mkdtemp(dir));
	snprintf(path, sizeof(path), "%s/data", dir);

	for (size_t i = 0; i < sizeof(sizes) / sizeof(sizes[0]); i++) {
		uint8_t *msg = random_bytes(sizes[i]);
		uint8_t want[WB_SHA256_DIGEST_SIZE], got[WB_SHA256_DIGEST_SIZE];

		wb_sha256_digest(msg, sizes[i], want);
		write_file(path, msg, sizes[i]);
		assert_int_equal(wb_sha256_file(path, got), 0);
		assert_memory_equal(want, got, sizeof(want));

		/* fd: from the current position on */
		if (sizes[i] > 10) {
			int fd = open(path, O_RDONLY | O_CLOEXEC);
			assert_true(fd >= 0);
			assert_int_equal(lseek(fd, 10, SEEK_SET), 10);
			assert_int_equal(wb_sha256_fd(fd, got), 0);
			close(fd);
			wb_sha256_digest(msg + 10, sizes[i] - 10, want);
			assert_memory_equal(want, got, sizeof(want));
		}
		free(msg);
	}

	uint8_t keep[WB_SHA256_DIGEST_SIZE], got[WB_SHA256_DIGEST_SIZE];
	memset(got, 0xa5, sizeof(got));
	memcpy(keep, got, sizeof(got));
	assert_int_equal(wb_sha256_file("/nonexistent/wb-sha256", got), -ENOENT);
	assert_int_equal(wb_sha256_file(dir, got), -EISDIR);
	assert_int_equal(wb_sha256_file(NULL, got), -EINVAL);
	assert_int_equal(wb_sha256_fd(-1, got), -EBADF);
	assert_memory_equal(got, keep, sizeof(got));

	assert_int_equal(unlink(path), 0);
	assert_int_equal(rmdir(dir), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_fips_vectors),  cmocka_unit_test(test_empty),
		cmocka_unit_test(test_million_a),     cmocka_unit_test(test_padding_boundaries),
		cmocka_unit_test(test_random_splits), cmocka_unit_test(test_implementations_agree),
		cmocka_unit_test(test_hex),           cmocka_unit_test(test_file),
	};

	tu_seed();
	return cmocka_run_group_tests(tests, NULL, NULL);
}
