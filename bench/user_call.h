/*
 * user_call.h: the loops and clocks of the "user" harness (bench/user_call.py), shared by
 * user_call.c (the generated C) and user_call_pinocchio.cpp (Pinocchio), independent of
 * bench_common.h on purpose: it is the second opinion on `make bench`'s method (issue 19).
 *
 * Each program declares
 *     static double user_call(int fn);
 * (one call of function `fn` on the state in its work vectors q, qd, x = qdd or tau, returning
 * one entry of its output), includes this header, and passes the work vectors (n doubles
 * each, its own storage) to user_measure. One measurement is a combination of factors,
 * each switched alone by the driver:
 *
 *   --loop independent|chain|fence
 *                             independent: call k reads state k of the pool, unrelated to
 *                             call k-1's output (what bench_common.h's loop does, so the core
 *                             overlaps consecutive calls out of order); chain: every input of
 *                             call k is state k + 0.0 * (call k-1's output), a data
 *                             dependence on the last output as in a control or simulation
 *                             loop (x * 0.0 is not folded without -ffast-math), so call k
 *                             cannot start before call k-1 is done; fence: independent, with
 *                             an lfence after each call (no later instruction starts before
 *                             every earlier one is done). All copy the state into the work
 *                             vectors, so they differ by the dependence or the fence alone.
 *   --timer block|call        block: CLOCK_MONOTONIC around `calls` calls, divided; call:
 *                             rdtsc between lfences around each call (the empty region's
 *                             median subtracted), median over the calls.
 *   --states pool|walk        pool: 256 states, q uniform in [-pi, pi] (bench_common.h's
 *                             range); walk: 256 consecutive states of a smooth trajectory
 *                             near q = 0 (+-0.5 rad, 1 ms apart), a user's control loop.
 *   --evict KIB               (call timer) read and write KIB KiB between calls, outside the
 *                             timed region: the caches a user's other work leaves cold.
 *
 * Output: one JSON line per measurement, the median, quartiles and interquartile mean over
 * `reps` blocks or over every timed call (the mean, because this machine's TSC counts in steps
 * of ~10 ns, which a median of single calls would round to).
 */
#ifndef USER_CALL_H
#define USER_CALL_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <x86intrin.h>

#define USER_POOL 256
#define USER_MAX_N 64
#define USER_MAX_SAMPLES 200000

enum { USER_FD, USER_ID, USER_H, USER_DID, USER_FNS };
static const char *const USER_FN_NAMES[USER_FNS] = {"forward_dynamics", "inverse_dynamics", "mass_matrix",
                                                     "inverse_dynamics_derivatives"};

typedef struct {
    int fn, chain, fence, per_call, walk, reps;
    long calls, evict_kib;
} user_options;

static double user_q[USER_POOL * USER_MAX_N], user_qd[USER_POOL * USER_MAX_N], user_x[USER_POOL * USER_MAX_N];
static volatile double user_sink;

/* Pool states: uniform (q in [-pi, pi], qd in [-2, 2], x in [-5, 5]) or a smooth walk. */
static void user_make_states(int n, int walk)
{
    uint64_t s = 0x2545F4914F6CDD1DULL;
    for (int k = 0; k < USER_POOL; ++k)
        for (int i = 0; i < n; ++i) {
            double u[3];
            for (int j = 0; j < 3; ++j) {
                s = s * 6364136223846793005ULL + 1442695040888963407ULL;
                u[j] = (double)(s >> 11) * (1.0 / 9007199254740992.0) * 2.0 - 1.0;
            }
            if (walk) {
                double w = 2.0 * 3.14159265358979 * (0.5 + 0.1 * i), t = 1e-3 * k;
                user_q[k * n + i] = 0.5 * sin(w * t + i);
                user_qd[k * n + i] = 0.5 * w * cos(w * t + i);
                user_x[k * n + i] = 2.0 * sin(3.0 * t + i);
            } else {
                user_q[k * n + i] = 3.14159265358979 * u[0];
                user_qd[k * n + i] = 2.0 * u[1];
                user_x[k * n + i] = 5.0 * u[2];
            }
        }
}

static double user_mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static inline uint64_t user_ticks(void)
{
    unsigned aux;
    uint64_t t;
    _mm_lfence();
    t = __rdtscp(&aux);
    _mm_lfence();
    return t;
}

static int user_cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The state of call k into the work vectors, + dep (0.0 * the last output, or 0). */
static inline void user_load(int n, long k, double dep, double *q, double *qd, double *x)
{
    const long s = (k & (USER_POOL - 1)) * n;
    for (int i = 0; i < n; ++i) {
        q[i] = user_q[s + i] + dep;
        qd[i] = user_qd[s + i] + dep;
        x[i] = user_x[s + i] + dep;
    }
}

static char *user_evict_buffer;

static void user_evict(long bytes)
{
    for (long i = 0; i < bytes; i += 64) user_evict_buffer[i] += 1;
}

