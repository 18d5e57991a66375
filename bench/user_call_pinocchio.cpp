// user_call_pinocchio.cpp: Pinocchio as a user calls it (bench/user_call.py), the same loops
// and clocks as user_call.c (user_call.h): aba, rnea, crba and computeRNEADerivatives on the
// model file bench/pinocchio_model.h reads (the ChainModel the C is generated from), Data and
// the work vectors allocated once, one state at a time. Built header-only with the
// flag set, or with -DUSER_PIN_SO against the wheel's libpinocchio_default.so (arguments as
// Eigen::Ref<const VectorXd>, which resolve to its precompiled instantiations; no -m flags).
// Usage: user_call_pinocchio MODEL [user_call.c's options].
#include "pinocchio/multibody.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/algorithm/rnea-derivatives.hpp"

#include "pinocchio_model.h"

using Eigen::VectorXd;

#ifdef USER_PIN_SO
static const char *ENGINE = "pinocchio_so";
#define ARG(x) Eigen::Ref<const VectorXd>(x)
#else
static const char *ENGINE = "pinocchio";
#define ARG(x) (x)
#endif

static const pinocchio::Model *model;
static pinocchio::Data *data;
static const Friction *friction;
static VectorXd Q, V, X, F, T;   // the work vectors (q, qd, x), friction and torque

static double user_call(int fn);
#include "user_call.h"

// With the model's joint friction as the generated functions have it (pinocchio_bench.cpp's
// Dynamics, derivatives_pinocchio_bench.cpp's Derivatives): rnea + F(v), aba(q, v, tau - F(v)),
// dtau/dv + dF/dv.
static double user_call(int fn)
{
    const int n = model->nv;
    switch (fn) {
    case USER_FD:
        friction->torque(V, F);
        T = X - F;
        return pinocchio::aba(*model, *data, ARG(Q), ARG(V), ARG(T))[n - 1];
    case USER_ID:
        pinocchio::rnea(*model, *data, ARG(Q), ARG(V), ARG(X));
        friction->torque(V, F);
        data->tau += F;
        return data->tau[n - 1];
    case USER_H:
        return pinocchio::crba(*model, *data, ARG(Q))(0, n - 1);
    default:
        pinocchio::computeRNEADerivatives(*model, *data, ARG(Q), ARG(V), ARG(X));
        friction->derivative(V, F);
        data->dtau_dv.diagonal() += F;
        return data->dtau_dq(n - 1, n - 1);
    }
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s MODEL [options]\n", argv[0]);
        return 2;
    }
    Friction f;
    const pinocchio::Model m = read_model(argv[1], true, &f);
    if (m.nq != m.nv || m.nv > USER_MAX_N) {
        std::fprintf(stderr, "%s: %s has quaternions or more than %d joints\n", argv[0], argv[1], USER_MAX_N);
        return 2;
    }
    pinocchio::Data d(m);
    model = &m;
    data = &d;
    friction = &f;
    for (VectorXd *w : {&Q, &V, &X, &F, &T}) w->setZero(m.nv);
    user_options o = user_parse(argc, argv, 2);
    user_measure(&o, ENGINE, m.nv, Q.data(), V.data(), X.data());
    return 0;
}
