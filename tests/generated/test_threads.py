"""The threaded shim <name>_parallel.c (generator/emission/parallel.py): every threaded
batch is the one-thread call's bit for bit (status included) for 1, 2 and 3 threads and more
threads than states, on counts no thread count or lane count divides, with failing states
among ordinary ones, over the vector kernels and over the scalar loops; a rollout is repeated
rk4_step (rk4_step_linearized) calls bit for bit and Pinocchio's RK4 to rounding; a rollout
with a NaN torque fails alone, at its step, with its status; the shim is clean under
ThreadSanitizer and ASan/UBSan. A model with quaternions in q (a free and a ball joint: q of nq,
qd and tau of nv) has the same guarantees, its rollouts' quaternions unit."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from conftest import random_model, rk4_step, with_joint_models
from floating_models import BALL_TREE, random_configuration
from generator.cli import main
from generator.emission.api import STATUS_NOT_FINITE, STATUS_OK
from generator.emission.batch import render_batch
from generator.emission.options import GenerationOptions
from generator.emission.output import write_files
from generator.emission.parallel import LINK_FLAGS, render_parallel
from generator.emission.render import generate
from generator.emission.simd import render_simd
from generator.model.joint_types import joint_type
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.runtime.build import compile_c
from generator.runtime.compiled import StatusError
from generator.runtime.library import compile_model, describe
from generator.verification.engines import PinocchioArm

COUNT = 29          # states: no thread count (2, 3) nor lane count divides it

CASES = [   # (model, options, lanes): over the vector kernels, and over the scalar loops
    (uniform_model(4), GenerationOptions(), 4),
    (with_joint_models(random_model(3, seed=2), 1, True), GenerationOptions(params="runtime"), 0),
    (uniform_model(2), GenerationOptions(precision="float", params="runtime"), 8),
]
IDS = ["planar4-simd4", "rand3-runtime-scalar", "planar2-float-runtime-simd8"]


def bits(x):
    """x's bytes per entry (NaN payloads included: a NaN output of the same arithmetic is the same NaN)."""
    x = np.asarray(x)
    return x.view(np.uint8) if x.dtype.kind == "f" else x


def inputs(model, precision: str, seed: int = 0):
    """{q, qd, qdd, tau} of COUNT states, with NaN, inf and overflowing states among them (q of
    nq entries, its quaternions unit, the others of n)."""
    rng = np.random.default_rng(seed)
    n = model.nv
    q, qd, qdd = (rng.uniform(-3, 3, (COUNT, n)) for _ in range(3))
    if model.nq != n:
        q = np.array([random_configuration(model, rng) for _ in range(COUNT)])
    huge = 1e160 if precision == "double" else 1e20          # its square overflows
    q[1, 0], qd[10, n - 1], qd[17, 0], q[COUNT - 1, 0] = np.nan, np.inf, huge, np.nan
    return {"q": q, "qd": qd, "qdd": qdd, "tau": 10 * qdd}


@pytest.fixture(scope="module")
def ball_tree(tmp_path_factory):
    """A free torso, a ball shoulder, a hinge and a slide (nq 13, nv 11) over the vector
    kernels of 4 lanes."""
    path = tmp_path_factory.mktemp("balltree") / "balltree.xml"
    path.write_text(BALL_TREE)
    model = load_any_model(path)
    arm = compile_model(model, path.parent, lanes=4)
    assert (arm.nq, arm.n) == (13, 11) and arm.has_threads and arm.simd_lanes == 4
    return model, arm


def assert_threads_are_one_thread(arm, values):
    """Every threaded batch of `values` is the one-thread call's, bit for bit."""
    for f in arm.signatures:
        args = [values[a.name] for a in f.args if a.const and not a.is_params]
        call = getattr(arm, f"{f.name}_status", None) or getattr(arm, f.name)
        one = call(*args)
        one = one if isinstance(one, tuple) else (one,)
        if f.returns.value == "int":
            assert np.any(one[-1] == STATUS_NOT_FINITE) and np.any(one[-1] == STATUS_OK), f.name
        for threads in (2, 3, 64):
            several = call(*args, threads=threads)
            several = several if isinstance(several, tuple) else (several,)
            for a, b in zip(one, several):
                assert np.array_equal(bits(a), bits(b)), (f.name, threads)