/* `count` calls in a row; the chain's dependence or none. */
static double user_block(const user_options *o, int n, long count, double *q, double *qd, double *x)
{
    double out = 0.0, acc = 0.0;
    for (long k = 0; k < count; ++k) {
        user_load(n, k, o->chain ? out * 0.0 : 0.0, q, qd, x);
        out = user_call(o->fn);
        if (o->fence) _mm_lfence();
        acc += out;
    }
    return acc;
}

static void user_print(const user_options *o, const char *engine, double *v, int m, double unit)
{
    double iqm = 0.0;
    qsort(v, (size_t)m, sizeof(double), user_cmp);
    for (int i = m / 4; i < m - m / 4; ++i) iqm += v[i] / (m - 2 * (m / 4));
    printf("{\"engine\": \"%s\", \"fn\": \"%s\", \"loop\": \"%s\", \"timer\": \"%s\", \"states\": \"%s\", "
           "\"evict_kib\": %ld, \"median_ns\": %.2f, \"iqm_ns\": %.2f, \"p25_ns\": %.2f, \"p75_ns\": %.2f, \"samples\": %d}\n",
           engine, USER_FN_NAMES[o->fn], o->chain ? "chain" : o->fence ? "fence" : "independent", o->per_call ? "call" : "block",
           o->walk ? "walk" : "pool", o->evict_kib, unit * v[m / 2], unit * iqm, unit * v[m / 4], unit * v[3 * m / 4], m);
    fflush(stdout);
}

static void user_measure(const user_options *o, const char *engine, int n, double *q, double *qd, double *x)
{
    static double samples[USER_MAX_SAMPLES];
    user_make_states(n, o->walk);
    user_sink = user_block(o, n, o->calls, q, qd, x);   /* warm-up */
    if (!o->per_call) {
        for (int r = 0; r < o->reps; ++r) {
            double t0 = user_mono_ns();
            user_sink = user_block(o, n, o->calls, q, qd, x);
            samples[r] = (user_mono_ns() - t0) / (double)o->calls;
        }
        user_print(o, engine, samples, o->reps, 1.0);
        return;
    }
    /* ticks per ns, over 20 ms; the empty region's median, subtracted from every call */
    double t0 = user_mono_ns();
    uint64_t c0 = user_ticks();
    while (user_mono_ns() - t0 < 2e7) {}
    const double per_ns = (double)(user_ticks() - c0) / (user_mono_ns() - t0);
    long m = o->calls * o->reps;
    if (m > USER_MAX_SAMPLES) m = USER_MAX_SAMPLES;
    for (long k = 0; k < m; ++k) {
        uint64_t a = user_ticks();
        samples[k] = (double)(user_ticks() - a);
    }
    qsort(samples, (size_t)m, sizeof(double), user_cmp);
    const double empty = samples[m / 2];
    if (o->evict_kib) user_evict_buffer = (char *)calloc((size_t)o->evict_kib, 1024);
    double out = 0.0, acc = 0.0;
    for (long k = 0; k < m; ++k) {
        if (o->evict_kib) user_evict(o->evict_kib * 1024);
        user_load(n, k, o->chain ? out * 0.0 : 0.0, q, qd, x);
        uint64_t a = user_ticks();
        out = user_call(o->fn);
        samples[k] = (double)(user_ticks() - a) - empty;
        acc += out;
    }
    user_sink = acc;
    free(user_evict_buffer);
    user_print(o, engine, samples, (int)m, 1.0 / per_ns);
}

static user_options user_parse(int argc, char **argv, int first)
{
    user_options o = {USER_FD, 0, 0, 0, 0, 21, 2000, 0};
    for (int i = first; i < argc; ++i) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : "";
        if (!strcmp(a, "--fn")) {
            o.fn = -1;
            for (int f = 0; f < USER_FNS; ++f)
                if (!strcmp(v, USER_FN_NAMES[f])) o.fn = f;
        } else if (!strcmp(a, "--loop")) {
            o.chain = !strcmp(v, "chain");
            o.fence = !strcmp(v, "fence");
            if (!o.chain && !o.fence && strcmp(v, "independent")) o.fn = -1;
        }
        else if (!strcmp(a, "--timer")) o.per_call = !strcmp(v, "call");
        else if (!strcmp(a, "--states")) o.walk = !strcmp(v, "walk");
        else if (!strcmp(a, "--evict")) o.evict_kib = atol(v);
        else if (!strcmp(a, "--calls")) o.calls = atol(v);
        else if (!strcmp(a, "--reps")) o.reps = atoi(v);
        else o.fn = -1;
        ++i;
        if (o.fn < 0 || o.calls < 1 || o.reps < 1 || o.reps > USER_MAX_SAMPLES) {
            fprintf(stderr, "%s: bad option %s %s\n", argv[0], a, v);
            exit(2);
        }
    }
    return o;
}

#endif /* USER_CALL_H */
