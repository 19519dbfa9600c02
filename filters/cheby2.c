/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * Chebyshev type II low-pass design in double precision.
 *
 * Steps, each as SciPy 1.10 defines it (the reference of golden/filters):
 *   cheb2ap     analog prototype, stop-band edge at 1 rad/s
 *   prewarp     wo = 4 tan(pi Wn / 2), Wn the edge over Nyquist (fs = 2)
 *   lp2lp_zpk   scale the prototype to wo
 *   bilinear    s -> z with fs = 2, zeros at infinity go to z = -1
 *   zpk2sos     'nearest' pairing, worst (nearest the unit circle) poles
 *               last, the gain in the first section
 * liquid-dsp designs in single precision only, which is not enough at low
 * normalised cut-offs; it serves as a cross-check in the tests.
 */
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "cheby2.h"

/* clang with glibc lacks CMPLX. */
#ifndef CMPLX
#define CMPLX(x, y) __builtin_complex((double)(x), (double)(y))
#endif

#define MAXN (WB_CHEBY2_MAX_ORDER + 1) /* one pole and zero padded for odd orders */

struct wb_cheby2 {
	unsigned order;
	double atten_db;
	double stopband_hz;
	double rate_hz;
	unsigned nsec;
	double sos[WB_CHEBY2_MAX_SECTIONS][6];
	double max_pole_radius;
};

static int invalid(enum wb_cheby2_param param, const char *why, enum wb_cheby2_param *ret_param,
                   const char **ret_why)
{
	if (ret_param)
		*ret_param = param;
	if (ret_why)
		*ret_why = why;
	return -EINVAL;
}

int wb_cheby2_check(unsigned order, double atten_db, double stopband_hz, double rate_hz,
                    enum wb_cheby2_param *ret_param, const char **ret_why)
{
	if (order < 1 || order > WB_CHEBY2_MAX_ORDER)
		return invalid(WB_CHEBY2_ORDER, "order must be 1..16", ret_param, ret_why);
	if (!isfinite(atten_db) || atten_db <= 0)
		return invalid(WB_CHEBY2_ATTEN,
		               "stop-band attenuation must be a finite number of dB above 0",
		               ret_param, ret_why);
	/* 10^(As/10) overflows a double above about 3000 dB. */
	if (atten_db > 1000)
		return invalid(WB_CHEBY2_ATTEN, "stop-band attenuation must be at most 1000 dB",
		               ret_param, ret_why);
	if (!isfinite(rate_hz) || rate_hz <= 0)
		return invalid(WB_CHEBY2_RATE, "sample rate must be a finite frequency above 0 Hz",
		               ret_param, ret_why);
	if (!isfinite(stopband_hz) || stopband_hz <= 0 || stopband_hz >= rate_hz / 2)
		return invalid(WB_CHEBY2_STOPBAND,
		               "stop-band edge must lie between 0 Hz and half the sample rate",
		               ret_param, ret_why);
	return 0;
}

const char *wb_cheby2_param_name(enum wb_cheby2_param param)
{
	switch (param) {
	case WB_CHEBY2_ORDER:
		return "order";
	case WB_CHEBY2_ATTEN:
		return "atten_db";
	case WB_CHEBY2_STOPBAND:
		return "stopband_hz";
	case WB_CHEBY2_RATE:
		return "rate_hz";
	}
	return NULL;
}

static bool is_real(double complex z)
{
	return cimag(z) == 0;
}

/* A list of roots that the pairing consumes one by one. */
struct roots {
	double complex v[MAXN];
	unsigned n;
};

static void roots_remove(struct roots *r, unsigned i)
{
	memmove(&r->v[i], &r->v[i + 1], (r->n - i - 1) * sizeof(r->v[0]));
	r->n--;
}

static unsigned roots_count_real(const struct roots *r)
{
	unsigned c = 0;
	for (unsigned i = 0; i < r->n; i++)
		c += is_real(r->v[i]);
	return c;
}

enum which { ANY, REAL, COMPLEX };

/*
 * Index of the root nearest to 'to' among those of the given kind, ties to
 * the first; -1 when there is none of that kind.
 */
static int roots_nearest(const struct roots *r, double complex to, enum which w)
{
	int best = -1;
	double bd = (double)INFINITY;
	for (unsigned i = 0; i < r->n; i++) {
		if ((w == REAL && !is_real(r->v[i])) || (w == COMPLEX && is_real(r->v[i])))
			continue;
		double d = cabs(r->v[i] - to);
		if (d < bd) {
			bd = d;
			best = (int)i;
		}
	}
	return best;
}

static int cmp_complex(const void *a, const void *b)
{
	double complex x = *(const double complex *)a, y = *(const double complex *)b;
	if (creal(x) != creal(y))
		return creal(x) < creal(y) ? -1 : 1;
	if (fabs(cimag(x)) != fabs(cimag(y)))
		return fabs(cimag(x)) < fabs(cimag(y)) ? -1 : 1;
	return 0;
}

/*
 * SciPy's _cplxreal: the complex roots once each (positive imaginary part,
 * averaged with their conjugate), sorted by real part, then the real roots
 * in ascending order, their imaginary part exactly zero.
 */
