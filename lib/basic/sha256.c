/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * SHA-256 from FIPS 180-4: section 4.1.2 (functions), 4.2.2 (constants),
 * 5.1.1 (padding), 5.3.3 (initial hash value), 6.2.2 (computation).
 */
#include "sha256.h"

#include <errno.h>
#include <stdbool.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define BLOCK_SIZE 64
#define FILE_CHUNK (64 * 1024)

struct wb_sha256 {
	uint32_t h[8];
	uint64_t length_bytes;     /* message length so far */
	uint8_t block[BLOCK_SIZE]; /* the incomplete block */
	size_t fill;               /* bytes in block, < BLOCK_SIZE */
};

/* 4.2.2: the first 32 bits of the fractional parts of the cube roots of
 * the first 64 primes. */
static const uint32_t K[64] = {
	0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
	0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
	0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
	0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
	0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
	0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
	0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
	0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
	0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
	0xc67178f2,
};

/* 5.3.3: the first 32 bits of the fractional parts of the square roots of
 * the first 8 primes. */
static const uint32_t H0[8] = {
	0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
	0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19,
};

static uint32_t rotr(uint32_t x, unsigned n)
{
	return (x >> n) | (x << (32 - n));
}

/* 4.1.2, equations 4.2 to 4.7 */
static uint32_t ch(uint32_t x, uint32_t y, uint32_t z)
{
	return (x & y) ^ (~x & z);
}

static uint32_t maj(uint32_t x, uint32_t y, uint32_t z)
{
	return (x & y) ^ (x & z) ^ (y & z);
}

static uint32_t big_sigma0(uint32_t x)
{
	return rotr(x, 2) ^ rotr(x, 13) ^ rotr(x, 22);
}

static uint32_t big_sigma1(uint32_t x)
{
	return rotr(x, 6) ^ rotr(x, 11) ^ rotr(x, 25);
}

static uint32_t small_sigma0(uint32_t x)
{
	return rotr(x, 7) ^ rotr(x, 18) ^ (x >> 3);
}

static uint32_t small_sigma1(uint32_t x)
{
	return rotr(x, 17) ^ rotr(x, 19) ^ (x >> 10);
}

/* 6.2.2: one 512-bit message block M, words read big-endian (3.1). */
static void compress(uint32_t h[8], const uint8_t m[BLOCK_SIZE])
{
	uint32_t w[64];

	for (unsigned t = 0; t < 16; t++)
		w[t] = (uint32_t)m[4 * t] << 24 | (uint32_t)m[4 * t + 1] << 16 |
		       (uint32_t)m[4 * t + 2] << 8 | (uint32_t)m[4 * t + 3];
	for (unsigned t = 16; t < 64; t++)
		w[t] = small_sigma1(w[t - 2]) + w[t - 7] + small_sigma0(w[t - 15]) + w[t - 16];

	uint32_t a = h[0], b = h[1], c = h[2], d = h[3];
	uint32_t e = h[4], f = h[5], g = h[6], hh = h[7];

	for (unsigned t = 0; t < 64; t++) {
		uint32_t t1 = hh + big_sigma1(e) + ch(e, f, g) + K[t] + w[t];
		uint32_t t2 = big_sigma0(a) + maj(a, b, c);
		hh = g;
		g = f;
		f = e;
		e = d + t1;
		d = c;
		c = b;
		b = a;
		a = t1 + t2;
	}

	h[0] += a;
	h[1] += b;
	h[2] += c;
	h[3] += d;
	h[4] += e;
	h[5] += f;
	h[6] += g;
	h[7] += hh;
}

#if defined(__x86_64__) && defined(__GNUC__)
#include <cpuid.h>
#include <immintrin.h>

/*
 * The same compression with the SHA extensions (Intel SHA-NI, also on AMD
 * Zen): sha256rnds2 does two rounds on the state held as ABEF and CDGH,
 * sha256msg1/msg2 extend the message schedule four words at a time:
 * W_j = msg2(msg1(W_j-4, W_j-3) + (W_j-2, W_j-1 shifted by a word), W_j-1).
 */
static void compress_ni(uint32_t h[8], const uint8_t *p, size_t blocks)
	__attribute__((target("sha,sse4.1,ssse3")));

