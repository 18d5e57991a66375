/*
 * Test driver for the generated inline sin/cos (templates/trig.j2): includes a generated
 * source whole, so its static <prefix>_sincos is reachable. Build with
 *   -DPREFIX=planar1 -DSOURCE='"planar1.c"'
 * Reads one x per line (%la), prints "sin cos" per line (%a, exact).
 */
#include SOURCE
#include <stdio.h>

#define CAT_(a, b) a##_##b
#define CAT(a, b) CAT_(a, b)

int main(void)
{
    double x;
    while (scanf("%la", &x) == 1) {
        CAT(PREFIX, real) s, c;
        CAT(PREFIX, sincos)((CAT(PREFIX, real))x, &s, &c);
        printf("%a %a\n", (double)s, (double)c);
    }
    return 0;
}
