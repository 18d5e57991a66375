/*
 * Test driver for the shared entry points (templates/shared.j2): <prefix>_dynamics against
 * <prefix>_mass_matrix, <prefix>_coriolis and <prefix>_gravity, bit for bit. Build with
 *   -DPREFIX=planar7 -DHEADER='"planar7.h"' [-DRUNTIME]
 * and link the generated source. Reads q then qd (2n values, %la) per line until EOF and
 * prints, per state, "same" when every output is bit for bit the same, else the largest
 * |difference| / max(1, |value|).
 */
#include HEADER
#include <stdio.h>
#include <math.h>
#include <string.h>

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)
#define N NDOF
#ifdef RUNTIME
#define P &params,
#else
#define P
#endif

int main(void)
{
    CAT(PREFIX, real) q[N], qd[N], H1[N * N], H2[N * N], c1[N], c2[N], G1[N], G2[N];
    int i;
#ifdef RUNTIME
    CAT(PREFIX, params) params;
    CAT(PREFIX, default_params)(&params);
#endif
    for (;;) {
        double x;
        for (i = 0; i < 2 * N; ++i) {
            if (scanf("%la", &x) != 1) return 0;
            if (i < N) q[i] = (CAT(PREFIX, real))x; else qd[i - N] = (CAT(PREFIX, real))x;
        }
        CAT(PREFIX, mass_matrix)(P q, H1);
        CAT(PREFIX, coriolis)(P q, qd, c1);
        CAT(PREFIX, gravity)(P q, G1);
        CAT(PREFIX, dynamics)(P q, qd, H2, c2, G2);
        if (!memcmp(H1, H2, sizeof H1) && !memcmp(c1, c2, sizeof c1) && !memcmp(G1, G2, sizeof G1)) {
            printf("same\n");
        } else {
            double worst = 0;
            for (i = 0; i < N * N; ++i) worst = fmax(worst, fabs((double)H1[i] - (double)H2[i]) / fmax(1, fabs((double)H1[i])));
            for (i = 0; i < N; ++i) worst = fmax(worst, fabs((double)c1[i] - (double)c2[i]) / fmax(1, fabs((double)c1[i])));
            for (i = 0; i < N; ++i) worst = fmax(worst, fabs((double)G1[i] - (double)G2[i]) / fmax(1, fabs((double)G1[i])));
            printf("%.3g\n", worst);
        }
    }
}
