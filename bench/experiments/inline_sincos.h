/*
 * inline_sincos.h: the experiment behind the "trig" suggestion in bench/README.md.
 *
 * An inline sin/cos for the generated C: Cody-Waite reduction by pi/2 in three parts
 * (fdlibm's pio2_1/2/3), then the Cephes minimax polynomials for |r| <= pi/4, both computed
 * at once and selected by quadrant without branches. Against glibc on 1e7 random x in
 * [-100, 100] the max abs error was 2.2e-16 (1 ulp at 1); planar7's outputs changed by at most
 * 6e-15 relative.
 *
 * How it was measured: prepend this file (after <math.h>) to a copy of the generated
 * planar7.c, so `sin(`/`cos(` expand to the inline versions (GCC then shares the reduction
 * and polynomials of sin(q[i]) and cos(q[i])), link with bench/generated_bench.c, -O2:
 *
 *   ns/call, n = 7     libm   inline
 *   mass_matrix         190     136
 *   coriolis            170     117
 *   gravity             151      95
 *   inverse_dynamics    200     132
 *   forward_dynamics    334     271
 *   rk4_step           1490    1262
 *
 * Caveats before a generator adopts it: the magic-number rounding (x + 1.5*2^52) - 1.5*2^52
 * needs round-to-nearest and is folded away by -ffast-math / -fassociative-math (a
 * (long)(x * 2/pi + copysign(0.5, x)) conversion avoids that); the 3-part reduction is only
 * accurate while k * pio2_1 is exact (|x| below about 1e6 here), so fall back to libm above
 * some bound such as |x| > 1e5 (a predictable branch); float precision needs its own
 * coefficients. Not used by the benchmark itself.
 */
#ifndef BENCH_INLINE_SINCOS_H
#define BENCH_INLINE_SINCOS_H

#include <math.h>

static inline void bench_sincos(double x, double *s, double *c)
{
    const double k = (x * 0.63661977236758134308 + 6755399441055744.0) - 6755399441055744.0;
    const double r = ((x - k * 1.57079632673412561417e+00) - k * 6.07710050630396597660e-11)
                     - k * 2.02226624871116645580e-21;
    const double z = r * r;
    const double sp = r + r * z * (-1.66666666666666307295E-1 + z * (8.33333333332211858878E-3
                      + z * (-1.98412698295895385996E-4 + z * (2.75573136213857245213E-6
                      + z * (-2.50507477628578072866E-8 + z * 1.58962301576546568060E-10)))));
    const double cp = 1.0 - 0.5 * z + z * z * (4.16666666666665929218E-2
                      + z * (-1.38888888888730564116E-3 + z * (2.48015872888517045348E-5
                      + z * (-2.75573141792967388112E-7 + z * (2.08757008419747316778E-9
                      + z * -1.13585365213876817300E-11)))));
    const long q = (long)k & 3;
    const double ss = (q & 1) ? cp : sp, cc = (q & 1) ? sp : cp;
    *s = (q & 2) ? -ss : ss;
    *c = ((q + 1) & 2) ? -cc : cc;
}

static inline double bench_sin(double x) { double s, c; bench_sincos(x, &s, &c); return s; }
static inline double bench_cos(double x) { double s, c; bench_sincos(x, &s, &c); return c; }

#ifdef BENCH_REPLACE_LIBM_TRIG
#define sin(x) bench_sin(x)
#define cos(x) bench_cos(x)
#endif

#endif /* BENCH_INLINE_SINCOS_H */
