/*
 * derivatives_generated_bench.c: times the generated derivatives of one model,
 * <prefix>_inverse_dynamics_derivatives, <prefix>_forward_dynamics_derivatives and
 * <prefix>_rk4_step_linearized (h = 1 ms, tau held), compiled like generated_bench.c:
 *
 *   -DBENCH_PREFIX=planar7 -DBENCH_HEADER='"planar7.h"' -DBENCH_NDOF=PLANAR7_NDOF
 *
 * (and -DBENCH_NQ=<PREFIX>_NQ for a model with quaternions in q, run with --quats, as
 * generated_bench.c). Usage: derivatives_generated_bench [--reps R] [--target-us T] [--fns A,B]
 * [--quats I,J]. Prints JSON lines (bench_common.h): the outputs on state 0 (for the agreement
 * check), then the timings, of the functions --fns names (all three without it).
 */
#include "bench_common.h"
#include BENCH_HEADER

#define BENCH_CAT_(a, b) a##b
#define BENCH_CAT(a, b) BENCH_CAT_(a, b)
#define F(name) BENCH_CAT(BENCH_PREFIX, BENCH_CAT(_, name))
#define N BENCH_NDOF
#ifndef BENCH_NQ
#define BENCH_NQ BENCH_NDOF
#endif
#define NQ BENCH_NQ

static bench_states S;
static double out_a[4 * N * N], out_b[2 * N * N], out_c[N * N], out_v[N], out_w[N], out_q[NQ];

static void body_inverse_dynamics_derivatives(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(inverse_dynamics_derivatives)(S.q + s * NQ, S.qd + s * N, S.qdd + s * N, out_a, out_b);
        acc += out_a[N * N - 1];
    }
    bench_sink = acc;
}

static void body_forward_dynamics_derivatives(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(forward_dynamics_derivatives)(S.q + s * NQ, S.qd + s * N, S.tau + s * N, out_v, out_a, out_b, out_c);
        acc += out_a[N * N - 1];
    }
    bench_sink = acc;
}

static void body_rk4_step_linearized(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(rk4_step_linearized)(0.0, PAPER_STEP, S.q + s * NQ, S.qd + s * N, S.tau + s * N, out_q, out_w,
                                      out_a, out_b);
        acc += out_a[4 * N * N - 1];
    }
    bench_sink = acc;
}

static void concat(double *dst, const double *a, int na, const double *b, int nb)
{
    memcpy(dst, a, sizeof(double) * (size_t)na);
    memcpy(dst + na, b, sizeof(double) * (size_t)nb);
}

static void print_values(const bench_options *o, const char *engine)
{
    static double all[2 * NQ + 6 * N * N];
    if (bench_wants(o, "inverse_dynamics_derivatives")) {
        if (F(inverse_dynamics_derivatives)(S.q, S.qd, S.qdd, out_a, out_b) != 0) {
            fprintf(stderr, "derivatives_generated_bench: inverse_dynamics_derivatives failed on state 0\n");
            exit(1);
        }
        concat(all, out_a, N * N, out_b, N * N);
        bench_print_vector(engine, N, "inverse_dynamics_derivatives", all, 2 * N * N);
    }
    if (bench_wants(o, "forward_dynamics_derivatives")) {
        if (F(forward_dynamics_derivatives)(S.q, S.qd, S.tau, out_v, out_a, out_b, out_c) != 0) {
            fprintf(stderr, "derivatives_generated_bench: forward_dynamics_derivatives failed on state 0\n");
            exit(1);
        }
        concat(all, out_v, N, out_a, N * N);
        concat(all + N + N * N, out_b, N * N, out_c, N * N);
        bench_print_vector(engine, N, "forward_dynamics_derivatives", all, N + 3 * N * N);
    }
    if (bench_wants(o, "rk4_step_linearized")) {
        if (F(rk4_step_linearized)(0.0, PAPER_STEP, S.q, S.qd, S.tau, out_q, out_w, out_a, out_b) != 0) {
            fprintf(stderr, "derivatives_generated_bench: rk4_step_linearized failed on state 0\n");
            exit(1);
        }
        concat(all, out_q, NQ, out_w, N);
        concat(all + NQ + N, out_a, 4 * N * N, out_b, 2 * N * N);
        bench_print_vector(engine, N, "rk4_step_linearized", all, NQ + N + 6 * N * N);
    }
}

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    const char *engine = "generated";
    S = bench_make_manifold_states(NQ, N, o.quats);
    print_values(&o, engine);
    BENCH_TIME(o, engine, N, "inverse_dynamics_derivatives", body_inverse_dynamics_derivatives, NULL);
    BENCH_TIME(o, engine, N, "forward_dynamics_derivatives", body_forward_dynamics_derivatives, NULL);
    BENCH_TIME(o, engine, N, "rk4_step_linearized", body_rk4_step_linearized, NULL);
    bench_free_states(&S);
    return 0;
}
