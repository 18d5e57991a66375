/*
 * mujoco_bench.c: times MuJoCo's own RK4 stepping (mj_step with integrator RK4) of the
 * planar arm, linked from C against the libmujoco shipped in the `mujoco` wheel.
 *
 * MODEL is the MJCF written by generator/verification/engines/mujoco_engine.py mjcf_chain(chain) (RK4,
 * contacts/constraints/springs/dampers disabled, no geoms). The torque tau_i = 20 sin(2 pi t)
 * is applied as qfrc_applied from mjcb_control, which mj_step calls at every RK4 stage with
 * d->time set to that stage's time, so this is the same time-dependent classical RK4 as the
 * generated <prefix>_rk4_step.
 *
 * Times: "rk4_step" = one mj_step from a pre-generated random state (state copied into
 * d->qpos/qvel and d->time set before each step, as the other engines copy theirs), and with
 * --paper "paper_case" = the whole 1000-step run from rest.
 */
#include "bench_common.h"   /* first: it sets _POSIX_C_SOURCE */

#include <mujoco/mujoco.h>

static int ndof;

static void control(const mjModel *m, mjData *d)
{
    const double u = paper_torque(d->time);
    int i;
    for (i = 0; i < m->nv; ++i) d->qfrc_applied[i] = u;
}

typedef struct { const mjModel *m; mjData *d; bench_states *S; } ctx_t;

static void body_step(void *vctx, long count)
{
    ctx_t *c = (ctx_t *)vctx;
    double acc = 0.0;
    long k;
    for (k = 0; k < count; ++k) {
        long s = k & BENCH_MASK;
        memcpy(c->d->qpos, c->S->q + s * ndof, sizeof(double) * ndof);
        memcpy(c->d->qvel, c->S->qd + s * ndof, sizeof(double) * ndof);
        c->d->time = (double)s * PAPER_STEP;
        mj_step(c->m, c->d);
        acc += c->d->qpos[ndof - 1];
    }
    bench_sink = acc;
}

static void paper_run(const mjModel *m, mjData *d)
{
    int step;
    mj_resetData(m, d);   /* time 0, qpos = qpos0 = 0, qvel = 0 */
    for (step = 0; step < PAPER_STEPS; ++step) mj_step(m, d);
}

static void body_paper(void *vctx, long count)
{
    ctx_t *c = (ctx_t *)vctx;
    double acc = 0.0;
    long k;
    for (k = 0; k < count; ++k) {
        paper_run(c->m, c->d);
        acc += c->d->qpos[ndof - 1];
    }
    bench_sink = acc;
}

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    char error[1000] = "";
    mjModel *m;
    mjData *d;
    bench_states S;
    ctx_t c;
    double *x;
    int i;
    if (!o.path) {
        fprintf(stderr, "usage: mujoco_bench MODEL.xml [--reps R] [--target-us T] [--paper]\n");
        return 2;
    }
    m = mj_loadXML(o.path, NULL, error, sizeof error);
    if (!m) {
        fprintf(stderr, "mujoco_bench: cannot load %s: %s\n", o.path, error);
        return 2;
    }
    m->opt.integrator = mjINT_RK4;
    m->opt.timestep = PAPER_STEP;
    d = mj_makeData(m);
    ndof = m->nv;
    S = bench_make_states(ndof);
    c.m = m; c.d = d; c.S = &S;
    mjcb_control = control;

    x = (double *)malloc(sizeof(double) * 2 * ndof);
    if (!x) return 1;
    if (o.values) {   /* one step from state 0 at t = 0, for the agreement check */
        mj_resetData(m, d);
        memcpy(d->qpos, S.q, sizeof(double) * ndof);
        memcpy(d->qvel, S.qd, sizeof(double) * ndof);
        d->time = 0.0;
        mj_step(m, d);
        for (i = 0; i < ndof; ++i) { x[i] = d->qpos[i]; x[ndof + i] = d->qvel[i]; }
        bench_print_vector("mujoco", ndof, "rk4_step", x, 2 * ndof);
    }
    BENCH_TIME(o, "mujoco", ndof, "rk4_step", body_step, &c);
    if (o.paper) {
        paper_run(m, d);
        for (i = 0; i < ndof; ++i) { x[i] = d->qpos[i]; x[ndof + i] = d->qvel[i]; }
        if (o.values) bench_print_vector("mujoco", ndof, "paper_final", x, 2 * ndof);
        bench_print("mujoco", ndof, "paper_case", bench_measure(body_paper, &c, o.reps, o.target_ns));
    }
    for (i = 0; i < mjNWARNING; ++i) {
        if (d->warning[i].number) {
            fprintf(stderr, "mujoco_bench: MuJoCo warning %d raised %d times\n", i, d->warning[i].number);
        }
    }
    free(x);
    bench_free_states(&S);
    mj_deleteData(d);
    mj_deleteModel(m);
    return 0;
}