@pytest.mark.parametrize("model,options,lanes", CASES, ids=IDS)
def test_threaded_batches_are_the_one_thread_call(tmp_path, model, options, lanes):
    arm = compile_model(model, tmp_path, options, lanes=lanes)
    assert arm.has_threads and arm.simd_lanes == lanes
    values = inputs(arm.model, options.precision)
    assert_threads_are_one_thread(arm, values)
    with pytest.raises(ValueError, match="threads must be a whole number >= 1"):
        arm.mass_matrix(values["q"], threads=0)


def test_threads_refuse_the_scalar_switch_of_a_vector_library(tmp_path):
    arm = compile_model(uniform_model(2), tmp_path, lanes=2)
    arm.use_simd = False
    with pytest.raises(ValueError, match="threaded batches run the library's vector shim"):
        arm.mass_matrix(np.zeros((3, 2)), threads=2)


def tau_sequences(n: int, rollouts: int, steps: int, seed: int = 1):
    return np.random.default_rng(seed).uniform(-5, 5, (rollouts, steps, n))


def test_threaded_batches_of_a_floating_model_are_the_one_thread_call(ball_tree):
    model, arm = ball_tree
    assert_threads_are_one_thread(arm, inputs(model, "double"))


@pytest.mark.parametrize("model,options,lanes", CASES, ids=IDS)
def test_a_rollout_is_repeated_rk4_steps(tmp_path, model, options, lanes):
    arm = compile_model(model, tmp_path, options, lanes=lanes)
    rng = np.random.default_rng(3)
    q0 = rng.uniform(-2, 2, (5, model.n))
    assert_rollouts_are_repeated_rk4_steps(arm, q0, rng.uniform(-1, 1, (5, model.n)))


def test_a_floating_rollout_is_repeated_rk4_steps_on_the_manifold(ball_tree):
    """q0 of nq entries: the rollouts step through rk4_step (on the manifold), their
    quaternions stay unit."""
    model, arm = ball_tree
    rng = np.random.default_rng(3)
    q0 = np.array([random_configuration(model, rng) for _ in range(5)])
    q, _ = assert_rollouts_are_repeated_rk4_steps(arm, q0, rng.uniform(-1, 1, (5, model.nv)))
    kinds = [(a, joint_type(j)) for a, j in zip(model.idx_q, model.joints)]
    quaternions = [a + k.nq - 4 for a, k in kinds if k.nq != k.nv]      # the free joint's, the ball's
    assert len(quaternions) == 2
    for a in quaternions:
        assert np.abs(np.linalg.norm(q[..., a:a + 4], axis=-1) - 1).max() < 1e-14


def assert_rollouts_are_repeated_rk4_steps(arm, q0, qd0):
    """Without linearize: rk4_step under the held torque, bit for bit; with it: repeated
    rk4_step_linearized calls, bit for bit, A and B included; either way for any threads.
    Returns the rollouts' (q, qd)."""
    nq, n, (rollouts, steps), h = arm.nq, arm.n, (len(q0), 12), 2e-3
    tau = tau_sequences(n, rollouts, steps)
    q, qd = arm.rollout(q0, qd0, tau, h)
    assert q.shape == (rollouts, steps + 1, nq) and qd.shape == (rollouts, steps + 1, n)
    lq, lqd, A, B = arm.rollout(q0, qd0, tau, h, linearize=True)
    assert A.shape == (rollouts, steps, 2 * n, 2 * n) and B.shape == (rollouts, steps, 2 * n, n)
    for k in range(rollouts):
        x, y = q0[k], qd0[k]
        for s in range(steps):
            step = rk4_step(arm, h, q[k, s], qd[k, s], tau[k, s])
            assert np.array_equal(bits(step), bits(np.concatenate([q[k, s + 1], qd[k, s + 1]]))), (k, s)
            x, y, a, b = arm.rk4_step_linearized(0.0, h, x, y, tau[k, s])
            assert np.array_equal(bits(np.concatenate([x, y])), bits(np.concatenate([lq[k, s + 1], lqd[k, s + 1]])))
            assert np.array_equal(bits(a), bits(A[k, s])) and np.array_equal(bits(b), bits(B[k, s])), (k, s)
    for threads in (2, 3, 8):
        for one, several in zip((q, qd), arm.rollout(q0, qd0, tau, h, threads=threads)):
            assert np.array_equal(bits(one), bits(several)), threads
        for one, several in zip((lq, lqd, A, B), arm.rollout(q0, qd0, tau, h, threads=threads, linearize=True)):
            assert np.array_equal(bits(one), bits(several)), threads
    # one rollout without the K axis is row 0 of the batch; no steps: the initial states
    single = arm.rollout(q0[0], qd0[0], tau[0], h)
    assert all(np.array_equal(bits(a), bits(b[0])) for a, b in zip(single, (q, qd)))
    none = arm.rollout(q0, qd0, tau[:, :0], h, threads=2)
    assert all(np.array_equal(bits(a), bits(b[:, :1])) for a, b in zip(none, (q, qd)))
    return q, qd


