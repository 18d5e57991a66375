// pinocchio_bench.cpp: times Pinocchio's C++ RNEA, ABA, CRBA (and generalized gravity, and
// ABA inside the same RK4 step as the generated code) on the planar arm read from MODEL.
//
// Built twice from this file by bench/run_bench.py:
//   * header-only (engine "pinocchio"): every algorithm is instantiated in this translation
//     unit and compiled with exactly the flags the generated C gets;
//   * -DBENCH_PIN_SO (engine "pinocchio_so"): PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION, with
//     the arguments passed as Eigen::Ref<const VectorXd> so that the calls resolve to the
//     precompiled instantiations in the wheel's libpinocchio_default.so (the wheel's flags).
//
// MODEL is a text file: "n gx gy gz" then n lines "length mass com inertia" (inertia about
// the centre of mass, z axis), the same numbers as generator/engines/pinocchio_engine.py
// build_model(): JointModelRZ chain, Inertia(mass, lever (com,0,0), diag(i/2+1e-9,
// i/2+1e-9, i)). Data is preallocated, states are pre-generated (bench_common.h), and each
// algorithm is called back-to-back in a loop; the median over repetitions is reported.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/rnea.hpp"

#include "bench_common.h"

using Eigen::VectorXd;

#ifdef BENCH_PIN_SO
static const char *ENGINE = "pinocchio_so";
typedef Eigen::Ref<const VectorXd> Arg;
#define ARG(x) Arg(x)
#else
static const char *ENGINE = "pinocchio";
#define ARG(x) (x)
#endif

static const double UNUSED_AXIS_INERTIA = 1e-9;

static void bad(const char *what, int i, const char *path)
{
    std::fprintf(stderr, "pinocchio_bench: bad %s %d in %s\n", what, i, path);
    std::exit(2);
}

// A spatial chain: per joint "r|p ax ay az  R00..R22  tx ty tz  mass cx cy cz  ixx ixy ixz iyy iyz izz
// armature", the placement in the previous body's frame and the inertia about the CoM, as
// Pinocchio's URDF parser builds them (RX/RY/RZ, PX/PY/PZ for a unit axis, unaligned otherwise).
static void read_chain(FILE *f, int n, const char *path, pinocchio::Model &model)
{
    pinocchio::JointIndex parent = 0;
    for (int i = 0; i < n; ++i) {
        char type[8];
        double v[26];
        if (std::fscanf(f, "%7s", type) != 1) bad("joint", i + 1, path);
        for (double &x : v)
            if (std::fscanf(f, "%lf", &x) != 1) bad("joint", i + 1, path);
        const Eigen::Vector3d axis(v[0], v[1], v[2]);
        Eigen::Matrix3d R;
        R << v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11];
        const pinocchio::SE3 placement(R, Eigen::Vector3d(v[12], v[13], v[14]));
        const std::string name = "joint" + std::to_string(i + 1);
        const bool revolute = type[0] == 'r';
        if (axis == Eigen::Vector3d::UnitX())
            parent = revolute ? model.addJoint(parent, pinocchio::JointModelRX(), placement, name)
                              : model.addJoint(parent, pinocchio::JointModelPX(), placement, name);
        else if (axis == Eigen::Vector3d::UnitY())
            parent = revolute ? model.addJoint(parent, pinocchio::JointModelRY(), placement, name)
                              : model.addJoint(parent, pinocchio::JointModelPY(), placement, name);
        else if (axis == Eigen::Vector3d::UnitZ())
            parent = revolute ? model.addJoint(parent, pinocchio::JointModelRZ(), placement, name)
                              : model.addJoint(parent, pinocchio::JointModelPZ(), placement, name);
        else
            parent = revolute ? model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(axis), placement, name)
                              : model.addJoint(parent, pinocchio::JointModelPrismaticUnaligned(axis), placement, name);
        Eigen::Matrix3d I;
        I << v[19], v[20], v[21], v[20], v[22], v[23], v[21], v[23], v[24];
        model.appendBodyToJoint(parent, pinocchio::Inertia(v[15], Eigen::Vector3d(v[16], v[17], v[18]), I),
                                pinocchio::SE3::Identity());
        model.armature[i] = v[25];
    }
}

