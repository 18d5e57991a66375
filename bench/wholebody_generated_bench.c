/*
 * wholebody_generated_bench.c: times the generated whole-body functions of one floating-base
 * model generated with contacts (bench/wholebody.py), compiled like generated_bench.c:
 *
 *   -DBENCH_PREFIX=solo12_floating -DBENCH_HEADER='"solo12_floating.h"'
 *   -DBENCH_NDOF=SOLO12_FLOATING_NDOF -DBENCH_NQ=SOLO12_FLOATING_NQ
 *   -DBENCH_NFRAMES=SOLO12_FLOATING_NFRAMES -DBENCH_NCONTACTS=SOLO12_FLOATING_NCONTACTS
 *   -DBENCH_NCONTACT_ROWS=SOLO12_FLOATING_NCONTACT_ROWS
 *
 * and run with --quats. Functions (names as wholebody_pinocchio_bench.cpp's): frame_placements,
 * frame_jacobians, frame_accelerations_drift, center_of_mass, centroidal_momentum_matrix,
 * centroidal_momentum_drift, contact_dynamics (every contact active) and contact_dynamics_mask
 * (call k takes subset k mod 2^NCONTACTS: bit c of it sets active[c], so successive calls cycle
 * through every subset, as stance and swing change, hot or cold). Prints JSON lines (bench_common.h): the
 * outputs on state 0 of the functions --fns names, then their timings.
 */
#include "bench_common.h"
#include BENCH_HEADER

#define BENCH_CAT_(a, b) a##b
#define BENCH_CAT(a, b) BENCH_CAT_(a, b)
#define F(name) BENCH_CAT(BENCH_PREFIX, BENCH_CAT(_, name))
#define N BENCH_NDOF
#define NQ BENCH_NQ
#define K BENCH_NFRAMES
#define C BENCH_NCONTACTS
#define ROWS BENCH_NCONTACT_ROWS
#define SUBSETS (1L << C)

static bench_states S;
static double out_X[K * 12], out_J[K * 6 * N], out_a[K * 6], out_com[3], out_Jcom[3 * N], out_A[6 * N], out_dh[6],
    out_qdd[N], out_lambda[ROWS];
static double masks[SUBSETS][C];   /* masks[m][c] = bit c of m */

static void fail(const char *fn)
{
    fprintf(stderr, "wholebody_generated_bench: %s returned an error status\n", fn);
    exit(1);
}

static void body_frame_placements(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        acc += F(frame_placements)(S.q + (k & BENCH_MASK) * NQ, out_X);
        acc += out_X[K * 12 - 1];
    }
    bench_sink = acc;
}

static void body_frame_jacobians(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        acc += F(frame_jacobians)(S.q + (k & BENCH_MASK) * NQ, out_J);
        acc += out_J[K * 6 * N - 1];
    }
    bench_sink = acc;
}

static void body_frame_accelerations_drift(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(frame_accelerations_drift)(S.q + s * NQ, S.qd + s * N, out_a);
        acc += out_a[K * 6 - 1];
    }
    bench_sink = acc;
}

static void body_center_of_mass(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        acc += F(center_of_mass)(S.q + (k & BENCH_MASK) * NQ, out_com, out_Jcom);
        acc += out_com[2] + out_Jcom[3 * N - 1];
    }
    bench_sink = acc;
}

static void body_centroidal_momentum_matrix(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        acc += F(centroidal_momentum_matrix)(S.q + (k & BENCH_MASK) * NQ, out_A);
        acc += out_A[6 * N - 1];
    }
    bench_sink = acc;
}

static void body_centroidal_momentum_drift(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(centroidal_momentum_drift)(S.q + s * NQ, S.qd + s * N, out_dh);
        acc += out_dh[5];
    }
    bench_sink = acc;
}

static void body_contact_dynamics(void *ctx, long count)
{
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(contact_dynamics)(S.q + s * NQ, S.qd + s * N, S.tau + s * N, masks[SUBSETS - 1], out_qdd, out_lambda);
        acc += out_qdd[N - 1];
    }
    bench_sink = acc;
}

