// derivatives_pinocchio_bench.cpp: times Pinocchio's analytic derivatives (Carpentier and
// Mansard 2018) on the chain read from MODEL, header-only with the flags the generated C gets:
//
//   computeRNEADerivatives     vs <prefix>_inverse_dynamics_derivatives
//   computeABADerivatives      vs <prefix>_forward_dynamics_derivatives (M^-1 made symmetric,
//                                 as the generated dqdd_dtau is full)
//   4 x computeABADerivatives + the chain rule of one RK4 step in Eigen
//                              vs <prefix>_rk4_step_linearized (h = 1 ms, tau held)
//
// MODEL is the chain file bench/run_bench.py's write_chain_model writes (planar arms through
// chain_from_planar), read by pinocchio_model.h as pinocchio_bench.cpp reads it: the joint
// models Pinocchio's URDF parser builds, trees and floating bases included, with the model's
// joint friction added as the generated derivatives have it (Derivatives below). Data is
// preallocated, states come from bench_common.h (--quats for a model with quaternions in q), and
// each algorithm runs back to back; JSON lines on stdout, the values and timings of the
// functions --fns names (all three without it). The RK4 chain rule adds q + a qd, so it is for
// models without quaternions.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba-derivatives.hpp"
#include "pinocchio/algorithm/rnea-derivatives.hpp"

#include "bench_common.h"
#include "pinocchio_model.h"

using Eigen::MatrixXd;
using Eigen::VectorXd;

static const char *ENGINE = "pinocchio";

template <class F> static void trampoline(void *ctx, long count) { (*static_cast<F *>(ctx))(count); }

// Pinocchio's analytic derivatives with the model's joint friction (pinocchio_model.h's
// Friction), as the generated derivatives have it: dtau/dv + dF/dv for the inverse dynamics;
// qdd = aba(q, v, tau - F(v)), so dqdd/dv - M^-1 dF/dv, for the forward dynamics (M^-1 made
// symmetric: Pinocchio fills its upper triangle). Pinocchio alone without friction.
struct Derivatives {
    const pinocchio::Model &model;
    pinocchio::Data &data;
    const Friction &friction;
    VectorXd F, dF, tau;

    Derivatives(const pinocchio::Model &m, pinocchio::Data &d, const Friction &f)
        : model(m), data(d), friction(f), F(m.nv), dF(m.nv), tau(m.nv) {}

    void inverse(const VectorXd &q, const VectorXd &v, const VectorXd &a)
    {
        pinocchio::computeRNEADerivatives(model, data, q, v, a);
        if (friction.any) {
            friction.derivative(v, dF);
            data.dtau_dv.diagonal() += dF;
        }
    }

    void forward(const VectorXd &q, const VectorXd &v, const VectorXd &t)
    {
        if (friction.any) {
            friction.torque(v, F);
            tau = t - F;
            pinocchio::computeABADerivatives(model, data, q, v, tau);
        } else {
            pinocchio::computeABADerivatives(model, data, q, v, t);
        }
        data.Minv.triangularView<Eigen::StrictlyLower>() = data.Minv.transpose().triangularView<Eigen::StrictlyLower>();
        if (friction.any) {
            friction.derivative(v, dF);
            data.ddq_dv.noalias() -= data.Minv * dF.asDiagonal();
        }
    }
};

// One RK4 step with tau held and its linearisation, the chain rule of the generated
// <prefix>_rk4_step_linearized in Eigen: K = dk_s/d(q, qd, tau) (2n x 3n), dqd_s/dz =
// (0, 1, 0) + a dqdd_(s-1)/dz, dqdd_s/dz = (Fq, Fqd, Ftau) + a (Fq dqd_(s-1)/dz + Fqd dqdd_(s-1)/dz).
struct Rk4Linearized {
    Derivatives &derivatives;
    pinocchio::Data &data;
    int n;
    VectorXd stage_q, stage_qd, qdd, sum_q, sum_qd, q_next, qd_next;
    MatrixXd K, bottom, AB, F;

    Rk4Linearized(Derivatives &d)
        : derivatives(d), data(d.data), n(d.model.nv), stage_q(n), stage_qd(n), qdd(n), sum_q(n), sum_qd(n),
          q_next(n), qd_next(n), K(2 * n, 3 * n), bottom(n, 3 * n), AB(2 * n, 3 * n), F(n, 3 * n) {}

