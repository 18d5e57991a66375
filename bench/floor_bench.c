/*
 * floor_bench.c: the two halves of the floor estimate of one generated function (the mass
 * matrix), each timed like the real thing (bench_common.h): <prefix>_trig, its sin/cos
 * pairs alone (same kernel), and <prefix>_arith, its arithmetic alone (same statements,
 * sin/cos read from a pool computed beforehand). Compiled with
 *   -DFLOOR_PREFIX=floor7 -DFLOOR_NDOF=7 -DFLOOR_ANGLES=6
 * and linked with the floor source bench/run_bench.py renders from bench/floor.c.j2.
 */
#include "bench_common.h"

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define G(name) CAT(FLOOR_PREFIX, CAT(_, name))
#define N FLOOR_NDOF
#define M (FLOOR_ANGLES > 0 ? FLOOR_ANGLES : 1)

void G(trig)(const double q[N], double s[M], double c[M]);
void G(arith)(const double s[M], const double c[M], double H[N * N]);

static bench_states S;
static double SIN[BENCH_POOL * M], COS[BENCH_POOL * M];

static void body_trig(void *ctx, long count)
{
    double s[M], c[M], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        G(trig)(S.q + (k & BENCH_MASK) * N, s, c);
        acc += s[M - 1] + c[M - 1];
    }
    bench_sink = acc;
}

static void body_arith(void *ctx, long count)
{
    double H[N * N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        const long p = (k & BENCH_MASK) * M;
        G(arith)(SIN + p, COS + p, H);
        acc += H[N - 1];
    }
    bench_sink = acc;
}

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    int k;
    S = bench_make_states(N);
    for (k = 0; k < BENCH_POOL; ++k) G(trig)(S.q + k * N, SIN + k * M, COS + k * M);
    BENCH_TIME(o, "floor", N, "mass_matrix_trig", body_trig, NULL);
    BENCH_TIME(o, "floor", N, "mass_matrix_arith", body_arith, NULL);
    bench_free_states(&S);
    return 0;
}