static void body_contact_dynamics_mask(void *ctx, long count)
{
    /* the subset turns from call to call across bodies too: --calls cold runs one call a body */
    static long subset = 0;
    double acc = 0.0;
    long k;
    (void)ctx;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        acc += F(contact_dynamics)(S.q + s * NQ, S.qd + s * N, S.tau + s * N, masks[subset++ % SUBSETS], out_qdd, out_lambda);
        acc += out_qdd[N - 1];
    }
    bench_sink = acc;
}

/* The outputs on state 0, in the layouts of the C API (wholebody_pinocchio_bench.cpp prints the same). */
static void print_values(const bench_options *o, const char *engine)
{
    static double both[3 + 3 * N], all[N + ROWS];
    if (bench_wants(o, "frame_placements")) {
        if (F(frame_placements)(S.q, out_X)) fail("frame_placements");
        bench_print_vector(engine, N, "frame_placements", out_X, K * 12);
    }
    if (bench_wants(o, "frame_jacobians")) {
        if (F(frame_jacobians)(S.q, out_J)) fail("frame_jacobians");
        bench_print_vector(engine, N, "frame_jacobians", out_J, K * 6 * N);
    }
    if (bench_wants(o, "frame_accelerations_drift")) {
        if (F(frame_accelerations_drift)(S.q, S.qd, out_a)) fail("frame_accelerations_drift");
        bench_print_vector(engine, N, "frame_accelerations_drift", out_a, K * 6);
    }
    if (bench_wants(o, "center_of_mass")) {
        if (F(center_of_mass)(S.q, out_com, out_Jcom)) fail("center_of_mass");
        memcpy(both, out_com, sizeof out_com);
        memcpy(both + 3, out_Jcom, sizeof out_Jcom);
        bench_print_vector(engine, N, "center_of_mass", both, 3 + 3 * N);
    }
    if (bench_wants(o, "centroidal_momentum_matrix")) {
        if (F(centroidal_momentum_matrix)(S.q, out_A)) fail("centroidal_momentum_matrix");
        bench_print_vector(engine, N, "centroidal_momentum_matrix", out_A, 6 * N);
    }
    if (bench_wants(o, "centroidal_momentum_drift")) {
        if (F(centroidal_momentum_drift)(S.q, S.qd, out_dh)) fail("centroidal_momentum_drift");
        bench_print_vector(engine, N, "centroidal_momentum_drift", out_dh, 6);
    }
    if (bench_wants(o, "contact_dynamics")) {
        if (F(contact_dynamics)(S.q, S.qd, S.tau, masks[SUBSETS - 1], out_qdd, out_lambda)) fail("contact_dynamics");
        memcpy(all, out_qdd, sizeof out_qdd);
        memcpy(all + N, out_lambda, sizeof out_lambda);
        bench_print_vector(engine, N, "contact_dynamics", all, N + ROWS);
    }
}

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    const char *engine = "generated";
    long m;
    int c;
    for (m = 0; m < SUBSETS; ++m)
        for (c = 0; c < C; ++c) masks[m][c] = (double)((m >> c) & 1);
    S = bench_make_manifold_states(NQ, N, o.quats);
    if (o.values) print_values(&o, engine);
    BENCH_TIME(o, engine, N, "frame_placements", body_frame_placements, NULL);
    BENCH_TIME(o, engine, N, "frame_jacobians", body_frame_jacobians, NULL);
    BENCH_TIME(o, engine, N, "frame_accelerations_drift", body_frame_accelerations_drift, NULL);
    BENCH_TIME(o, engine, N, "center_of_mass", body_center_of_mass, NULL);
    BENCH_TIME(o, engine, N, "centroidal_momentum_matrix", body_centroidal_momentum_matrix, NULL);
    BENCH_TIME(o, engine, N, "centroidal_momentum_drift", body_centroidal_momentum_drift, NULL);
    BENCH_TIME(o, engine, N, "contact_dynamics", body_contact_dynamics, NULL);
    BENCH_TIME(o, engine, N, "contact_dynamics_mask", body_contact_dynamics_mask, NULL);
    bench_free_states(&S);
    return 0;
}
