// pinocchio_bench.cpp: times Pinocchio's C++ RNEA, ABA, CRBA (and generalized gravity,
// nonLinearEffects, and ABA inside the same RK4 step as the generated code) on the model read
// from MODEL, rnea and aba with the model's joint friction added as the generated inverse and
// forward dynamics have it (Dynamics below).
//
// Built twice from this file by bench/run_bench.py:
//   * header-only (engine "pinocchio"): every algorithm is instantiated in this translation
//     unit and compiled with exactly the flags the generated C gets;
//   * -DBENCH_PIN_SO (engine "pinocchio_so"): PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION, with
//     the arguments passed as Eigen::Ref<const VectorXd> so that the calls resolve to the
//     precompiled instantiations in the wheel's libpinocchio_default.so (the wheel's flags).
//
// MODEL is a planar arm or a spatial tree (a serial chain, a branched tree, a floating base) in
// the format pinocchio_model.h reads. Data is preallocated, states are pre-generated
// (bench_common.h; a model with quaternions in q is run with --quats), and each algorithm is
// called back-to-back in a loop; the median over repetitions is reported. With --fns, the
// values (the agreement check's) of the functions named only. The RK4 step adds q + h qd, so it
// is for models without quaternions (the driver times it on the planar arms only).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/rnea.hpp"

#include "bench_common.h"
#include "pinocchio_model.h"

using Eigen::VectorXd;

#ifdef BENCH_PIN_SO
static const char *ENGINE = "pinocchio_so";
typedef Eigen::Ref<const VectorXd> Arg;
#define ARG(x) Arg(x)
#else
static const char *ENGINE = "pinocchio";
#define ARG(x) (x)
#endif

template <class F> static void trampoline(void *ctx, long count) { (*static_cast<F *>(ctx))(count); }

template <class F> static bench_result measure(F &f, const bench_options &o)
{
    return bench_measure(&trampoline<F>, &f, o.reps, o.target_ns);
}

typedef void (*torque_fn)(double t, const double *q, const double *qd, void *ctx, double *tau);

static void paper_torque_fn(double t, const double *q, const double *qd, void *ctx, double *tau)
{
    const int n = *static_cast<const int *>(ctx);
    const double u = paper_torque(t);
    (void)q; (void)qd;
    for (int i = 0; i < n; ++i) tau[i] = u;
}

// Pinocchio's rnea and aba with the model's joint friction (pinocchio_model.h's Friction), as
// the generated inverse and forward dynamics have it: tau = rnea(q, v, a) + F(v), qdd =
// aba(q, v, tau - F(v)); Pinocchio alone for a model without friction. Work vectors preallocated.
struct Dynamics {
    const pinocchio::Model &model;
    pinocchio::Data &data;
    const Friction &friction;
    VectorXd F, tau;

    Dynamics(const pinocchio::Model &m, pinocchio::Data &d, const Friction &f)
        : model(m), data(d), friction(f), F(m.nv), tau(m.nv) {}

    const VectorXd &inverse(const VectorXd &q, const VectorXd &v, const VectorXd &a)
    {
        pinocchio::rnea(model, data, ARG(q), ARG(v), ARG(a));
        if (friction.any) {
            friction.torque(v, F);
            data.tau += F;
        }
        return data.tau;
    }

    const VectorXd &forward(const VectorXd &q, const VectorXd &v, const VectorXd &t)
    {
        if (!friction.any) return pinocchio::aba(model, data, ARG(q), ARG(v), ARG(t));
        friction.torque(v, F);
        tau = t - F;
        return pinocchio::aba(model, data, ARG(q), ARG(v), ARG(tau));
    }
};

// Classical RK4 arranged exactly as the generated <prefix>_rk4_step (same stage offsets,
// weights and order of operations), with ABA (and friction) as the acceleration. Work vectors preallocated.
struct PinRk4 {
    Dynamics &dynamics;
    VectorXd slope_q, slope_qd, sum_q, sum_qd, stage_q, stage_qd, tau;