def test_a_rollout_is_pinocchios_rk4(tmp_path):
    """Held constant torques: each rollout's trajectory is Pinocchio's RK4 of the same steps."""
    model = with_joint_models(random_model(3, seed=4), 2, True)
    arm = compile_model(model, tmp_path, lanes=0)
    ref = PinocchioArm(model)
    rng = np.random.default_rng(5)
    rollouts, steps, h = 3, 50, 1e-3
    q0, qd0, torque = (rng.uniform(-2, 2, (rollouts, 3)) for _ in range(3))
    q, qd = arm.rollout(q0, qd0, np.repeat(torque[:, None, :], steps, axis=1), h, threads=2)
    for k in range(rollouts):
        _, rq, rqd = ref.simulate(steps * h, h, lambda t, x, y, tau=torque[k]: tau, q0[k], qd0[k])
        assert np.abs(q[k] - rq).max() < 1e-11 and np.abs(qd[k] - rqd).max() < 1e-9, k


@pytest.mark.parametrize("linearize", [False, True])
def test_a_failing_rollout_stops_alone(tmp_path, linearize):
    arm = compile_model(uniform_model(3), tmp_path, lanes=4)
    rollouts, steps, h = 7, 10, 1e-3
    rng = np.random.default_rng(6)
    q0, qd0 = rng.uniform(-2, 2, (rollouts, 3)), rng.uniform(-1, 1, (rollouts, 3))
    tau = tau_sequences(3, rollouts, steps)
    clean = arm.rollout(q0, qd0, tau, h, linearize=linearize)
    tau[4, 6, 1] = np.nan
    *outputs, status, completed = arm.rollout_status(q0, qd0, tau, h, threads=3, linearize=linearize)
    assert list(status) == [STATUS_OK] * 4 + [STATUS_NOT_FINITE] + [STATUS_OK] * 2
    assert list(completed) == [steps] * 4 + [6] + [steps] * 2
    others = np.arange(rollouts) != 4
    for a, b in zip(clean, outputs):
        assert np.array_equal(bits(a[others]), bits(b[others]))
        assert np.array_equal(bits(a[4, :6]), bits(b[4, :6]))     # the steps before the failure
    for x in outputs[:2]:
        assert np.isnan(x[4, 7:]).all() and np.isfinite(x[4, :7]).all()   # rows up to 6 are its states
    for x in outputs[2:]:
        assert np.isnan(x[4, 6:]).all()
    with pytest.raises(StatusError, match="1 of 7 states") as raised:
        arm.rollout(q0, qd0, tau, h, threads=2, linearize=linearize)
    assert list(raised.value.status) == list(status)