static int cplxreal(struct roots *r)
{
	const double tol = 100 * 2.220446049250313e-16;
	double complex pos[MAXN], neg[MAXN], re[MAXN];
	unsigned np = 0, nn = 0, nr = 0;

	qsort(r->v, r->n, sizeof(r->v[0]), cmp_complex);
	for (unsigned i = 0; i < r->n; i++) {
		double complex z = r->v[i];
		if (fabs(cimag(z)) <= tol * cabs(z))
			re[nr++] = creal(z);
		else if (cimag(z) > 0)
			pos[np++] = z;
		else
			neg[nn++] = z;
	}
	if (np != nn)
		return -EDOM;
	r->n = 0;
	for (unsigned i = 0; i < np; i++) {
		/* The conjugate of pos[i] is the nearest negative root. */
		unsigned best = 0;
		double bd = (double)INFINITY;
		for (unsigned j = 0; j < nn; j++) {
			double d = cabs(neg[j] - conj(pos[i]));
			if (d < bd) {
				bd = d;
				best = j;
			}
		}
		if (bd > tol * cabs(pos[i]) * 1e3)
			return -EDOM;
		r->v[r->n++] = (pos[i] + conj(neg[best])) / 2;
		neg[best] = NAN;
	}
	for (unsigned i = 0; i < nr; i++)
		r->v[r->n++] = CMPLX(creal(re[i]), 0.0);
	return 0;
}

/* b (or a) = g * (x - r1)(x - r2), real coefficients. */
static void poly2(double complex r1, double complex r2, double g, double out[3])
{
	out[0] = g;
	out[1] = g * creal(-r1 - r2);
	out[2] = g * creal(r1 * r2);
}

static int zpk2sos(struct roots *z, struct roots *p, double k, double sos[][6], unsigned nsec)
{
	double complex zs[WB_CHEBY2_MAX_SECTIONS][2], ps[WB_CHEBY2_MAX_SECTIONS][2];
	int r;

	r = cplxreal(z);
	if (r < 0)
		return r;
	r = cplxreal(p);
	if (r < 0)
		return r;

	for (unsigned si = 0; si < nsec; si++) {
		unsigned i1 = 0;
		for (unsigned i = 1; i < p->n; i++)
			if (fabs(1 - cabs(p->v[i])) < fabs(1 - cabs(p->v[i1])))
				i1 = i;
		double complex p1 = p->v[i1], p2, z1, z2;
		int zi;
		roots_remove(p, i1);

		if (is_real(p1) && roots_count_real(p) == 0) {
			/* The last real pole, paired with the nearest real zero. */
			zi = roots_nearest(z, p1, REAL);
			if (zi < 0)
				return -EDOM;
			z1 = z->v[zi];
			roots_remove(z, (unsigned)zi);
			p2 = 0;
			z2 = 0;
		} else if (p->n + 1 == z->n && !is_real(p1) && roots_count_real(p) == 1 &&
		           roots_count_real(z) == 1) {
			/* One real pole and zero left: this pole must take a complex zero. */
			zi = roots_nearest(z, p1, COMPLEX);
			if (zi < 0)
				return -EDOM;
			z1 = z->v[zi];
			roots_remove(z, (unsigned)zi);
			p2 = conj(p1);
			z2 = conj(z1);
		} else {
			if (is_real(p1)) {
				int j = -1;
				for (unsigned i = 0; i < p->n; i++)
					if (is_real(p->v[i]) &&
					    (j < 0 ||
					     fabs(cabs(p->v[i]) - 1) < fabs(cabs(p->v[j]) - 1)))
						j = (int)i;
				if (j < 0)
					return -EDOM;
				p2 = p->v[j];
				roots_remove(p, (unsigned)j);
			} else
				p2 = conj(p1);
			zi = roots_nearest(z, p1, ANY);
			if (zi < 0)
				return -EDOM; /* 'nearest' pairing never runs out of zeros */
			z1 = z->v[zi];
			roots_remove(z, (unsigned)zi);
			if (!is_real(z1))
				z2 = conj(z1);
			else {
				zi = roots_nearest(z, p1, REAL);
				if (zi < 0)
					return -EDOM;
				z2 = z->v[zi];
				roots_remove(z, (unsigned)zi);
			}
		}
		/* Worst poles go last. */
		ps[nsec - 1 - si][0] = p1;
		ps[nsec - 1 - si][1] = p2;
		zs[nsec - 1 - si][0] = z1;
		zs[nsec - 1 - si][1] = z2;
	}
	if (p->n != 0 || z->n != 0)
		return -EDOM;

	for (unsigned si = 0; si < nsec; si++) {
		poly2(zs[si][0], zs[si][1], si == 0 ? k : 1.0, &sos[si][0]);
		poly2(ps[si][0], ps[si][1], 1.0, &sos[si][3]);
	}
	return 0;
}