    PinRk4(Dynamics &dyn)
        : dynamics(dyn), slope_q(dyn.model.nv), slope_qd(dyn.model.nv), sum_q(dyn.model.nv), sum_qd(dyn.model.nv),
          stage_q(dyn.model.nv), stage_qd(dyn.model.nv), tau(dyn.model.nv) {}

    void step(double t, double h, VectorXd &q, VectorXd &qd, torque_fn torque, void *ctx)
    {
        static const double offset[4] = {0.0, 0.5, 0.5, 1.0};
        static const double weight[4] = {1.0, 2.0, 2.0, 1.0};
        slope_q.setZero();
        slope_qd.setZero();
        sum_q.setZero();
        sum_qd.setZero();
        for (int s = 0; s < 4; ++s) {
            const double a = offset[s] * h;
            stage_q = q + a * slope_q;
            stage_qd = qd + a * slope_qd;
            tau.setZero();
            torque(t + offset[s] * h, stage_q.data(), stage_qd.data(), ctx, tau.data());
            slope_qd = dynamics.forward(stage_q, stage_qd, tau);
            slope_q = stage_qd;
            sum_q += weight[s] * slope_q;
            sum_qd += weight[s] * slope_qd;
        }
        q += (h / 6.0) * sum_q;
        qd += (h / 6.0) * sum_qd;
    }
};

