/*
 * bench_common.h: the timing loop, state generator and output format shared by the three
 * benchmark programs (generated_bench.c, pinocchio_bench.cpp, mujoco_bench.c), so every
 * engine is measured the same way. C99 and C++ compatible, header-only.
 *
 * Method: a "body" runs `count` back-to-back calls of one function, cycling through a pool
 * of BENCH_POOL pre-generated random states. bench_measure() first doubles `count` until one
 * body run takes at least `target_ns` (and runs the body once more as warm-up), then times
 * `reps` body runs and reports the median, min and quartiles of (run time / count) in ns per
 * call. That is the hot loop (`--calls hot`): the function's code and data stay in L1/L2 from
 * one call to the next. `--calls cold` (what a user's call costs, bench/README.md: a control
 * loop does other work between two calls) times each call alone instead: BENCH_EVICT_KIB of
 * other memory is written first (outside the timed region: the L1 and L2 hold other data,
 * the function's code and data come from L3), then one call (the body with count 1, state 0)
 * between lfences and rdtsc (the bench clock off x86; either way the wall time of one call,
 * whose median over many discards the calls another process interrupted), the empty region's
 * median subtracted;
 * reps x BENCH_COLD_CALLS such calls, the median and quartiles over them. Results are printed
 * as one JSON object per line on stdout.
 */
#ifndef BENCH_COMMON_H
#define BENCH_COMMON_H

#if !defined(_POSIX_C_SOURCE) && !defined(__cplusplus)
#define _POSIX_C_SOURCE 200809L   /* clock_gettime under -std=c99 */
#endif

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define BENCH_POOL 256   /* states per pool; a power of two so (k & BENCH_MASK) cycles */
#define BENCH_MASK (BENCH_POOL - 1)
#define BENCH_MAX_REPS 1001
#define BENCH_PI 3.14159265358979323846

/* The paper's case, tau_i = PAPER_AMPLITUDE sin(2 pi PAPER_FREQUENCY t) from rest, PAPER_STEPS
 * RK4 steps of PAPER_STEP: defined once in generator/verification/paper_case.py, passed by run_bench.py. */
#if !defined(PAPER_AMPLITUDE) || !defined(PAPER_FREQUENCY) || !defined(PAPER_STEP) || !defined(PAPER_STEPS)
#error "compile with run_bench.py's -DPAPER_AMPLITUDE -DPAPER_FREQUENCY -DPAPER_STEP -DPAPER_STEPS"
#endif

/* The clock: this thread's CPU time (default), so that time the scheduler gives to other
 * processes on a shared machine is not counted, or the wall clock (--clock wall). */
static int bench_wall_clock = 0;

