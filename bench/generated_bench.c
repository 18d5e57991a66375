/*
 * generated_bench.c: times the generated C of one model. Compiled once per model with
 *
 *   -DBENCH_PREFIX=planar7 -DBENCH_HEADER='"planar7.h"' -DBENCH_NDOF=PLANAR7_NDOF
 *
 * and linked with the generated planar7.c (a separate translation unit, as firmware would
 * use it: no cross-file inlining); a model whose q has quaternions (a free or ball joint) also
 * with -DBENCH_NQ=SOLO12_NQ, q's length (qd, qdd and tau have BENCH_NDOF = nv), and is run with
 * --quats. Usage: generated_bench [--reps R] [--target-us T] [--paper] [--fns mass_matrix,...]
 * [--no-values] [--quats I,J]. Prints JSON lines (see bench_common.h); with --fns, the values
 * (the agreement check's) of the functions named only.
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
#define STR_(x) #x
#define STR(x) STR_(x)

static bench_states S;

static void body_mass_matrix(void *ctx, long count)
{
    double H[N * N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        F(mass_matrix)(S.q + (k & BENCH_MASK) * NQ, H);
        acc += H[N - 1];
    }
    bench_sink = acc;
}

static void body_coriolis(void *ctx, long count)
{
    double c[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        F(coriolis)(S.q + s * NQ, S.qd + s * N, c);
        acc += c[0];
    }
    bench_sink = acc;
}

static void body_gravity(void *ctx, long count)
{
    double G[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        F(gravity)(S.q + (k & BENCH_MASK) * NQ, G);
        acc += G[0];
    }
    bench_sink = acc;
}

static void body_inverse_dynamics(void *ctx, long count)
{
    double tau[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        F(inverse_dynamics)(S.q + s * NQ, S.qd + s * N, S.qdd + s * N, tau);
        acc += tau[0];
    }
    bench_sink = acc;
}

static void body_forward_dynamics(void *ctx, long count)
{
    double qdd[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(forward_dynamics)(S.q + s * NQ, S.qd + s * N, S.tau + s * N, qdd);
        acc += qdd[N - 1];
    }
    bench_sink = acc;
}

static void body_dynamics(void *ctx, long count)
{
    double H[N * N], c[N], G[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        F(dynamics)(S.q + s * NQ, S.qd + s * N, H, c, G);
        acc += H[N - 1] + c[0] + G[0];
    }
    bench_sink = acc;
}

/* C(q, qd) qd + G(q), Pinocchio's nonLinearEffects, as the C API gives it: two calls. */
static void nonlinear_effects(const double *q, const double *qd, double b[N])
{
    double G[N];
    int i;
    F(coriolis)(q, qd, b);
    F(gravity)(q, G);
    for (i = 0; i < N; ++i) b[i] += G[i];
}

static void body_nonlinear_effects(void *ctx, long count)
{
    double b[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        nonlinear_effects(S.q + s * NQ, S.qd + s * N, b);
        acc += b[0];
    }
    bench_sink = acc;
}

/* The API's one call for it: inverse_dynamics at qdd = 0, C(q, qd) qd + G(q) + F(qd) (the
 * joints' friction, which nonLinearEffects leaves out, included). */
static void body_nonlinear_effects_one_call(void *ctx, long count)
{
    static const double zero[N];
    double b[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        F(inverse_dynamics)(S.q + s * NQ, S.qd + s * N, zero, b);
        acc += b[0];
    }
    bench_sink = acc;
}

static void paper_torque_fn(double t, const double q[NQ], const double qd[N], void *ctx, double tau[N])
{
    const double u = paper_torque(t);
    int i;
    (void)q; (void)qd; (void)ctx;
    for (i = 0; i < N; ++i) tau[i] = u;
}

static void body_rk4_step(void *ctx, long count)
{
    double q[NQ], qd[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = (k & BENCH_MASK);
        memcpy(q, S.q + s * NQ, sizeof q);
        memcpy(qd, S.qd + s * N, sizeof qd);
        acc += F(rk4_step)((double)s * PAPER_STEP, PAPER_STEP, q, qd, paper_torque_fn, NULL);
        acc += q[NQ - 1];
    }
    bench_sink = acc;
}

