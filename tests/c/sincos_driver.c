/*
 * Test driver for the generated inline sin/cos (templates/trig.j2): includes a generated
 * source whole, so its static <prefix>_sincos_n is reachable. Build with
 *   -DPREFIX=planar1 -DSOURCE='"planar1.c"' [-DBLOCK=7]
 * Reads one x per line (%la), prints "sin cos" per line (%a, exact). Without BLOCK every
 * angle goes through <prefix>_sincos_n alone (a block of one, as in the float build's
 * prologues); with BLOCK=m, m angles at a time go through
 * <prefix>_sincos_n(x, m, s, c) with m a compile-time constant, as in the generated
 * functions' prologues (the vectorised loop; a short last block is padded with zeros).
 */
#include SOURCE
#include <stdio.h>

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)

int main(void)
{
    double x;
#ifdef BLOCK
    CAT(PREFIX, real) xs[BLOCK], s[BLOCK], c[BLOCK];
    int i, m = 0, more = 1;
    while (more) {
        more = scanf("%la", &x) == 1;
        if (more) xs[m++] = (CAT(PREFIX, real))x;
        if (m == BLOCK || (!more && m > 0)) {
            int used = m;
            for (; m < BLOCK; ++m) xs[m] = 0;
            CAT(PREFIX, sincos_n)(xs, BLOCK, s, c);
            for (i = 0; i < used; ++i) printf("%a %a\n", (double)s[i], (double)c[i]);
            m = 0;
        }
    }
#else
    while (scanf("%la", &x) == 1) {
        CAT(PREFIX, real) xr = (CAT(PREFIX, real))x, s, c;
        CAT(PREFIX, sincos_n)(&xr, 1, &s, &c);
        printf("%a %a\n", (double)s, (double)c);
    }
#endif
    return 0;
}
