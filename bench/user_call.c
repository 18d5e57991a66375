/*
 * user_call.c: the generated C as a user calls it (bench/user_call.py): the model's .c
 * compiled on its own (`gcc -O2 -c panda.c`), this file linked to it (no LTO), the documented
 * API, one state at a time (user_call.h's loops and clocks). Compiled with
 * -DUSER_PREFIX=panda -DUSER_HEADER='"panda.h"' -DUSER_NDOF=PANDA_NDOF; -DUSER_SAME_TU
 * includes the model's .c instead (USER_SOURCE), to measure what cross-file inlining would
 * change. Usage: user_call [--fn NAME] [--loop independent|chain] [--timer block|call]
 * [--states pool|walk] [--evict KIB] [--calls C] [--reps R].
 */
#define _POSIX_C_SOURCE 200809L
#ifdef USER_SAME_TU
#include USER_SOURCE
#else
#include USER_HEADER
#endif

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)
#define F(name) CAT(USER_PREFIX, CAT(_, name))
#define N USER_NDOF

static double user_call(int fn);
#include "user_call.h"

static double q[N], qd[N], x[N];

static double user_call(int fn)
{
    static double out[N * N], out2[N * N];
    switch (fn) {
    case USER_FD:
        return F(forward_dynamics)(q, qd, x, out) + out[N - 1];
    case USER_ID:
        F(inverse_dynamics)(q, qd, x, out);
        return out[N - 1];
    case USER_H:
        F(mass_matrix)(q, out);
        return out[N - 1];
    default:
        return F(inverse_dynamics_derivatives)(q, qd, x, out, out2) + out[N * N - 1];
    }
}

int main(int argc, char **argv)
{
    user_options o = user_parse(argc, argv, 1);
    user_measure(&o, "generated", N, q, qd, x);
    return 0;
}
