// pinocchio_model.h: the benchmark's model files as Pinocchio models, for pinocchio_bench.cpp
// and derivatives_pinocchio_bench.cpp (one reader for both; bench/run_bench.py writes them).
//
// MODEL is a text file: "n gx gy gz", then either n lines "length mass com inertia" of a planar
// arm (inertia about the centre of mass, z axis; the same numbers as
// generator/verification/engines/pinocchio_engine.py build_model(): JointModelRZ chain, Inertia(mass, lever
// (com,0,0), diag(i/2+1e-9, i/2+1e-9, i))), or "tree" and n joints (read_tree below): a
// serial chain, a branched tree, a floating base (a free flyer as joint 0). Its joint friction
// (Friction below) is what the generated inverse and forward dynamics include and Pinocchio's
// algorithms do not: the programs add it around rnea and aba, as the Python reference engine's
// callers do (generator/verification/engines friction_torque).
#ifndef BENCH_PINOCCHIO_MODEL_H
#define BENCH_PINOCCHIO_MODEL_H

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"

static const double UNUSED_AXIS_INERTIA = 1e-9;

// Joint friction per entry of v, F(v) = b v + fc sign(v) (fc tanh(v / eps) where eps > 0), and
// its diagonal derivative b + fc / eps (1 - tanh^2(v / eps)) (b for the exact sign). `any` is
// false for a model without friction: the programs then call Pinocchio alone.
struct Friction {
    Eigen::VectorXd b, fc, eps;
    bool any = false;

    void torque(const Eigen::VectorXd &v, Eigen::VectorXd &F) const
    {
        for (Eigen::Index i = 0; i < v.size(); ++i)
            F[i] = b[i] * v[i] + fc[i] * (eps[i] > 0 ? std::tanh(v[i] / eps[i]) : (double)((v[i] > 0) - (v[i] < 0)));
    }

    void derivative(const Eigen::VectorXd &v, Eigen::VectorXd &dF) const
    {
        for (Eigen::Index i = 0; i < v.size(); ++i) {
            const double t = eps[i] > 0 ? std::tanh(v[i] / eps[i]) : 0.0;
            dF[i] = b[i] + (eps[i] > 0 ? fc[i] / eps[i] * (1 - t * t) : 0.0);
        }
    }
};

static void bad(const char *what, int i, const char *path)
{
    std::fprintf(stderr, "bench: bad %s %d in %s\n", what, i, path);
    std::exit(2);
}

// Pinocchio's joint model `kind` names (its shortname(), as
// generator/verification/engines/pinocchio_engine.py's joint_model picks it for a ChainJoint):
// aligned (RX ... PZ) for a unit axis, unaligned otherwise, spherical and free flyer without one.
static pinocchio::JointIndex add_joint(pinocchio::Model &model, pinocchio::JointIndex parent, const std::string &kind,
                                       const Eigen::Vector3d &axis, const pinocchio::SE3 &placement, int i,
                                       const char *path)
{
    using namespace pinocchio;
    const std::string label = "joint" + std::to_string(i + 1);
    if (kind == "JointModelRX") return model.addJoint(parent, JointModelRX(), placement, label);
    if (kind == "JointModelRY") return model.addJoint(parent, JointModelRY(), placement, label);
    if (kind == "JointModelRZ") return model.addJoint(parent, JointModelRZ(), placement, label);
    if (kind == "JointModelPX") return model.addJoint(parent, JointModelPX(), placement, label);
    if (kind == "JointModelPY") return model.addJoint(parent, JointModelPY(), placement, label);
    if (kind == "JointModelPZ") return model.addJoint(parent, JointModelPZ(), placement, label);
    if (kind == "JointModelRevoluteUnaligned")
        return model.addJoint(parent, JointModelRevoluteUnaligned(axis), placement, label);
    if (kind == "JointModelPrismaticUnaligned")
        return model.addJoint(parent, JointModelPrismaticUnaligned(axis), placement, label);
    if (kind == "JointModelSpherical") return model.addJoint(parent, JointModelSpherical(), placement, label);
    if (kind == "JointModelFreeFlyer") return model.addJoint(parent, JointModelFreeFlyer(), placement, label);
    bad("joint type of joint", i + 1, path);
    return 0;
}

