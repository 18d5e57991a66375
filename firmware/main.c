/* Self-test image for QEMU's mps2-an386 (Cortex-M4F): runs <prefix>_selftest() of every
 * model linked in, measures the stack each generated entry point uses (the free stack is
 * painted and the high-water mark read back, so libm and the callback are included; each is
 * run at ordinary angles and at |q| ~ 1e3 rad (lengths stay ordinary), where libm's sinf/cosf
 * take their slow, deeper argument reduction: both figures are printed), prints
 * one line per model through semihosting and exits with the number of failing models.
 *
 * fw_models.h, written by `robot-codegen firmware test`, includes each model's
 * <prefix>.h and <prefix>_selftest.h, defines FW_MODELS(X) as X(prefix, PREFIX) ... and each
 * model's q layout: PREFIX_FW_NQ entries, its quaternions (normalised here) from the indices
 * of PREFIX_FW_QUATERNIONS, and PREFIX_FW_ANGLES (1 for an angle: only those are made large).
 * This harness is not generated code: unlike the firmware set it may keep static state. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "fw_models.h"
#include "semihost.h"

#define PAINT 0xA5A5A5A5u
#define PAINT_MARGIN 16u        /* bytes left unpainted just below the measuring frame */

extern uint32_t _sstack;

static inline uint32_t current_sp(void)
{
    uint32_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    return sp;
}

/* Bytes of stack fn() used below the caller's stack pointer (its return value in *result). */
__attribute__((noinline)) static uint32_t stack_used(int (*fn)(void), int *result)
{
    const uint32_t sp = current_sp();
    uint32_t *p;
    uint32_t *const top = (uint32_t *)(sp - PAINT_MARGIN);
    for (p = &_sstack; p < top; ++p) {
        *p = PAINT;
    }
    *result = fn();
    for (p = &_sstack; p < top && *p == PAINT; ++p) {
    }
    return sp - (uint32_t)(uintptr_t)p;
}

static void report(const char *key, long value)
{
    semihost_write(" ");
    semihost_write(key);
    semihost_write("=");
    semihost_write_int(value);
}

#define DEFINE_MODEL(p, P)                                                                      \
    static p##_real p##_q[P##_FW_NQ], p##_qd[P##_NDOF], p##_tau[P##_NDOF], p##_qdd[P##_NDOF];   \
    static const int p##_quaternions[] = { P##_FW_QUATERNIONS };                                \
    static const unsigned char p##_angles[P##_FW_NQ] = { P##_FW_ANGLES };                       \
    static p##_real p##_worst;                                                                  \
    static void p##_torque(p##_real t, const p##_real q[P##_NDOF], const p##_real qd[P##_NDOF], \
                           void *ctx, p##_real tau[P##_NDOF])                                   \
    {                                                                                           \
        int i;                                                                                  \
        (void)ctx;                                                                              \
        for (i = 0; i < P##_NDOF; ++i) {                                                        \
            tau[i] = (p##_real)20 * t - q[i] - qd[i];                                           \
        }                                                                                       \
    }                                                                                           \
    static void p##_state(p##_real angle_scale)                                                 \
    {                                                                                           \
        int i, j;                                                                               \
        for (i = 0; i < P##_FW_NQ; ++i) {                                                       \
            p##_q[i] = (p##_real)0.25 * (p##_real)(i + 1) * (p##_angles[i] ? angle_scale : 1);  \
        }                                                                                       \
        for (j = 0; p##_quaternions[j] >= 0; ++j) { /* the entry points refuse others */        \
            p##_real *quaternion = p##_q + p##_quaternions[j], norm = (p##_real)0;              \
            for (i = 0; i < 4; ++i) {                                                           \
                norm += quaternion[i] * quaternion[i];                                          \
            }                                                                                   \
            norm = sqrtf(norm);                                                                 \
            for (i = 0; i < 4; ++i) {                                                           \
                quaternion[i] /= norm;                                                          \
            }                                                                                   \
        }                                                                                       \
        for (i = 0; i < P##_NDOF; ++i) {                                                        \
            p##_qd[i] = (p##_real)0.5 - (p##_real)0.1 * (p##_real)i;                            \
            p##_tau[i] = (p##_real)20;                                                          \
        }                                                                                       \
    }                                                                                           \
    static int p##_run_fd(void) { return p##_forward_dynamics(p##_q, p##_qd, p##_tau, p##_qdd); } \
    static int p##_run_rk4(void)                                                                \
    {                                                                                           \
        return p##_rk4_step((p##_real)0, (p##_real)0.001, p##_q, p##_qd, p##_torque, NULL);     \
    }                                                                                           \
    static int p##_run_selftest(void) { return p##_selftest_worst(&p##_worst); }                \
    static int p##_test(void)                                                                   \
    {                                                                                           \
        int status = 0, fd_status = 0, rk4_status = 0, run;                                     \
        uint32_t fd_stack[2], rk4_stack[2], selftest_stack;                                     \
        for (run = 0; run < 2; ++run) {                                                         \
            int fd_run = 0, rk4_run = 0;                                                        \
            p##_state(run == 0 ? (p##_real)1 : (p##_real)4000);                                 \
            fd_stack[run] = stack_used(p##_run_fd, &fd_run);                                    \
            rk4_stack[run] = stack_used(p##_run_rk4, &rk4_run);                                 \
            fd_status |= fd_run;                                                                \
            rk4_status |= rk4_run;                                                              \
        }                                                                                       \
        selftest_stack = stack_used(p##_run_selftest, &status);                                 \
        semihost_write(#p);                                                                     \
        report("selftest", status);                                                             \
        report("checks", (long)P##_SELFTEST_STATES * P##_SELFTEST_CHECKS_PER_STATE);           \
        report("worst_of_tolerance_ppm", (long)(p##_worst * (p##_real)1000000));                \
        report("fd_status", fd_status);                                                         \
        report("rk4_status", rk4_status);                                                       \
        report("stack_forward_dynamics", (long)fd_stack[0]);                                    \
        report("stack_rk4_step", (long)rk4_stack[0]);                                           \
        report("stack_forward_dynamics_large_angles", (long)fd_stack[1]);                       \
        report("stack_rk4_step_large_angles", (long)rk4_stack[1]);                              \
        report("stack_selftest", (long)selftest_stack);                                         \
        semihost_write(status == 0 && fd_status == 0 && rk4_status == 0 ? " PASS\n" : " FAIL\n"); \
        return status == 0 && fd_status == 0 && rk4_status == 0 ? 0 : 1;                       \
    }

FW_MODELS(DEFINE_MODEL)

#define RUN_MODEL(p, P) failures += p##_test();

int main(void)
{
    int failures = 0;
    semihost_write("self-test on " FW_TARGET "\n");
    semihost_write("worst_of_tolerance_ppm: the worst check's error as parts per million of its "
                   "tolerance (1000000 = at the tolerance), not of the value\n");
    FW_MODELS(RUN_MODEL)
    semihost_write(failures == 0 ? "RESULT PASS\n" : "RESULT FAIL\n");
    return failures;
}