static void compress_ni(uint32_t h[8], const uint8_t *p, size_t blocks)
{
	const __m128i swap = _mm_set_epi64x(0x0c0d0e0f08090a0bLL, 0x0405060700010203LL);
	__m128i t = _mm_loadu_si128((const __m128i *)&h[0]);  /* a b c d */
	__m128i s1 = _mm_loadu_si128((const __m128i *)&h[4]); /* e f g h */
	__m128i s0, w[4];

	t = _mm_shuffle_epi32(t, 0xB1);    /* b a d c */
	s1 = _mm_shuffle_epi32(s1, 0x1B);  /* h g f e */
	s0 = _mm_alignr_epi8(t, s1, 8);    /* f e b a: ABEF */
	s1 = _mm_blend_epi16(s1, t, 0xF0); /* h g d c: CDGH */

	for (; blocks--; p += BLOCK_SIZE) {
		__m128i abef = s0, cdgh = s1;
		for (unsigned j = 0; j < 16; j++) {
			__m128i *cur = &w[j % 4], m;
			if (j < 4)
				*cur = _mm_shuffle_epi8(_mm_loadu_si128(
								(const __m128i *)(p + 16 * j)),
				                        swap);
			else {
				__m128i x = _mm_sha256msg1_epu32(w[j % 4], w[(j + 1) % 4]);
				x = _mm_add_epi32(x, _mm_alignr_epi8(w[(j + 3) % 4], w[(j + 2) % 4],
				                                     4));
				*cur = _mm_sha256msg2_epu32(x, w[(j + 3) % 4]);
			}
			m = _mm_add_epi32(*cur, _mm_loadu_si128((const __m128i *)&K[4 * j]));
			s1 = _mm_sha256rnds2_epu32(s1, s0, m);
			s0 = _mm_sha256rnds2_epu32(s0, s1, _mm_shuffle_epi32(m, 0x0E));
		}
		s0 = _mm_add_epi32(s0, abef);
		s1 = _mm_add_epi32(s1, cdgh);
	}

	t = _mm_shuffle_epi32(s0, 0x1B);   /* a b e f */
	s1 = _mm_shuffle_epi32(s1, 0xB1);  /* g h c d */
	s0 = _mm_blend_epi16(t, s1, 0xF0); /* a b c d */
	s1 = _mm_alignr_epi8(s1, t, 8);    /* e f g h */
	_mm_storeu_si128((__m128i *)&h[0], s0);
	_mm_storeu_si128((__m128i *)&h[4], s1);
}

static bool have_sha_ni(void)
{
	unsigned a, b, c, d;
	/* CPUID leaf 7: EBX bit 29 SHA; leaf 1: ECX bits 9 SSSE3, 19 SSE4.1 */
	if (!__get_cpuid_count(7, 0, &a, &b, &c, &d) || !(b & (1u << 29)))
		return false;
	return __get_cpuid(1, &a, &b, &c, &d) && (c & (1u << 9)) && (c & (1u << 19));
}
#endif

static int use_portable = -1; /* -1: not decided yet */

void wb_sha256_force_portable(bool portable)
{
	use_portable = portable ? 1 : -1;
}

/* n whole blocks at p. */
static void compress_blocks(uint32_t h[8], const uint8_t *p, size_t n)
{
#if defined(__x86_64__) && defined(__GNUC__)
	/* A race here only decides the same thing twice. */
	if (use_portable < 0)
		use_portable = !have_sha_ni();
	if (!use_portable) {
		compress_ni(h, p, n);
		return;
	}
#endif
	for (; n--; p += BLOCK_SIZE)
		compress(h, p);
}

void wb_sha256_reset(wb_sha256 *h)
{
	memcpy(h->h, H0, sizeof(h->h));
	h->length_bytes = 0;
	h->fill = 0;
}

wb_sha256 *wb_sha256_new(void)
{
	wb_sha256 *h = malloc(sizeof(*h));

	if (!h) {
		errno = ENOMEM;
		return NULL;
	}
	wb_sha256_reset(h);
	return h;
}

wb_sha256 *wb_sha256_free(wb_sha256 *h)
{
	free(h);
	return NULL;
}

void wb_sha256_update(wb_sha256 *h, const void *data, size_t len)
{
	const uint8_t *p = data;

	if (len == 0)
		return;
	h->length_bytes += len;

	if (h->fill > 0) {
		size_t take = BLOCK_SIZE - h->fill;
		if (take > len)
			take = len;
		memcpy(h->block + h->fill, p, take);
		h->fill += take;
		p += take;
		len -= take;
		if (h->fill < BLOCK_SIZE)
			return;
		compress_blocks(h->h, h->block, 1);
		h->fill = 0;
	}
	compress_blocks(h->h, p, len / BLOCK_SIZE);
	p += len / BLOCK_SIZE * BLOCK_SIZE;
	len %= BLOCK_SIZE;
	if (len > 0) {
		memcpy(h->block, p, len);
		h->fill = len;
	}
}