static inline double bench_now_ns(void)
{
    struct timespec ts;
    clock_gettime(bench_wall_clock ? CLOCK_MONOTONIC : CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* --calls cold: each call timed alone after BENCH_EVICT_KIB written elsewhere (above). */
static int bench_cold_calls = 0;
#define BENCH_EVICT_KIB 1024
#define BENCH_COLD_CALLS 8

#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
static inline double bench_ticks(void)
{
    unsigned aux;
    double t;
    _mm_lfence();
    t = (double)__rdtscp(&aux);
    _mm_lfence();
    return t;
}
#else
static inline double bench_ticks(void) { return bench_now_ns(); }
#endif

/* xorshift64*: the same seed gives the same states in every program. */
typedef struct { uint64_t s; } bench_rng;

static inline double bench_uniform(bench_rng *r, double lo, double hi)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    uint64_t x = r->s * 2685821657736338717ULL;
    return lo + (hi - lo) * ((double)(x >> 11) * (1.0 / 9007199254740992.0));
}

/* Pools of BENCH_POOL states, row-major [k * nq + i] and [k * nv + i]: q in [-pi, pi], qd in
 * [-2, 2] rad/s, qdd in [-5, 5] rad/s^2, tau in [-20, 20] N m. A model with quaternions in q
 * (a free or ball joint, nq > nv) names their first entries in `quats` (bench_options.quats,
 * e.g. "3,10"): each such block of 4 is normalised, so every engine gets the same unit
 * quaternions. Entry i of a state is drawn in the same order whatever nq, so a model with
 * nq = nv gets the states it always had. Caller frees with bench_free_states(). */
typedef struct { int nq, nv, n; double *q, *qd, *qdd, *tau; } bench_states;

static inline bench_states bench_make_manifold_states(int nq, int nv, const char *quats)
{
    bench_states s;
    bench_rng r;
    int k, i, wide = nq > nv ? nq : nv;
    r.s = 0x9E3779B97F4A7C15ULL;
    s.nq = nq;
    s.nv = s.n = nv;
    s.q = (double *)malloc(sizeof(double) * BENCH_POOL * nq);
    s.qd = (double *)malloc(sizeof(double) * BENCH_POOL * nv);
    s.qdd = (double *)malloc(sizeof(double) * BENCH_POOL * nv);
    s.tau = (double *)malloc(sizeof(double) * BENCH_POOL * nv);
    if (!s.q || !s.qd || !s.qdd || !s.tau) {
        fprintf(stderr, "bench: out of memory\n");
        exit(1);
    }
    for (k = 0; k < BENCH_POOL; ++k) {
        for (i = 0; i < wide; ++i) {
            if (i < nq) s.q[k * nq + i] = bench_uniform(&r, -BENCH_PI, BENCH_PI);
            if (i < nv) {
                s.qd[k * nv + i] = bench_uniform(&r, -2.0, 2.0);
                s.qdd[k * nv + i] = bench_uniform(&r, -5.0, 5.0);
                s.tau[k * nv + i] = bench_uniform(&r, -20.0, 20.0);
            }
        }
        for (const char *p = quats; p && *p;) {
            char *end;
            long at = strtol(p, &end, 10);
            double *x = s.q + k * nq + at, norm;
            if (end == p || at < 0 || at + 4 > nq) {
                fprintf(stderr, "bench: bad --quats %s for nq = %d\n", quats, nq);
                exit(2);
            }
            norm = sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3]);
            for (i = 0; i < 4; ++i) x[i] /= norm;
            p = *end == ',' ? end + 1 : end;
        }
    }
    return s;
}

static inline bench_states bench_make_states(int n)
{
    return bench_make_manifold_states(n, n, NULL);
}

static inline void bench_free_states(bench_states *s)
{
    free(s->q); free(s->qd); free(s->qdd); free(s->tau);
}

/* Sink for one output value per call, so no call can be optimised away; the same cost is
 * paid by every engine. */
static volatile double bench_sink;

typedef void (*bench_body)(void *ctx, long count);

typedef struct {
    double median, min, p25, p75;   /* ns per call */
    long count;                     /* calls per repetition */
    int reps;
} bench_result;

static int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static inline double bench_quantile(const double *sorted, int m, double p)
{
    double pos = p * (m - 1);
    int lo = (int)pos;
    int hi = lo + 1 < m ? lo + 1 : lo;
    return sorted[lo] + (pos - lo) * (sorted[hi] - sorted[lo]);
}

static inline bench_result bench_summary(double *v, int m, long count, int reps)
{
    bench_result res;
    qsort(v, (size_t)m, sizeof(double), bench_cmp_double);
    res.median = bench_quantile(v, m, 0.5);
    res.p25 = bench_quantile(v, m, 0.25);
    res.p75 = bench_quantile(v, m, 0.75);
    res.min = v[0];
    res.count = count;
    res.reps = reps;
    return res;
}