// MODEL: "n gx gy gz", then n planar links "length mass com inertia", or "chain" and n joints.
static pinocchio::Model read_model(const char *path, bool with_gravity)
{
    FILE *f = std::fopen(path, "r");
    if (!f) {
        std::fprintf(stderr, "pinocchio_bench: cannot open %s\n", path);
        std::exit(2);
    }
    int n = 0;
    double g[3];
    if (std::fscanf(f, "%d %lf %lf %lf", &n, &g[0], &g[1], &g[2]) != 4 || n < 1) {
        std::fprintf(stderr, "pinocchio_bench: bad header in %s\n", path);
        std::exit(2);
    }
    pinocchio::Model model;
    char kind[8] = "";
    long at = std::ftell(f);
    if (std::fscanf(f, "%7s", kind) == 1 && std::string(kind) == "chain") {
        model.armature = VectorXd::Zero(n);
        read_chain(f, n, path, model);
    } else {
        std::fseek(f, at, SEEK_SET);
        pinocchio::JointIndex parent = 0;
        pinocchio::SE3 placement = pinocchio::SE3::Identity();
        for (int i = 0; i < n; ++i) {
            double length, mass, com, inertia;
            if (std::fscanf(f, "%lf %lf %lf %lf", &length, &mass, &com, &inertia) != 4) bad("link", i + 1, path);
            parent = model.addJoint(parent, pinocchio::JointModelRZ(), placement,
                                    "joint" + std::to_string(i + 1));
            const double side = inertia / 2 + UNUSED_AXIS_INERTIA;
            const Eigen::Matrix3d I3 = Eigen::Vector3d(side, side, inertia).asDiagonal();
            model.appendBodyToJoint(parent, pinocchio::Inertia(mass, Eigen::Vector3d(com, 0, 0), I3),
                                    pinocchio::SE3::Identity());
            placement = pinocchio::SE3(Eigen::Matrix3d::Identity(), Eigen::Vector3d(length, 0, 0));
        }
        model.armature = VectorXd::Zero(model.nv);
    }
    std::fclose(f);
    model.gravity = pinocchio::Motion(with_gravity ? Eigen::Vector3d(g[0], g[1], g[2])
                                                   : Eigen::Vector3d::Zero(),
                                      Eigen::Vector3d::Zero());
    return model;
}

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

// Classical RK4 arranged exactly as the generated <prefix>_rk4_step (same stage offsets,
// weights and order of operations), with ABA as the acceleration. Work vectors preallocated.
struct PinRk4 {
    const pinocchio::Model &model;
    pinocchio::Data &data;
    VectorXd slope_q, slope_qd, sum_q, sum_qd, stage_q, stage_qd, tau;

    PinRk4(const pinocchio::Model &m, pinocchio::Data &d)
        : model(m), data(d), slope_q(m.nv), slope_qd(m.nv), sum_q(m.nv), sum_qd(m.nv),
          stage_q(m.nv), stage_qd(m.nv), tau(m.nv) {}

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
            slope_qd = pinocchio::aba(model, data, ARG(stage_q), ARG(stage_qd), ARG(tau));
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
    const pinocchio::Model model = read_model(o.path, true);
    const pinocchio::Model model_nograv = read_model(o.path, false);
    pinocchio::Data data(model), data_nograv(model_nograv);
    const int n = model.nv;

    bench_states S = bench_make_states(n);
    std::vector<VectorXd> Q(BENCH_POOL), QD(BENCH_POOL), QDD(BENCH_POOL), TAU(BENCH_POOL);
    for (int k = 0; k < BENCH_POOL; ++k) {
        Q[k] = Eigen::Map<VectorXd>(S.q + k * n, n);
        QD[k] = Eigen::Map<VectorXd>(S.qd + k * n, n);
        QDD[k] = Eigen::Map<VectorXd>(S.qdd + k * n, n);
        TAU[k] = Eigen::Map<VectorXd>(S.tau + k * n, n);
    }
    const VectorXd zero = VectorXd::Zero(n);
    PinRk4 rk4(model, data);
    int nn = n;

    // Values on state 0, for the driver's agreement check (outside any timing).
    if (o.values) {
        Eigen::MatrixXd M = pinocchio::crba(model, data, ARG(Q[0]));
        M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
        const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Mr = M;
        bench_print_vector(ENGINE, n, "mass_matrix", Mr.data(), n * n);
        print_vec(n, "coriolis", pinocchio::rnea(model_nograv, data_nograv, ARG(Q[0]), ARG(QD[0]), ARG(zero)));
        print_vec(n, "gravity", pinocchio::computeGeneralizedGravity(model, data, ARG(Q[0])));
        print_vec(n, "inverse_dynamics", pinocchio::rnea(model, data, ARG(Q[0]), ARG(QD[0]), ARG(QDD[0])));
        print_vec(n, "forward_dynamics", pinocchio::aba(model, data, ARG(Q[0]), ARG(QD[0]), ARG(TAU[0])));
        VectorXd q = Q[0], qd = QD[0], x(2 * n);
        rk4.step(0.0, PAPER_STEP, q, qd, paper_torque_fn, &nn);
        x << q, qd;
        print_vec(n, "rk4_step", x);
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
            acc += pinocchio::rnea(model, data, ARG(Q[s]), ARG(QD[s]), ARG(QDD[s]))[0];
        }
        bench_sink = acc;
    };
    auto aba = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            acc += pinocchio::aba(model, data, ARG(Q[s]), ARG(QD[s]), ARG(TAU[s]))[n - 1];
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
    VectorXd qw(n), qdw(n);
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