void wb_sha256_final(wb_sha256 *h, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE])
{
	/* 5.1.1: a 1 bit, zeros up to 448 mod 512 bits, the length in bits
	 * as a 64-bit big-endian integer. */
	uint64_t bits = h->length_bytes * 8;

	h->block[h->fill++] = 0x80;
	if (h->fill > BLOCK_SIZE - 8) {
		memset(h->block + h->fill, 0, BLOCK_SIZE - h->fill);
		compress_blocks(h->h, h->block, 1);
		h->fill = 0;
	}
	memset(h->block + h->fill, 0, BLOCK_SIZE - 8 - h->fill);
	for (unsigned i = 0; i < 8; i++)
		h->block[BLOCK_SIZE - 1 - i] = (uint8_t)(bits >> (8 * i));
	compress_blocks(h->h, h->block, 1);

	for (unsigned i = 0; i < 8; i++) {
		ret_digest[4 * i] = (uint8_t)(h->h[i] >> 24);
		ret_digest[4 * i + 1] = (uint8_t)(h->h[i] >> 16);
		ret_digest[4 * i + 2] = (uint8_t)(h->h[i] >> 8);
		ret_digest[4 * i + 3] = (uint8_t)h->h[i];
	}
	wb_sha256_reset(h);
}

void wb_sha256_digest(const void *data, size_t len, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE])
{
	wb_sha256 h;

	wb_sha256_reset(&h);
	wb_sha256_update(&h, data, len);
	wb_sha256_final(&h, ret_digest);
}

int wb_sha256_fd(int fd, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE])
{
	wb_sha256 h;
	uint8_t *buf;
	int r = 0;

	buf = malloc(FILE_CHUNK);
	if (!buf)
		return -ENOMEM;
	wb_sha256_reset(&h);
	for (;;) {
		ssize_t n = read(fd, buf, FILE_CHUNK);
		if (n < 0) {
			if (errno == EINTR)
				continue;
			r = -errno;
			goto fail;
		}
		if (n == 0)
			break;
		wb_sha256_update(&h, buf, (size_t)n);
	}
	wb_sha256_final(&h, ret_digest);
fail:
	free(buf);
	return r;
}

int wb_sha256_file(const char *path, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE])
{
	int fd, r;

	if (!path)
		return -EINVAL;
	fd = open(path, O_RDONLY | O_CLOEXEC | O_NOCTTY);
	if (fd < 0)
		return -errno;
	r = wb_sha256_fd(fd, ret_digest);
	close(fd);
	return r;
}

void wb_sha256_to_hex(const uint8_t digest[WB_SHA256_DIGEST_SIZE], char ret_hex[WB_SHA256_HEX_SIZE])
{
	static const char digits[] = "0123456789abcdef";

	for (unsigned i = 0; i < WB_SHA256_DIGEST_SIZE; i++) {
		ret_hex[2 * i] = digits[digest[i] >> 4];
		ret_hex[2 * i + 1] = digits[digest[i] & 15];
	}
	ret_hex[2 * WB_SHA256_DIGEST_SIZE] = '\0';
}

static int hex_value(char c)
{
	if (c >= '0' && c <= '9')
		return c - '0';
	if (c >= 'a' && c <= 'f')
		return c - 'a' + 10;
	if (c >= 'A' && c <= 'F')
		return c - 'A' + 10;
	return -1;
}

int wb_sha256_from_hex(const char *hex, size_t len, uint8_t ret_digest[WB_SHA256_DIGEST_SIZE])
{
	uint8_t d[WB_SHA256_DIGEST_SIZE];

	if (!hex || len != 2 * WB_SHA256_DIGEST_SIZE)
		return -EINVAL;
	for (unsigned i = 0; i < WB_SHA256_DIGEST_SIZE; i++) {
		int hi = hex_value(hex[2 * i]), lo = hex_value(hex[2 * i + 1]);
		if (hi < 0 || lo < 0)
			return -EINVAL;
		d[i] = (uint8_t)(hi << 4 | lo);
	}
	memcpy(ret_digest, d, sizeof(d));
	return 0;
}
