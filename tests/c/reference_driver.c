/*
 * Test driver: evaluates a generated model on states read from stdin, for runs under
 * sanitizers where the library cannot be loaded into Python. Build with
 *   -DPREFIX=planar7 -DNDOF=7 -include planar7.h
 * Input: lines of 4*NDOF numbers (q, qd, qdd, tau). Output per line: H (NDOF^2), c, G,
 * inverse dynamics, forward-dynamics status, forward dynamics (NDOF each), %.17g.
 */
#include <stdio.h>

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define FN(name) CAT(PREFIX, name)
typedef CAT(PREFIX, real) real;

static void print_all(const real *x, int count)
{
    int i;
    for (i = 0; i < count; ++i) {
        printf(" %.17g", (double)x[i]);
    }
}

int main(void)
{
    real q[NDOF], qd[NDOF], qdd[NDOF], tau[NDOF];
    real H[NDOF * NDOF], c[NDOF], G[NDOF], id[NDOF], fd[NDOF];
    for (;;) {
        int i, status;
        for (i = 0; i < 4 * NDOF; ++i) {
            double v;
            real *dst = i < NDOF ? &q[i] : i < 2 * NDOF ? &qd[i - NDOF]
                      : i < 3 * NDOF ? &qdd[i - 2 * NDOF] : &tau[i - 3 * NDOF];
            if (scanf("%lf", &v) != 1) {
                return i == 0 ? 0 : 1;
            }
            *dst = (real)v;
        }
        FN(mass_matrix)(q, H);
        FN(coriolis)(q, qd, c);
        FN(gravity)(q, G);
        FN(inverse_dynamics)(q, qd, qdd, id);
        status = FN(forward_dynamics)(q, qd, tau, fd);
        print_all(H, NDOF * NDOF);
        print_all(c, NDOF);
        print_all(G, NDOF);
        print_all(id, NDOF);
        printf(" %d", status);
        print_all(fd, NDOF);
        putchar('\n');
    }
}