static void print_vec(int n, const char *what, const VectorXd &v)
{
    bench_print_vector(ENGINE, n, what, v.data(), (int)v.size());
}

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    if (!o.path) {
        std::fprintf(stderr, "usage: pinocchio_bench MODEL [--reps R] [--target-us T] [--paper] [--fns A,B]\n");
        return 2;
    }
    Friction friction;
    const pinocchio::Model model = read_model(o.path, true, &friction);
    const pinocchio::Model model_nograv = read_model(o.path, false);
    pinocchio::Data data(model), data_nograv(model_nograv);
    const int n = model.nv, nq = model.nq;

    bench_states S = bench_make_manifold_states(nq, n, o.quats);
    std::vector<VectorXd> Q(BENCH_POOL), QD(BENCH_POOL), QDD(BENCH_POOL), TAU(BENCH_POOL);
    for (int k = 0; k < BENCH_POOL; ++k) {
        Q[k] = Eigen::Map<VectorXd>(S.q + k * nq, nq);
        QD[k] = Eigen::Map<VectorXd>(S.qd + k * n, n);
        QDD[k] = Eigen::Map<VectorXd>(S.qdd + k * n, n);
        TAU[k] = Eigen::Map<VectorXd>(S.tau + k * n, n);
    }
    const VectorXd zero = VectorXd::Zero(n);
    Dynamics dyn(model, data, friction);
    PinRk4 rk4(dyn);
    int nn = n;

    // Values on state 0 of the functions --fns selects, for the driver's agreement check
    // (outside any timing).
    if (o.values) {
        if (bench_wants(&o, "mass_matrix")) {
            Eigen::MatrixXd M = pinocchio::crba(model, data, ARG(Q[0]));
            M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
            const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Mr = M;
            bench_print_vector(ENGINE, n, "mass_matrix", Mr.data(), n * n);
        }
        if (bench_wants(&o, "coriolis"))
            print_vec(n, "coriolis", pinocchio::rnea(model_nograv, data_nograv, ARG(Q[0]), ARG(QD[0]), ARG(zero)));
        if (bench_wants(&o, "gravity"))
            print_vec(n, "gravity", pinocchio::computeGeneralizedGravity(model, data, ARG(Q[0])));
        if (bench_wants(&o, "nonlinear_effects"))
            print_vec(n, "nonlinear_effects", pinocchio::nonLinearEffects(model, data, ARG(Q[0]), ARG(QD[0])));
        if (bench_wants(&o, "inverse_dynamics"))
            print_vec(n, "inverse_dynamics", dyn.inverse(Q[0], QD[0], QDD[0]));
        if (bench_wants(&o, "forward_dynamics"))
            print_vec(n, "forward_dynamics", dyn.forward(Q[0], QD[0], TAU[0]));
        if (bench_wants(&o, "rk4_step")) {
            VectorXd q = Q[0], qd = QD[0], x(2 * n);
            rk4.step(0.0, PAPER_STEP, q, qd, paper_torque_fn, &nn);
            x << q, qd;
            print_vec(n, "rk4_step", x);
        }
    }

    auto crba = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            acc += pinocchio::crba(model, data, ARG(Q[k & BENCH_MASK]))(0, n - 1);
        }
        bench_sink = acc;
    };
    auto coriolis = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            acc += pinocchio::rnea(model_nograv, data_nograv, ARG(Q[s]), ARG(QD[s]), ARG(zero))[0];
        }
        bench_sink = acc;
    };
    auto gravity = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            acc += pinocchio::computeGeneralizedGravity(model, data, ARG(Q[k & BENCH_MASK]))[0];
        }
        bench_sink = acc;
    };
    auto rnea = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            acc += dyn.inverse(Q[s], QD[s], QDD[s])[0];
        }
        bench_sink = acc;
    };
    auto aba = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            acc += dyn.forward(Q[s], QD[s], TAU[s])[n - 1];
        }
        bench_sink = acc;
    };
    auto nle = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            acc += pinocchio::nonLinearEffects(model, data, ARG(Q[s]), ARG(QD[s]))[0];
        }
        bench_sink = acc;
    };
    // H, C(q, qd) qd and G as a control step gets them from Pinocchio: three calls.
    auto dynamics = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            acc += pinocchio::crba(model, data, ARG(Q[s]))(0, n - 1);
            acc += pinocchio::rnea(model_nograv, data_nograv, ARG(Q[s]), ARG(QD[s]), ARG(zero))[0];
            acc += pinocchio::computeGeneralizedGravity(model, data, ARG(Q[s]))[0];
        }
        bench_sink = acc;
    };
    VectorXd qw(nq), qdw(n);
    auto rk4_step = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            qw = Q[s];
            qdw = QD[s];
            rk4.step((double)s * PAPER_STEP, PAPER_STEP, qw, qdw, paper_torque_fn, &nn);
            acc += qw[n - 1];
        }
        bench_sink = acc;
    };
    // Names match the generated function each one is compared with.
    BENCH_TIME(o, ENGINE, n, "mass_matrix", &trampoline<decltype(crba)>, &crba);
    BENCH_TIME(o, ENGINE, n, "coriolis", &trampoline<decltype(coriolis)>, &coriolis);
    BENCH_TIME(o, ENGINE, n, "gravity", &trampoline<decltype(gravity)>, &gravity);
    BENCH_TIME(o, ENGINE, n, "inverse_dynamics", &trampoline<decltype(rnea)>, &rnea);
    BENCH_TIME(o, ENGINE, n, "forward_dynamics", &trampoline<decltype(aba)>, &aba);
    BENCH_TIME(o, ENGINE, n, "rk4_step", &trampoline<decltype(rk4_step)>, &rk4_step);
    BENCH_TIME(o, ENGINE, n, "dynamics", &trampoline<decltype(dynamics)>, &dynamics);
    BENCH_TIME(o, ENGINE, n, "nonlinear_effects", &trampoline<decltype(nle)>, &nle);

    if (o.paper) {
        auto run = [&](VectorXd &q, VectorXd &qd) {
            q.setZero();
            qd.setZero();
            for (int step = 0; step < PAPER_STEPS; ++step)
                rk4.step((double)step * PAPER_STEP, PAPER_STEP, q, qd, paper_torque_fn, &nn);
        };
        VectorXd x(2 * n);
        run(qw, qdw);
        x << qw, qdw;
        if (o.values) print_vec(n, "paper_final", x);
        auto paper = [&](long count) {
            double acc = 0;
            for (long k = 0; k < count; ++k) {
                run(qw, qdw);
                acc += qw[n - 1];
            }
            bench_sink = acc;
        };
        bench_print(ENGINE, n, "paper_case", measure(paper, o));
    }
    bench_free_states(&S);
    return 0;
}