    void step(double h, const VectorXd &q, const VectorXd &qd, const VectorXd &tau)
    {
        static const double offset[4] = {0.0, 0.5, 0.5, 1.0};
        static const double weight[4] = {1.0, 2.0, 2.0, 1.0};
        K.setZero();
        for (int s = 0; s < 4; ++s) {
            const double a = offset[s] * h, wh = weight[s] * h / 6.0;
            if (s == 0) {
                stage_q = q;
                stage_qd = qd;
            } else {
                stage_q = q + a * stage_qd;
                stage_qd = qd + a * qdd;
            }
            derivatives.forward(stage_q, stage_qd, tau);
            qdd = data.ddq;
            sum_q = (s == 0 ? VectorXd::Zero(n) : sum_q) + weight[s] * stage_qd;
            sum_qd = (s == 0 ? VectorXd::Zero(n) : sum_qd) + weight[s] * qdd;
            F << data.ddq_dq, data.ddq_dv, data.Minv;
            if (s == 0) {
                bottom = F;
            } else {
                bottom.noalias() = data.ddq_dq * K.topRows(n);
                bottom.noalias() += data.ddq_dv * K.bottomRows(n);
                bottom = F + a * bottom;
            }
            K.topRows(n) = a * K.bottomRows(n);
            K.block(0, n, n, n).diagonal().array() += 1.0;
            K.bottomRows(n) = bottom;
            if (s == 0) {
                AB.setZero();
                AB.block(0, 0, 2 * n, 2 * n).setIdentity();
            }
            AB += wh * K;
        }
        q_next = q + h / 6.0 * sum_q;
        qd_next = qd + h / 6.0 * sum_qd;
    }
};

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    if (!o.path) {
        std::fprintf(stderr, "usage: derivatives_pinocchio_bench MODEL [--reps R] [--target-us T]\n");
        return 2;
    }
    Friction friction;
    const pinocchio::Model model = read_model(o.path, true, &friction);
    pinocchio::Data data(model);
    const int n = model.nv, nq = model.nq;
    bench_states S = bench_make_manifold_states(nq, n, o.quats);
    std::vector<VectorXd> Q(BENCH_POOL), QD(BENCH_POOL), QDD(BENCH_POOL), TAU(BENCH_POOL);
    for (int k = 0; k < BENCH_POOL; ++k) {
        Q[k] = Eigen::Map<VectorXd>(S.q + k * nq, nq);
        QD[k] = Eigen::Map<VectorXd>(S.qd + k * n, n);
        QDD[k] = Eigen::Map<VectorXd>(S.qdd + k * n, n);
        TAU[k] = Eigen::Map<VectorXd>(S.tau + k * n, n);
    }
    Derivatives derivatives(model, data, friction);
    Rk4Linearized rk4(derivatives);

    {   // values on state 0, row-major like the generated outputs
        typedef Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> RowMajor;
        std::vector<double> all;
        if (bench_wants(&o, "inverse_dynamics_derivatives")) {
            derivatives.inverse(Q[0], QD[0], QDD[0]);
            RowMajor a = data.dtau_dq, b = data.dtau_dv;
            all.assign(a.data(), a.data() + n * n);
            all.insert(all.end(), b.data(), b.data() + n * n);
            bench_print_vector(ENGINE, n, "inverse_dynamics_derivatives", all.data(), (int)all.size());
        }
        if (bench_wants(&o, "forward_dynamics_derivatives")) {
            derivatives.forward(Q[0], QD[0], TAU[0]);
            RowMajor c = data.ddq_dq, d = data.ddq_dv, e = data.Minv;
            all.assign(data.ddq.data(), data.ddq.data() + n);
            for (const RowMajor *m : {&c, &d, &e}) all.insert(all.end(), m->data(), m->data() + n * n);
            bench_print_vector(ENGINE, n, "forward_dynamics_derivatives", all.data(), (int)all.size());
        }
        if (bench_wants(&o, "rk4_step_linearized")) {
            rk4.step(PAPER_STEP, Q[0], QD[0], TAU[0]);
            RowMajor A = rk4.AB.leftCols(2 * n), B = rk4.AB.rightCols(n);
            all.assign(rk4.q_next.data(), rk4.q_next.data() + n);
            all.insert(all.end(), rk4.qd_next.data(), rk4.qd_next.data() + n);
            all.insert(all.end(), A.data(), A.data() + 4 * n * n);
            all.insert(all.end(), B.data(), B.data() + 2 * n * n);
            bench_print_vector(ENGINE, n, "rk4_step_linearized", all.data(), (int)all.size());
        }
    }

    auto rnea_derivatives = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            derivatives.inverse(Q[s], QD[s], QDD[s]);
            acc += data.dtau_dq(n - 1, 0);
        }
        bench_sink = acc;
    };
    auto aba_derivs = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            derivatives.forward(Q[s], QD[s], TAU[s]);
            acc += data.ddq_dq(n - 1, 0);
        }
        bench_sink = acc;
    };
    auto rk4_linearized = [&](long count) {
        double acc = 0;
        for (long k = 0; k < count; ++k) {
            const long s = k & BENCH_MASK;
            rk4.step(PAPER_STEP, Q[s], QD[s], TAU[s]);
            acc += rk4.AB(2 * n - 1, 0);
        }
        bench_sink = acc;
    };
    // names match the generated function each one is compared with
    BENCH_TIME(o, ENGINE, n, "inverse_dynamics_derivatives", &trampoline<decltype(rnea_derivatives)>,
               &rnea_derivatives);
    BENCH_TIME(o, ENGINE, n, "forward_dynamics_derivatives", &trampoline<decltype(aba_derivs)>, &aba_derivs);
    BENCH_TIME(o, ENGINE, n, "rk4_step_linearized", &trampoline<decltype(rk4_linearized)>, &rk4_linearized);
    bench_free_states(&S);
    return 0;
}