// A tree (a serial chain is one): per joint "KIND parent  ax ay az  R00..R22  tx ty tz  mass cx cy
// cz  ixx ixy ixz iyy iyz izz  armature  viscous coulomb smoothing", KIND Pinocchio's joint model (add_joint), parent the
// index of the joint it hangs on (-1: the base, or the world for a free flyer; parents come
// first), the placement in the parent body's frame and the inertia about the CoM, as
// Pinocchio's URDF parser builds them; the armature and friction on each of the joint's nv entries.
static void read_tree(FILE *f, int n, const char *path, pinocchio::Model &model, Friction &friction)
{
    std::vector<double> armature, b, fc, eps;
    for (int i = 0; i < n; ++i) {
        char kind[40];
        int parent;
        double v[29];
        if (std::fscanf(f, "%39s %d", kind, &parent) != 2 || parent < -1 || parent >= i) bad("joint", i + 1, path);
        for (double &x : v)
            if (std::fscanf(f, "%lf", &x) != 1) bad("joint", i + 1, path);
        const Eigen::Vector3d axis(v[0], v[1], v[2]);
        Eigen::Matrix3d R;
        R << v[3], v[4], v[5], v[6], v[7], v[8], v[9], v[10], v[11];
        const pinocchio::SE3 placement(R, Eigen::Vector3d(v[12], v[13], v[14]));
        const pinocchio::JointIndex id =
            add_joint(model, (pinocchio::JointIndex)(parent + 1), kind, axis, placement, i, path);
        Eigen::Matrix3d I;
        I << v[19], v[20], v[21], v[20], v[22], v[23], v[21], v[23], v[24];
        model.appendBodyToJoint(id, pinocchio::Inertia(v[15], Eigen::Vector3d(v[16], v[17], v[18]), I),
                                pinocchio::SE3::Identity());
        const size_t nv = (size_t)model.nvs[id];
        armature.insert(armature.end(), nv, v[25]);
        b.insert(b.end(), nv, v[26]);
        fc.insert(fc.end(), nv, v[27]);
        eps.insert(eps.end(), nv, v[28]);
        friction.any = friction.any || v[26] != 0 || v[27] != 0;
    }
    const auto vec = [](const std::vector<double> &x) {
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(x.data(), (Eigen::Index)x.size()));
    };
    model.armature = vec(armature);
    friction.b = vec(b);
    friction.fc = vec(fc);
    friction.eps = vec(eps);
}

// MODEL: "n gx gy gz", then n planar links "length mass com inertia", or "tree" and n joints;
// `friction`, if given, gets the joints' friction (none for a planar arm).
static pinocchio::Model read_model(const char *path, bool with_gravity, Friction *friction = nullptr)
{
    FILE *f = std::fopen(path, "r");
    if (!f) {
        std::fprintf(stderr, "bench: cannot open %s\n", path);
        std::exit(2);
    }
    int n = 0;
    double g[3];
    if (std::fscanf(f, "%d %lf %lf %lf", &n, &g[0], &g[1], &g[2]) != 4 || n < 1) {
        std::fprintf(stderr, "bench: bad header in %s\n", path);
        std::exit(2);
    }
    pinocchio::Model model;
    char kind[8] = "";
    long at = std::ftell(f);
    Friction read;
    if (std::fscanf(f, "%7s", kind) == 1 && std::string(kind) == "tree") {
        read_tree(f, n, path, model, read);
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
        model.armature = Eigen::VectorXd::Zero(model.nv);
        read.b = read.fc = read.eps = Eigen::VectorXd::Zero(model.nv);
    }
    std::fclose(f);
    if (friction) *friction = read;
    model.gravity = pinocchio::Motion(with_gravity ? Eigen::Vector3d(g[0], g[1], g[2])
                                                   : Eigen::Vector3d::Zero(),
                                      Eigen::Vector3d::Zero());
    return model;
}

#endif