SANITIZERS = {"thread": ("-fsanitize=thread", "-g"),
              "address,undefined": ("-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                                    "-fno-omit-frame-pointer", "-g")}

DRIVER = """\
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "{p}.h"
int {p}_forward_dynamics_batch(int, const double *, const double *, const double *, double *, int *);
int {p}_forward_dynamics_parallel(int, int, const double *, const double *, const double *, double *, int *);
void {p}_mass_matrix_parallel(int, int, const double *, double *);
int {p}_rollout_batch(int, int, int, double, const double *, const double *, const double *, double *,
                      double *, double *, int *, int *);
#define COUNT {count}
#define N {n}
#define STEPS 6
int main(void)
{{
    static double q[COUNT * N], qd[COUNT * N], tau[COUNT * STEPS * N], one[COUNT * N], several[COUNT * N];
    static double H[COUNT * N * N], states[COUNT * (STEPS + 1) * 2 * N];
    static double A[COUNT * STEPS * 4 * N * N], B[COUNT * STEPS * 2 * N * N];
    static int s1[COUNT], s2[COUNT], completed[COUNT];
    int k, bad = 0, threads;
    for (k = 0; k < COUNT * N; ++k) {{ q[k] = sin(k); qd[k] = cos(3.0 * k); }}
    for (k = 0; k < COUNT * STEPS * N; ++k) tau[k] = 2.0 * sin(0.7 * k);
    q[5] = NAN;
    {p}_forward_dynamics_batch(COUNT, q, qd, qd, one, s1);
    for (threads = 0; threads <= 5; ++threads) {{
        bad += {p}_forward_dynamics_parallel(threads, COUNT, q, qd, qd, several, s2) != 1;
        for (k = 0; k < COUNT * N; ++k) bad += s1[k / N] == 0 && memcmp(&one[k], &several[k], sizeof one[k]) != 0;
        for (k = 0; k < COUNT; ++k) bad += s1[k] != s2[k];
        {p}_mass_matrix_parallel(threads, COUNT, q, H);
        bad += {p}_rollout_batch(threads, COUNT, STEPS, 1e-3, q, qd, tau, states, NULL, NULL, s2, completed) != 1;
        bad += {p}_rollout_batch(threads, COUNT, STEPS, 1e-3, q, qd, tau, states, A, B, s2, completed) != 1;
        bad += {p}_rollout_batch(threads, 0, STEPS, 1e-3, q, qd, tau, states, A, B, s2, completed) != 0;
    }}
    printf("%d\\n", bad);
    return bad != 0;
}}
"""


@pytest.mark.parametrize("sanitizer", SANITIZERS)
def test_the_shim_under_sanitizers(tmp_path, sanitizer):
    """Threaded batches and rollouts (thread counts 0 to 5, a NaN state among them) in a C
    program built with -fsanitize=thread, and with address,undefined: no report, the
    threaded results the one-thread loop's."""
    model = uniform_model(3)
    generated = generate(model)
    paths = generated.write(tmp_path)
    shims = write_files({**render_batch(generated, describe(generated)), **render_simd(generated, 2),
                         **render_parallel(generated, 2)}, tmp_path)
    driver = tmp_path / "driver.c"
    driver.write_text(DRIVER.format(p=model.name, count=COUNT, n=model.n))
    source = next(p for p in paths if p.name == f"{model.name}.c")
    exe = compile_c([source, *shims, driver], tmp_path / "driver", optimise="-O1", extra_flags=(*SANITIZERS[sanitizer], *LINK_FLAGS))
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and run.stdout == "0\n" and "Sanitizer" not in run.stderr, run.stdout + run.stderr


def test_generate_writes_the_threaded_shim_for_c_callers(tmp_path, capsys):
    """generate --lanes W --threads: <name>.c, <name>_simd.c and <name>_parallel.c build alone
    into a C program (no batch shim, no Python) whose threaded forward dynamics is the scalar
    function's; --threads without --lanes is refused in one line."""
    assert main(["generate", "--links", "2", "--threads", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--threads needs --lanes" in err
    assert main(["generate", "--links", "2", "--lanes", "2", "--threads", "--out", str(tmp_path)]) == 0
    driver = tmp_path / "driver.c"
    driver.write_text("""\
#include <stdio.h>
#include <string.h>
#include "planar2.h"
int planar2_forward_dynamics_parallel(int, int, const double *, const double *, const double *, double *, int *);
int planar2_rollout_batch(int, int, int, double, const double *, const double *, const double *, double *,
                          double *, double *, int *, int *);
int main(void)
{
    double q[10], qd[10], tau[10], qdd[10], one[2], states[5 * 2 * 4];
    int status[5], completed[5], k, bad = 0;
    for (k = 0; k < 10; ++k) { q[k] = 0.3 * k; qd[k] = 0.1 * k; tau[k] = 1.0 - 0.2 * k; }
    bad += planar2_forward_dynamics_parallel(2, 5, q, qd, tau, qdd, status) != 0;
    for (k = 0; k < 5; ++k) {
        bad += planar2_forward_dynamics(q + 2 * k, qd + 2 * k, tau + 2 * k, one) != PLANAR2_OK;
        bad += memcmp(one, qdd + 2 * k, sizeof one) != 0;
    }
    bad += planar2_rollout_batch(3, 5, 1, 1e-3, q, qd, tau, states, NULL, NULL, status, completed) != 0;
    printf("%d\\n", bad);
    return bad != 0;
}
""")
    sources = [tmp_path / f"planar2{suffix}.c" for suffix in ("", "_simd", "_parallel")] + [driver]
    exe = compile_c(sources, tmp_path / "driver", extra_flags=LINK_FLAGS)
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout == "0\n", run.stdout + run.stderr