/* --calls cold (the header's comment): ns per call, each call alone after the eviction. */
static inline bench_result bench_measure_cold(bench_body body, void *ctx, int reps)
{
    static double per_call[BENCH_MAX_REPS * BENCH_COLD_CALLS];
    static volatile unsigned char evict[BENCH_EVICT_KIB * 1024];
    const int m = reps * BENCH_COLD_CALLS;
    struct timespec ts;
    double t0, c0, per_ns, empty;
    int k;
    /* ticks per ns over 10 ms of the wall clock (both count while another process runs) */
    clock_gettime(CLOCK_MONOTONIC, &ts);
    t0 = (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
    c0 = bench_ticks();
    do {
        clock_gettime(CLOCK_MONOTONIC, &ts);
        per_ns = (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec - t0;
    } while (per_ns < 1e7);
    per_ns = (bench_ticks() - c0) / per_ns;
    for (k = 0; k < m; ++k) {
        double a = bench_ticks();
        per_call[k] = bench_ticks() - a;
    }
    qsort(per_call, (size_t)m, sizeof(double), bench_cmp_double);
    empty = per_call[m / 2];
    body(ctx, 1);   /* first-touch of the function's data (page faults are not a call's cost) */
    for (k = 0; k < m; ++k) {
        size_t i;
        double a;
        for (i = 0; i < sizeof evict; i += 64) evict[i] += 1;
        a = bench_ticks();
        body(ctx, 1);
        per_call[k] = (bench_ticks() - a - empty) / per_ns;
    }
    return bench_summary(per_call, m, 1, reps);
}

static inline bench_result bench_measure(bench_body body, void *ctx, int reps, double target_ns)
{
    static double per_call[BENCH_MAX_REPS];
    long count = 1;
    int r;
    if (reps > BENCH_MAX_REPS) reps = BENCH_MAX_REPS;
    if (reps < 1) reps = 1;
    if (bench_cold_calls) return bench_measure_cold(body, ctx, reps);
    double best = 1e300;
    for (;;) {   /* calibrate: grow count to ~1/8 of the target, then size it from the fastest of 3 runs */
        double t0 = bench_now_ns();
        body(ctx, count);
        if (bench_now_ns() - t0 >= target_ns / 8 || count >= (1L << 27)) break;
        count *= 2;
    }
    for (r = 0; r < 3; ++r) {
        double t0 = bench_now_ns();
        body(ctx, count);
        double per = (bench_now_ns() - t0) / (double)count;
        if (per < best) best = per;
    }
    count = (long)(target_ns / (best > 0 ? best : 1.0));
    if (count < 1) count = 1;
    body(ctx, count);   /* warm-up at the final count */
    for (r = 0; r < reps; ++r) {
        double t0 = bench_now_ns();
        body(ctx, count);
        per_call[r] = (bench_now_ns() - t0) / (double)count;
    }
    return bench_summary(per_call, reps, count, reps);
}

static inline void bench_print(const char *engine, int n, const char *fn, bench_result r)
{
    printf("{\"type\": \"time\", \"engine\": \"%s\", \"n\": %d, \"fn\": \"%s\", "
           "\"median_ns\": %.3f, \"min_ns\": %.3f, \"p25_ns\": %.3f, \"p75_ns\": %.3f, "
           "\"calls_per_rep\": %ld, \"reps\": %d, \"clock\": \"%s\", \"calls\": \"%s\"}\n",
           engine, n, fn, r.median, r.min, r.p25, r.p75, r.count, r.reps, bench_wall_clock ? "wall" : "cpu",
           bench_cold_calls ? "cold" : "hot");
    fflush(stdout);
}

/* One output vector (for the cross-engine agreement check in the driver). */
static inline void bench_print_vector(const char *engine, int n, const char *what,
                                      const double *v, int len)
{
    int i;
    printf("{\"type\": \"value\", \"engine\": \"%s\", \"n\": %d, \"what\": \"%s\", \"v\": [",
           engine, n, what);
    for (i = 0; i < len; ++i) printf("%s%.17g", i ? ", " : "", v[i]);
    printf("]}\n");
    fflush(stdout);
}

/* Command line shared by all the programs:
 *   [MODEL] [--reps R] [--target-us T] [--paper] [--fns NAME,NAME,...] [--no-values]
 *   [--clock cpu|wall] [--calls hot|cold] [--quats I,J,...]
 * --fns limits the timed functions to those named (default: every one the program has);
 * --paper also times the paper case; --no-values skips the agreement-check output; --calls
 * cold times each call alone with cold caches (bench_measure_cold); --quats
 * gives the offsets in q of the model's quaternions (bench_make_manifold_states). */
typedef struct {
    int reps;
    double target_ns;
    int paper;        /* also time the paper case */
    int values;       /* print the outputs on state 0 (the driver's agreement check) */
    const char *fns;  /* comma-separated function names to time, NULL for all */
    const char *path; /* first positional argument, if any */
    const char *quats; /* offsets of the quaternions in q, comma-separated, NULL for none */
} bench_options;

static inline bench_options bench_parse(int argc, char **argv)
{
    bench_options o;
    int i;
    o.reps = 51;
    o.target_ns = 2e6;
    o.paper = 0;
    o.values = 1;
    o.fns = NULL;
    o.path = NULL;
    o.quats = NULL;
    for (i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--reps") && i + 1 < argc) o.reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--target-us") && i + 1 < argc) o.target_ns = 1e3 * atof(argv[++i]);
        else if (!strcmp(argv[i], "--paper")) o.paper = 1;
        else if (!strcmp(argv[i], "--no-values")) o.values = 0;
        else if (!strcmp(argv[i], "--fns") && i + 1 < argc) o.fns = argv[++i];
        else if (!strcmp(argv[i], "--quats") && i + 1 < argc) o.quats = argv[++i];
        else if (!strcmp(argv[i], "--clock") && i + 1 < argc) {
            const char *which = argv[++i];
            if (strcmp(which, "cpu") && strcmp(which, "wall")) {
                fprintf(stderr, "%s: --clock is cpu or wall, not %s\n", argv[0], which);
                exit(2);
            }
            bench_wall_clock = !strcmp(which, "wall");
        }
        else if (!strcmp(argv[i], "--calls") && i + 1 < argc) {
            const char *which = argv[++i];
            if (strcmp(which, "hot") && strcmp(which, "cold")) {
                fprintf(stderr, "%s: --calls is hot or cold, not %s\n", argv[0], which);
                exit(2);
            }
            bench_cold_calls = !strcmp(which, "cold");
        }
        else if (argv[i][0] != '-' && !o.path) o.path = argv[i];
        else {
            fprintf(stderr, "usage: %s [MODEL] [--reps R] [--target-us T] [--paper] [--fns A,B,...] "
                    "[--no-values] [--clock cpu|wall] [--calls hot|cold] [--quats I,J,...]\n", argv[0]);
            exit(2);
        }
    }
    return o;
}

/* Is function `name` selected by --fns (a whole comma-separated item)? */
static inline int bench_wants(const bench_options *o, const char *name)
{
    const char *p = o->fns;
    size_t len = strlen(name);
    if (p == NULL) return 1;
    while (*p) {
        const char *end = strchr(p, ',');
        size_t item = end ? (size_t)(end - p) : strlen(p);
        if (item == len && !strncmp(p, name, len)) return 1;
        if (!end) break;
        p = end + 1;
    }
    return 0;
}

/* Time `body` as function `fn` of `engine` if --fns selects it. */
#define BENCH_TIME(o, engine, n, fn, body, ctx) \
    do { \
        if (bench_wants(&(o), (fn))) \
            bench_print((engine), (n), (fn), bench_measure((body), (ctx), (o).reps, (o).target_ns)); \
    } while (0)

static inline double paper_torque(double t)
{
    return PAPER_AMPLITUDE * sin(2.0 * BENCH_PI * PAPER_FREQUENCY * t);
}

#endif /* BENCH_COMMON_H */
