// wholebody_pinocchio_bench.cpp: times Pinocchio's whole-body algorithms on the model read from
// MODEL (pinocchio_model.h) with the frames and contacts read from FRAMES (bench/wholebody.py
// writes both), each against the generated function of the same name:
//
//   frame_placements            framesForwardKinematics (the model has the generated frames only)
//   frame_jacobians             computeJointJacobians + getFrameJacobian (LOCAL_WORLD_ALIGNED) per frame
//   frame_accelerations_drift   forwardKinematics(q, v, 0) + getFrameClassicalAcceleration per frame
//   center_of_mass              jacobianCenterOfMass (which gives the centre of mass too)
//   centroidal_momentum_matrix  ccrba
//   centroidal_momentum_drift   dccrba, then dA_G v
//   contact_dynamics            every contact active: constraintDynamics (RigidConstraintModels,
//                               CONTACT_3D / CONTACT_6D, LOCAL_WORLD_ALIGNED, no proximal damping),
//                               and as contact_dynamics_kkt the KKT forwardDynamics from crba,
//                               nonLinearEffects and the contacts' Jacobians and drifts
//                               (getFrameJacobian, getFrameClassicalAcceleration)
//
// both at the torque left after the joints' friction, as the generated contact_dynamics has it.
// Built twice like pinocchio_bench.cpp: header-only with the generated C's flags, and
// -DBENCH_PIN_SO against the wheel's libpinocchio_default.so (arguments as Eigen::Ref so the
// calls resolve to its instantiations where it has them). FRAMES: "K C", then K lines "joint
// R00..R22 tx ty tz" (the frame's parent joint id and placement in that joint's frame), then C
// lines "joint dimension R00..R22 tx ty tz". Values on state 0 in the generated C's layouts
// (frame_placements k x [R | p] row-major, frame_jacobians k x 6 x nv linear rows first,
// center_of_mass com then Jcom, contact_dynamics_kkt qdd then lambda, contact_dynamics_qdd
// constraintDynamics' qdd).
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/center-of-mass.hpp"
#include "pinocchio/algorithm/centroidal.hpp"
#include "pinocchio/algorithm/constrained-dynamics.hpp"
#include "pinocchio/algorithm/contact-dynamics.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea.hpp"

#include "bench_common.h"
#include "pinocchio_model.h"

using Eigen::MatrixXd;
using Eigen::VectorXd;
using pinocchio::LOCAL_WORLD_ALIGNED;

#ifdef BENCH_PIN_SO
static const char *ENGINE = "pinocchio_so";
typedef Eigen::Ref<const VectorXd> Arg;
#define ARG(x) Arg(x)
#else
static const char *ENGINE = "pinocchio";
#define ARG(x) (x)
#endif

template <class F> static void trampoline(void *ctx, long count) { (*static_cast<F *>(ctx))(count); }

struct Contact {
    pinocchio::FrameIndex frame;
    int dimension;
};

static pinocchio::SE3 read_placement(FILE *f, const char *path)
{
    double v[12];
    for (double &x : v)
        if (std::fscanf(f, "%lf", &x) != 1) bad("placement in", 0, path);
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
    return pinocchio::SE3(R, Eigen::Vector3d(v[9], v[10], v[11]));
}

// The frames (added to `model` as OP_FRAMEs, their ids returned) and the contacts (each on a
// frame of its own) of FRAMES.
static std::vector<pinocchio::FrameIndex> read_frames(const char *path, pinocchio::Model &model,
                                                      std::vector<Contact> &contacts)
{
    FILE *f = std::fopen(path, "r");
    int k = 0, c = 0;
    if (!f || std::fscanf(f, "%d %d", &k, &c) != 2) {
        std::fprintf(stderr, "bench: cannot read the frames file %s\n", path);
        std::exit(2);
    }
    std::vector<pinocchio::FrameIndex> frames;
    for (int i = 0; i < k + c; ++i) {
        int joint = 0, dimension = 0;
        if (std::fscanf(f, "%d", &joint) != 1 || joint < 0 || joint >= model.njoints) bad("frame", i + 1, path);
        if (i >= k && (std::fscanf(f, "%d", &dimension) != 1 || (dimension != 3 && dimension != 6)))
            bad("contact", i + 1 - k, path);
        const pinocchio::SE3 placement = read_placement(f, path);
        const std::string name = (i < k ? "frame" : "contact") + std::to_string(i);
        const pinocchio::FrameIndex id = model.addFrame(
            pinocchio::Frame(name, (pinocchio::JointIndex)joint, placement, pinocchio::OP_FRAME));
        if (i < k) frames.push_back(id);
        else contacts.push_back({id, dimension});
    }
    std::fclose(f);
    return frames;
}