wb_cheby2 *wb_cheby2_new(unsigned order, double atten_db, double stopband_hz, double rate_hz)
{
	struct roots z = { .n = 0 }, p = { .n = 0 };
	wb_cheby2 *f;
	unsigned n = order;

	if (wb_cheby2_check(order, atten_db, stopband_hz, rate_hz, NULL, NULL) < 0) {
		errno = EINVAL;
		return NULL;
	}

	/* cheb2ap: zeros on the imaginary axis, poles of the inverse Chebyshev I. */
	double de = 1 / sqrt(pow(10, 0.1 * atten_db) - 1);
	double mu = asinh(1 / de) / n;
	for (int m = -(int)n + 1; m < (int)n; m += 2) {
		if (m == 0)
			continue; /* odd order: that zero lies at infinity */
		z.v[z.n++] = CMPLX(0.0, 1 / sin(m * M_PI / (2.0 * n)));
	}
	for (int m = -(int)n + 1; m < (int)n; m += 2) {
		double complex q = -cexp(CMPLX(0.0, M_PI * m / (2.0 * n)));
		q = CMPLX(sinh(mu) * creal(q), cosh(mu) * cimag(q));
		p.v[p.n++] = 1 / q;
	}
	double complex kn = 1, kd = 1;
	for (unsigned i = 0; i < p.n; i++)
		kn *= -p.v[i];
	for (unsigned i = 0; i < z.n; i++)
		kd *= -z.v[i];
	double k = creal(kn / kd);

	/* Prewarp, scale to the edge, bilinear transform with fs = 2. */
	double wn = 2 * stopband_hz / rate_hz;
	double wo = 4 * tan(M_PI * wn / 2);
	unsigned degree = p.n - z.n;
	double complex gn = 1, gd = 1;
	for (unsigned i = 0; i < z.n; i++) {
		double complex s = z.v[i] * wo;
		gn *= 4 - s;
		z.v[i] = (4 + s) / (4 - s);
	}
	for (unsigned i = 0; i < p.n; i++) {
		double complex s = p.v[i] * wo;
		gd *= 4 - s;
		p.v[i] = (4 + s) / (4 - s);
	}
	k *= pow(wo, degree);
	k *= creal(gn / gd);
	for (unsigned i = 0; i < degree; i++)
		z.v[z.n++] = -1;

	f = calloc(1, sizeof(*f));
	if (!f)
		return NULL;
	f->order = order;
	f->atten_db = atten_db;
	f->stopband_hz = stopband_hz;
	f->rate_hz = rate_hz;
	f->nsec = (order + 1) / 2;
	for (unsigned i = 0; i < p.n; i++)
		f->max_pole_radius = fmax(f->max_pole_radius, cabs(p.v[i]));

	/* 'nearest' pairing wants an even count: pad with a pole and zero at 0. */
	if (p.n % 2) {
		p.v[p.n++] = 0;
		z.v[z.n++] = 0;
	}
	if (zpk2sos(&z, &p, k, f->sos, f->nsec) < 0 || f->max_pole_radius >= 1) {
		free(f);
		errno = EDOM;
		return NULL;
	}
	return f;
}

wb_cheby2 *wb_cheby2_free(wb_cheby2 *f)
{
	free(f);
	return NULL;
}

unsigned wb_cheby2_order(const wb_cheby2 *f)
{
	return f->order;
}

double wb_cheby2_atten_db(const wb_cheby2 *f)
{
	return f->atten_db;
}

double wb_cheby2_stopband_hz(const wb_cheby2 *f)
{
	return f->stopband_hz;
}

double wb_cheby2_rate_hz(const wb_cheby2 *f)
{
	return f->rate_hz;
}

unsigned wb_cheby2_sections(const wb_cheby2 *f)
{
	return f->nsec;
}

const double *wb_cheby2_sos(const wb_cheby2 *f)
{
	return &f->sos[0][0];
}

double wb_sos_response_db(const double *sos, unsigned nsec, double freq_hz, double rate_hz)
{
	double w = 2 * M_PI * freq_hz / rate_hz;
	double complex e1 = cexp(CMPLX(0.0, -w)), e2 = e1 * e1;
	double complex h = 1;
	for (unsigned s = 0; s < nsec; s++) {
		const double *c = &sos[6 * s];
		h *= (c[0] + c[1] * e1 + c[2] * e2) / (c[3] + c[4] * e1 + c[5] * e2);
	}
	return 20 * log10(cabs(h));
}

double wb_cheby2_response_db(const wb_cheby2 *f, double freq_hz)
{
	return wb_sos_response_db(&f->sos[0][0], f->nsec, freq_hz, f->rate_hz);
}

size_t wb_cheby2_settle_samples(const wb_cheby2 *f, double rel)
{
	/*
	 * The slowest pole decays as r^n; repeated-radius poles and the
	 * coupling of sections add a polynomial factor that a margin of the
	 * order's worth of time constants covers.
	 */
	double r = f->max_pole_radius;
	if (r <= 0)
		return f->order;
	/* A pole on (or, rounded, beyond) the unit circle never settles. */
	if (!(r < 1))
		return SIZE_MAX;
	double n = log(rel) / log(r);
	double tau = -1 / log(r);
	double len = ceil(n + f->order * tau) + f->order;
	return len < 0x1p62 ? (size_t)len : SIZE_MAX;
}