/* The paper's case: 1000 RK4 steps from rest, one "call" = the whole run. */
static void paper_run(double q[N], double qd[N])
{
    int i, step;
    for (i = 0; i < N; ++i) q[i] = qd[i] = 0.0;
    for (step = 0; step < PAPER_STEPS; ++step) {
        if (F(rk4_step)((double)step * PAPER_STEP, PAPER_STEP, q, qd, paper_torque_fn, NULL)) {
            fprintf(stderr, "generated_bench: rk4_step failed at step %d\n", step);
            exit(1);
        }
    }
}

static void body_paper(void *ctx, long count)
{
    double q[N], qd[N], acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        paper_run(q, qd);
        acc += q[N - 1];
    }
    bench_sink = acc;
}

/* The outputs on state 0 of the functions --fns selects, for the driver's agreement check. */
static void print_values(const bench_options *o, const char *engine)
{
    double H[N * N], v[N], q[NQ], qd[N], x[NQ + N];
    if (bench_wants(o, "mass_matrix")) {
        F(mass_matrix)(S.q, H);
        bench_print_vector(engine, N, "mass_matrix", H, N * N);
    }
    if (bench_wants(o, "coriolis")) {
        F(coriolis)(S.q, S.qd, v);
        bench_print_vector(engine, N, "coriolis", v, N);
    }
    if (bench_wants(o, "gravity")) {
        F(gravity)(S.q, v);
        bench_print_vector(engine, N, "gravity", v, N);
    }
    if (bench_wants(o, "nonlinear_effects")) {
        nonlinear_effects(S.q, S.qd, v);
        bench_print_vector(engine, N, "nonlinear_effects", v, N);
    }
    if (bench_wants(o, "inverse_dynamics")) {
        F(inverse_dynamics)(S.q, S.qd, S.qdd, v);
        bench_print_vector(engine, N, "inverse_dynamics", v, N);
    }
    if (bench_wants(o, "forward_dynamics")) {
        if (F(forward_dynamics)(S.q, S.qd, S.tau, v)) {
            fprintf(stderr, "generated_bench: forward_dynamics failed on state 0\n");
            exit(1);
        }
        bench_print_vector(engine, N, "forward_dynamics", v, N);
    }
    if (bench_wants(o, "rk4_step")) {
        memcpy(q, S.q, sizeof q);
        memcpy(qd, S.qd, sizeof qd);
        F(rk4_step)(0.0, PAPER_STEP, q, qd, paper_torque_fn, NULL);
        memcpy(x, q, sizeof q);
        memcpy(x + NQ, qd, sizeof qd);
        bench_print_vector(engine, N, "rk4_step", x, NQ + N);
    }
}

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    const char *engine = "generated";
    S = bench_make_manifold_states(NQ, N, o.quats);
    if (o.values) print_values(&o, engine);
    BENCH_TIME(o, engine, N, "mass_matrix", body_mass_matrix, NULL);
    BENCH_TIME(o, engine, N, "coriolis", body_coriolis, NULL);
    BENCH_TIME(o, engine, N, "gravity", body_gravity, NULL);
    BENCH_TIME(o, engine, N, "inverse_dynamics", body_inverse_dynamics, NULL);
    BENCH_TIME(o, engine, N, "forward_dynamics", body_forward_dynamics, NULL);
    BENCH_TIME(o, engine, N, "rk4_step", body_rk4_step, NULL);
    BENCH_TIME(o, engine, N, "dynamics", body_dynamics, NULL);
    BENCH_TIME(o, engine, N, "nonlinear_effects", body_nonlinear_effects, NULL);
    BENCH_TIME(o, engine, N, "nonlinear_effects_one_call", body_nonlinear_effects_one_call, NULL);
    if (o.paper) {
        double q[N], qd[N], x[2 * N];
        paper_run(q, qd);
        memcpy(x, q, sizeof q);
        memcpy(x + N, qd, sizeof qd);
        if (o.values) bench_print_vector(engine, N, "paper_final", x, 2 * N);
        bench_print(engine, N, "paper_case", bench_measure(body_paper, NULL, o.reps, o.target_ns));
    }
    bench_free_states(&S);
    return 0;
}