int main(int argc, char **argv)
{
    bench_options o = bench_parse(argc, argv);
    const char *frames_path = std::getenv("BENCH_FRAMES");
    if (!o.path || !frames_path) {
        std::fprintf(stderr, "usage: BENCH_FRAMES=FRAMES wholebody_pinocchio_bench MODEL [--reps R] [--target-us T] "
                             "[--fns A,B] [--quats I,J]\n");
        return 2;
    }
    Friction friction;
    pinocchio::Model model = read_model(o.path, true, &friction);
    std::vector<Contact> contacts;
    const std::vector<pinocchio::FrameIndex> frames = read_frames(frames_path, model, contacts);
    pinocchio::Data data(model), kkt_data(model);
    const int n = model.nv, nq = model.nq, k = (int)frames.size();

    bench_states S = bench_make_manifold_states(nq, n, o.quats);
    std::vector<VectorXd> Q(BENCH_POOL), QD(BENCH_POOL), TAU(BENCH_POOL);
    for (int s = 0; s < BENCH_POOL; ++s) {
        Q[s] = Eigen::Map<VectorXd>(S.q + s * nq, nq);
        QD[s] = Eigen::Map<VectorXd>(S.qd + s * n, n);
        TAU[s] = Eigen::Map<VectorXd>(S.tau + s * n, n);
    }
    const VectorXd zero = VectorXd::Zero(n);

    // every contact active, in LOCAL_WORLD_ALIGNED as the generated lambda (base-frame axes)
    pinocchio::RigidConstraintModelVector models;
    pinocchio::RigidConstraintDataVector datas;
    int rows = 0;
    for (const Contact &c : contacts) {
        const pinocchio::Frame &frame = model.frames[c.frame];
        models.push_back(pinocchio::RigidConstraintModel(c.dimension == 3 ? pinocchio::CONTACT_3D : pinocchio::CONTACT_6D,
                                                         model, frame.parentJoint, frame.placement, LOCAL_WORLD_ALIGNED));
        datas.push_back(pinocchio::RigidConstraintData(models.back()));
        rows += c.dimension;
    }
    pinocchio::initConstraintDynamics(model, data, models, datas);
    pinocchio::ProximalSettings settings(1e-14, 1e-14, 0.0, 1);

    std::vector<pinocchio::Data::Matrix6x> Jf(k, pinocchio::Data::Matrix6x::Zero(6, n));
    pinocchio::Data::Matrix3x Jcom(3, n);
    MatrixXd Jc = MatrixXd::Zero(rows, n);
    pinocchio::Data::Matrix6x Jone = pinocchio::Data::Matrix6x::Zero(6, n);
    VectorXd gamma(rows), F(n), drive(n), dh(6), out;

    const auto drive_of = [&](int s) -> const VectorXd & {
        if (!friction.any) return TAU[s];
        friction.torque(QD[s], F);
        drive = TAU[s] - F;
        return drive;
    };
    const auto frame_jacobians = [&](int s) {
        pinocchio::computeJointJacobians(model, data, ARG(Q[s]));
        for (int f = 0; f < k; ++f) {
            Jf[f].setZero();
            pinocchio::getFrameJacobian(model, data, frames[f], LOCAL_WORLD_ALIGNED, Jf[f]);
        }
    };
    const auto constrained = [&](int s) -> const VectorXd & {
        return pinocchio::constraintDynamics(model, data, ARG(Q[s]), ARG(QD[s]), ARG(drive_of(s)), models, datas,
                                             settings);
    };
    // The KKT solve: Jc and its drift from the kinematics at qdd = 0, then H (crba) and h
    // (nonLinearEffects), and Pinocchio's KKT forwardDynamics on them.
    const auto kkt = [&](int s) -> const VectorXd & {
        pinocchio::forwardKinematics(model, kkt_data, ARG(Q[s]), ARG(QD[s]), ARG(zero));
        pinocchio::computeJointJacobians(model, kkt_data);
        int at = 0;
        for (const Contact &c : contacts) {
            Jone.setZero();
            pinocchio::getFrameJacobian(model, kkt_data, c.frame, LOCAL_WORLD_ALIGNED, Jone);
            Jc.middleRows(at, c.dimension) = Jone.topRows(c.dimension);
            const pinocchio::Motion a =
                pinocchio::getFrameClassicalAcceleration(model, kkt_data, c.frame, LOCAL_WORLD_ALIGNED);
            gamma.segment(at, 3) = a.linear();
            if (c.dimension == 6) gamma.segment(at + 3, 3) = a.angular();
            at += c.dimension;
        }
        pinocchio::crba(model, kkt_data, ARG(Q[s]));
        pinocchio::nonLinearEffects(model, kkt_data, ARG(Q[s]), ARG(QD[s]));
        return pinocchio::forwardDynamics(model, kkt_data, drive_of(s), Jc, gamma, 0.0);
    };

    if (o.values) {
        if (bench_wants(&o, "frame_placements")) {
            pinocchio::framesForwardKinematics(model, data, ARG(Q[0]));
            out.resize(12 * k);
            for (int f = 0; f < k; ++f) {
                const pinocchio::SE3 &X = data.oMf[frames[f]];
                for (int r = 0; r < 3; ++r) {
                    for (int col = 0; col < 3; ++col) out[12 * f + 4 * r + col] = X.rotation()(r, col);
                    out[12 * f + 4 * r + 3] = X.translation()[r];
                }
            }
            bench_print_vector(ENGINE, n, "frame_placements", out.data(), (int)out.size());
        }
        if (bench_wants(&o, "frame_jacobians")) {
            frame_jacobians(0);
            out.resize(6 * n * k);
            for (int f = 0; f < k; ++f)
                for (int r = 0; r < 6; ++r)
                    for (int col = 0; col < n; ++col) out[(f * 6 + r) * n + col] = Jf[f](r, col);
            bench_print_vector(ENGINE, n, "frame_jacobians", out.data(), (int)out.size());
        }
        if (bench_wants(&o, "frame_accelerations_drift")) {
            pinocchio::forwardKinematics(model, data, ARG(Q[0]), ARG(QD[0]), ARG(zero));
            out.resize(6 * k);
            for (int f = 0; f < k; ++f)
                out.segment(6 * f, 6) =
                    pinocchio::getFrameClassicalAcceleration(model, data, frames[f], LOCAL_WORLD_ALIGNED).toVector();
            bench_print_vector(ENGINE, n, "frame_accelerations_drift", out.data(), (int)out.size());
        }
        if (bench_wants(&o, "center_of_mass")) {
            Jcom = pinocchio::jacobianCenterOfMass(model, data, ARG(Q[0]), false);
            out.resize(3 + 3 * n);
            out.head(3) = data.com[0];
            for (int r = 0; r < 3; ++r)
                for (int col = 0; col < n; ++col) out[3 + r * n + col] = Jcom(r, col);
            bench_print_vector(ENGINE, n, "center_of_mass", out.data(), (int)out.size());
        }
        if (bench_wants(&o, "centroidal_momentum_matrix")) {
            const pinocchio::Data::Matrix6x &A = pinocchio::ccrba(model, data, ARG(Q[0]), ARG(QD[0]));
            out.resize(6 * n);
            for (int r = 0; r < 6; ++r)
                for (int col = 0; col < n; ++col) out[r * n + col] = A(r, col);
            bench_print_vector(ENGINE, n, "centroidal_momentum_matrix", out.data(), (int)out.size());
        }
        if (bench_wants(&o, "centroidal_momentum_drift")) {
            dh.noalias() = pinocchio::dccrba(model, data, ARG(Q[0]), ARG(QD[0])) * QD[0];
            bench_print_vector(ENGINE, n, "centroidal_momentum_drift", dh.data(), 6);
        }
        if (bench_wants(&o, "contact_dynamics")) {
            // constraintDynamics' qdd only: its lambda of a 6d contact is not in the generated
            // (and the KKT's) convention; the KKT's qdd and lambda both
            out = constrained(0);
            bench_print_vector(ENGINE, n, "contact_dynamics_qdd", out.data(), n);
            out.resize(n + rows);
            out.head(n) = kkt(0);
            out.tail(rows) = kkt_data.lambda_c;
            bench_print_vector(ENGINE, n, "contact_dynamics_kkt", out.data(), (int)out.size());
        }
    }

    auto placements = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) {
            pinocchio::framesForwardKinematics(model, data, ARG(Q[c & BENCH_MASK]));
            acc += data.oMf[frames[k - 1]].translation()[2];
        }
        bench_sink = acc;
    };
    auto jacobians = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) {
            frame_jacobians((int)(c & BENCH_MASK));
            acc += Jf[k - 1](0, n - 1);
        }
        bench_sink = acc;
    };
    auto drifts = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) {
            const long s = c & BENCH_MASK;
            pinocchio::forwardKinematics(model, data, ARG(Q[s]), ARG(QD[s]), ARG(zero));
            for (int f = 0; f < k; ++f)
                acc += pinocchio::getFrameClassicalAcceleration(model, data, frames[f], LOCAL_WORLD_ALIGNED).linear()[0];
        }
        bench_sink = acc;
    };
    auto com = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) {
            acc += pinocchio::jacobianCenterOfMass(model, data, ARG(Q[c & BENCH_MASK]), false)(0, n - 1);
            acc += data.com[0][2];
        }
        bench_sink = acc;
    };
    auto ag = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) {
            const long s = c & BENCH_MASK;
            acc += pinocchio::ccrba(model, data, ARG(Q[s]), ARG(QD[s]))(0, n - 1);
        }
        bench_sink = acc;
    };
    auto ag_drift = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) {
            const long s = c & BENCH_MASK;
            dh.noalias() = pinocchio::dccrba(model, data, ARG(Q[s]), ARG(QD[s])) * QD[s];
            acc += dh[5];
        }
        bench_sink = acc;
    };
    auto contact = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) acc += constrained((int)(c & BENCH_MASK))[n - 1];
        bench_sink = acc;
    };
    auto contact_kkt = [&](long count) {
        double acc = 0;
        for (long c = 0; c < count; ++c) acc += kkt((int)(c & BENCH_MASK))[n - 1];
        bench_sink = acc;
    };
    BENCH_TIME(o, ENGINE, n, "frame_placements", &trampoline<decltype(placements)>, &placements);
    BENCH_TIME(o, ENGINE, n, "frame_jacobians", &trampoline<decltype(jacobians)>, &jacobians);
    BENCH_TIME(o, ENGINE, n, "frame_accelerations_drift", &trampoline<decltype(drifts)>, &drifts);
    BENCH_TIME(o, ENGINE, n, "center_of_mass", &trampoline<decltype(com)>, &com);
    BENCH_TIME(o, ENGINE, n, "centroidal_momentum_matrix", &trampoline<decltype(ag)>, &ag);
    BENCH_TIME(o, ENGINE, n, "centroidal_momentum_drift", &trampoline<decltype(ag_drift)>, &ag_drift);
    if (bench_wants(&o, "contact_dynamics")) {
        bench_print(ENGINE, n, "contact_dynamics_constrained", bench_measure(&trampoline<decltype(contact)>, &contact,
                                                                              o.reps, o.target_ns));
        bench_print(ENGINE, n, "contact_dynamics_kkt", bench_measure(&trampoline<decltype(contact_kkt)>, &contact_kkt,
                                                                      o.reps, o.target_ns));
    }
    bench_free_states(&S);
    return 0;
}
