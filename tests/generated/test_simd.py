"""The vector shim <name>_simd.c (generator/emission/simd.py): every lane of every vector
function is the scalar function's result bit for bit (to rounding in a build with FMA, where
gcc fuses some of the scalar code's operations: simd.py), status included, on batches whose
size the lane count does not divide, with NaN, infinite, huge (libm's sin/cos, overflowing
outputs) and singular lanes beside ordinary ones; a failed lane changes no other lane and
keeps its outputs unwritten; so for a model with quaternions in q (q of nq, the loops over nv),
whose quaternions off unit length the vector twins normalise, or refuse beyond the tolerance,
lane by lane as the scalar functions do;
the shim is clean under -Wall -Wextra -Werror -pedantic (every
build here) and under ASan/UBSan."""
from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pytest

from conftest import random_model, with_joint_models
from floating_models import BALL_TREE, random_configuration
from generator.cli import main
from generator.emission.batch import render_batch
from generator.emission.api import (STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_NOT_UNIT_QUATERNION, STATUS_OK,
                                    Returns)
from generator.emission.options import GenerationOptions
from generator.emission.output import write_files
from generator.emission.render import generate
from generator.emission.simd import render_simd
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.runtime.build import compile_c
from generator.runtime.library import compile_model, describe

COUNT = 37          # states: no lane count divides it
SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g")


def panda():
    return load_any_model("erd:panda_description/urdf/panda.urdf", tip="panda_hand")


def states(n: int, precision: str, seed: int = 0):
    """(q, qd, qdd) of COUNT states, ordinary ones with special lanes among them: NaN and inf
    inputs (NOT_FINITE), angles past the inline sin/cos's range (libm's then), a velocity
    whose square overflows (finite inputs, NOT_FINITE outputs), huge but finite torques, and
    angles of -0 and at the quadrants' edges (the vector sin/cos's signs and zeros, simd.c.j2)."""
    rng = np.random.default_rng(seed)
    q, qd, qdd = (rng.uniform(-3, 3, (COUNT, n)) for _ in range(3))
    huge = 1e160 if precision == "double" else 1e20
    q[1, 0] = np.nan
    qd[4, n - 1] = np.inf
    q[6, :] = 3e5 if precision == "double" else 1e4         # every angle of the block out of range
    q[9, n // 2] = -2e5 if precision == "double" else -9e3   # one of them
    qd[12, 0] = huge
    qdd[15, :] = huge
    q[COUNT - 1, 0] = np.nan                                 # in the padded last group
    q[18, :] = -0.0                                          # sin(-0) = +0 in the scalar kernel
    q[19, :] = np.resize(np.pi / 2 * np.array([1, 2, 3, 4, -1, -2, -3]), n)   # every quadrant's edge
    return q, qd, qdd


def call_all(arm, q, qd, qdd, simd: bool):
    """{function: (outputs..., status or value)} of every generated function on the batch."""
    arm.use_simd = simd
    out = {}
    for f in arm.signatures:
        inputs = [{"q": q, "qd": qd, "qdd": qdd, "tau": 10 * qdd}[a.name] for a in f.args
                  if a.const and not a.is_params]
        result = (getattr(arm, f"{f.name}_status", None) or getattr(arm, f.name))(*inputs)
        out[f.name] = result if isinstance(result, tuple) else (result,)
    return out


def assert_bitwise(vector, scalar, rtol=0.0):
    """Bit for bit, or with rtol > 0 within rtol of the scalar results' largest entry."""
    for name in scalar:
        for v, s in zip(vector[name], scalar[name]):
            v, s = np.asarray(v), np.asarray(s)
            assert v.shape == s.shape and v.dtype == s.dtype, name
            # bit for bit: the same bytes, or both NaN (a failed state's NaN-filled outputs, and
            # NaN results of non-status functions: their payloads are the hardware's)
            same = (v.view(np.uint8).reshape(*v.shape, -1) == s.view(np.uint8).reshape(*s.shape, -1)).all(-1) \
                if v.dtype.kind == "f" else v == s
            both_nan = np.isnan(v) & np.isnan(s) if v.dtype.kind == "f" else False
            if rtol and v.dtype.kind == "f":
                finite = np.where(np.isfinite(s), np.abs(s), 0.0)      # per state: its largest entry
                scale = finite.max(axis=tuple(range(1, s.ndim)), keepdims=True) if s.ndim > 1 else finite
                with np.errstate(invalid="ignore"):      # (inf - inf where both overflowed)
                    same |= np.abs(v - s) <= rtol * np.maximum(scale, 1.0)
            assert np.all(same | both_nan), (name, np.argwhere(~(same | both_nan))[:5])


CASES = [
    pytest.param(uniform_model(3), {}, 4, (), id="planar3-double-4"),
    pytest.param(uniform_model(3), {"precision": "float"}, 8, (), id="planar3-float-8"),
    pytest.param(with_joint_models(random_model(5, seed=2), 4, True), {"params": "runtime", "trig": "libm"},
                 2, (), id="planar5-friction-runtime-libm-2"),
    pytest.param(with_joint_models(random_model(4, seed=3), 5, False), {}, 8,
                 ("-O3", "-march=native"), id="planar4-sign-8-native"),
    pytest.param(panda(), {}, 2, (), id="panda-2"),
    # the looped derivatives (kernels.j2 derivative_pairs, articulated_solves with an odd n)
    pytest.param(random_model(11, seed=4), {}, 4, (), id="planar11-looped-4"),
]


@pytest.mark.parametrize("model,options,lanes,flags", CASES)
def test_every_lane_is_the_scalar_function(tmp_path, model, options, lanes, flags):
    options = GenerationOptions(**options)
    arm = compile_model(model, tmp_path, options, extra_flags=flags, lanes=lanes)
    assert arm.simd_lanes == lanes and arm.use_simd
    q, qd, qdd = states(model.n, options.precision)
    vector, scalar = call_all(arm, q, qd, qdd, True), call_all(arm, q, qd, qdd, False)
    # with FMA (-march=native here) gcc 12 fuses some a*b +- c pairs of the scalar code into
    # vfmaddsub/vfmsubadd even under -ffp-contract=off (its SLP vectoriser's add-sub
    # pattern), so the scalar code's operations are no longer the source's; the vector code
    # keeps them (it is the same bits with and without -mfma), and the two agree to rounding
    fused = "-march=native" in flags
    assert_bitwise(vector, scalar, rtol=1e-13 if fused else 0.0)     # (statuses: exactly)
    status = vector["forward_dynamics"][-1]
    assert status[1] == status[4] == status[COUNT - 1] == STATUS_NOT_FINITE      # inputs
    assert status[12] == STATUS_NOT_FINITE                                       # qd^2 overflows
    assert status[0] == status[6] == status[9] == STATUS_OK                      # libm's sin/cos
    assert np.sum(status == STATUS_OK) >= COUNT - 6


def test_every_lane_of_a_floating_model_is_the_scalar_function(tmp_path):
    """A free torso, a ball and two 1-DOF joints (nq 13, nv 11, 4 joints): the kernels' loops
    (forward_dynamics_derivatives' solves) run over the 11 degrees of freedom, not the joints.
    q's quaternions are random ones off unit length: most within the 1e-6 tolerance (which the
    vector twins normalise as the scalar functions do, bit for bit), some beyond it (their
    lanes NOT_UNIT_QUATERNION, as the scalar functions', the other lanes untouched), one with
    a NaN too (NOT_FINITE first); an infinite q entry past the nv first (NOT_FINITE: q's nq
    entries are checked)."""
    path = tmp_path / "balltree.xml"
    path.write_text(BALL_TREE)
    model = load_any_model(path)
    assert (model.nq, model.nv) == (13, 11)
    arm = compile_model(model, tmp_path, lanes=4)
    assert arm.simd_lanes == 4
    _, qd, qdd = states(model.nv, "double")
    rng = np.random.default_rng(1)
    q = np.array([random_configuration(model, rng) for _ in range(COUNT)])
    quaternions = (slice(3, 7), slice(7, 11))       # the free joint's (x, y, z, w), the ball's
    for quaternion in quaternions:                  # lengths within the tolerance of 1
        q[:, quaternion] *= 1.0 + rng.uniform(-0.9e-6, 0.9e-6, (COUNT, 1))
    beyond = {2: (0, 1 + 3e-6), 7: (1, 1 - 5e-6), 20: (0, 0.5), 21: (1, 2.0), COUNT - 2: (1, 1 + 2e-6)}
    for state, (k, scale) in beyond.items():
        q[state, quaternions[k]] *= scale
    q[1, quaternions[0]] *= 2.0                     # off unit and NaN: NOT_FINITE
    q[1, 0] = q[COUNT - 1, 0] = np.nan
    q[23, model.nq - 1] = np.inf                    # past q's first nv entries: checked too
    vector, scalar = call_all(arm, q, qd, qdd, True), call_all(arm, q, qd, qdd, False)
    assert_bitwise(vector, scalar)                  # (statuses included)
    # the tolerance's own two sides, by numpy's lengths
    lengths = np.stack([np.linalg.norm(q[:, quaternion], axis=1) for quaternion in quaternions], axis=1)
    off = np.isfinite(q).all(axis=1) & (np.abs(lengths - 1.0) > 1e-6).any(axis=1)
    assert sorted(np.flatnonzero(off)) == sorted(beyond)
    reading_q = [f for f in arm.signatures if f.returns is Returns.STATUS and "q" in [a.name for a in f.args]]
    assert reading_q
    for f in reading_q:
        status = vector[f.name][-1]
        assert np.all(status[off] == STATUS_NOT_UNIT_QUATERNION), f.name
        assert status[1] == status[23] == status[COUNT - 1] == STATUS_NOT_FINITE, f.name
    status = vector["forward_dynamics_derivatives"][-1]
    assert np.sum(status == STATUS_OK) >= COUNT - 7 - len(beyond)
    # the unit ones' results are the scalar functions' on the normalised q: only normalisation
    # makes these lanes' bits equal (q itself is off unit by up to 1e-6)
    assert not np.any(np.abs(lengths[~off & np.isfinite(lengths).all(axis=1)] - 1.0) == 0.0)


def test_a_failed_lane_touches_no_other(tmp_path):
    arm = compile_model(uniform_model(3), tmp_path, lanes=4)
    q, qd, qdd = states(3, "double")
    clean = q.copy()
    clean[[1, COUNT - 1]] = 0.5
    dirty, fine = call_all(arm, q, qd, qdd, True), call_all(arm, clean, qd, qdd, True)
    others = np.setdiff1d(np.arange(COUNT), [1, COUNT - 1])
    assert_bitwise({k: tuple(np.asarray(v)[others] for v in vs) for k, vs in dirty.items()},
                   {k: tuple(np.asarray(v)[others] for v in vs) for k, vs in fine.items()})
    # in C: a failed state's outputs are not written (the caller's values stay)
    f = next(s for s in arm.signatures if s.name == "forward_dynamics")
    qdd_out = np.full((COUNT, 3), 7.0)
    status = np.zeros(COUNT, dtype=np.intc)
    ptr = lambda a: a.ctypes.data_as(ctypes.c_void_p)
    tau = np.ascontiguousarray(10 * qdd)
    failed = arm._simd[f.name](ctypes.c_int(COUNT), ptr(q), ptr(qd), ptr(tau), ptr(qdd_out), ptr(status))
    assert failed == np.sum(status != STATUS_OK) > 0
    assert np.all(qdd_out[status != STATUS_OK] == 7.0) and np.all(np.isfinite(qdd_out))


def test_singular_lanes_have_their_status(tmp_path):
    """A massless last link (runtime parameters): H is singular in every state, and every
    state with finite inputs is NOT_POSITIVE_DEFINITE, those without NOT_FINITE, as in the
    scalar code."""
    model = uniform_model(3)
    arm = compile_model(model, tmp_path, GenerationOptions(params="runtime"), lanes=2)
    arm._params.mass[2] = arm._params.inertia[2] = 0.0
    q, qd, qdd = states(3, "double")
    vector, scalar = call_all(arm, q, qd, qdd, True), call_all(arm, q, qd, qdd, False)
    assert_bitwise(vector, scalar)
    status = vector["forward_dynamics"][-1]
    assert status[1] == STATUS_NOT_FINITE and status[0] == STATUS_NOT_POSITIVE_DEFINITE


def test_a_library_without_the_shim_loops(tmp_path):
    arm = compile_model(uniform_model(2), tmp_path, lanes=0)
    assert arm.simd_lanes == 0 and not arm.use_simd
    with pytest.raises(ValueError, match="without the vector shim"):
        arm.use_simd = True


def test_the_scalar_fallback(tmp_path):
    """Without vector extensions (here forced by -DPLANAR2_SIMD_SCALAR) the shim's entry points
    loop over the scalar functions: lanes 1, the same results."""
    arm = compile_model(uniform_model(2), tmp_path, extra_flags=("-DPLANAR2_SIMD_SCALAR",), lanes=4)
    assert arm.simd_lanes == 1
    q, qd, qdd = states(2, "double")
    assert_bitwise(call_all(arm, q, qd, qdd, True), call_all(arm, q, qd, qdd, False))


def test_lanes_must_fit_the_precision():
    generated = generate(uniform_model(2))
    with pytest.raises(ValueError, match="--lanes must be one of 2, 4, 8"):
        render_simd(generated, 16)


DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
{declarations}
static double next(unsigned *seed, int k)
{{
    /* ordinary values, and now and then NaN, inf or a huge one */
    *seed = *seed * 1103515245u + 12345u;
    if (k % 29 == 3) return k % 2 ? NAN : INFINITY;
    if (k % 31 == 5) return 1e200;
    return ((double)(*seed >> 8) / 16777216.0 - 0.5) * 6.0;
}}
int main(void)
{{
    unsigned seed = 1;
    int k, bad = 0;
{body}
    printf("%d\n", bad);
    return bad != 0;
}}
"""


def test_the_shim_under_sanitizers(tmp_path):
    """Every vector function against its scalar batch on a batch of COUNT states, in C,
    compiled with -fsanitize=address,undefined (any report aborts)."""
    model = uniform_model(4)
    generated = generate(model)
    paths = generated.write(tmp_path)
    shims = write_files({**render_batch(generated, describe(generated)), **render_simd(generated, 4)}, tmp_path)
    declarations, body = [], []
    for f in generated.functions:
        ins = [a for a in f.args if a.const]
        outs = [a for a in f.args if not a.const]
        tail = {"int": ", int *", "real": ", double *"}.get(f.returns, "")
        ret = "int" if f.returns == "int" else "void"
        for kind in ("batch", "simd"):
            declarations.append(f"{ret} {model.name}_{f.name}_{kind}(int{', const double *' * len(ins)}"
                                f"{', double *' * len(outs)}{tail});")
        lines = [f"    {{ /* {f.name} */"]
        for a in ins:
            lines += [f"        double *{a.name} = malloc(sizeof(double) * {COUNT * a.length});",
                      f"        for (k = 0; k < {COUNT * a.length}; ++k) {a.name}[k] = next(&seed, k);"]
        extra = f.returns in ("int", "real")
        for kind in ("batch", "simd"):
            for a in outs:
                lines.append(f"        double *{a.name}_{kind} = calloc({COUNT * a.length}, sizeof(double));")
            if extra:
                lines.append(f"        {'int' if f.returns == 'int' else 'double'} *extra_{kind} = "
                             f"calloc({COUNT}, sizeof(double));")
            args = ", ".join([str(COUNT)] + [a.name for a in ins] + [f"{a.name}_{kind}" for a in outs]
                             + ([f"extra_{kind}"] if extra else []))
            lines.append(f"        {model.name}_{f.name}_{kind}({args});")
        for a in outs:
            ok = f"extra_batch[k / {a.length}] == 0" if f.returns == "int" else "1"
            lines.append(f"        for (k = 0; k < {COUNT * a.length}; ++k) if ({ok} && memcmp(&{a.name}_batch[k], "
                         f"&{a.name}_simd[k], sizeof(double)) != 0 && !({a.name}_batch[k] != {a.name}_batch[k] "
                         f"&& {a.name}_simd[k] != {a.name}_simd[k])) ++bad;")
        if f.returns == "int":
            lines.append(f"        for (k = 0; k < {COUNT}; ++k) bad += extra_batch[k] != extra_simd[k];")
        frees = [a.name for a in ins] + [f"{a.name}_{kind}" for a in outs for kind in ("batch", "simd")] \
            + ([f"extra_{kind}" for kind in ("batch", "simd")] if extra else [])
        lines += [f"        free({x});" for x in frees] + ["    }"]
        body += lines
    driver = tmp_path / "driver.c"
    driver.write_text(DRIVER.format(declarations="\n".join(declarations), body="\n".join(body)))
    source = next(p for p in paths if p.name == f"{model.name}.c")
    exe = compile_c([source, *shims, driver], tmp_path / "driver", optimise="-O1", extra_flags=SANITIZE)
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stderr == "", run.stdout + run.stderr
    assert run.stdout.strip() == "0"


def test_generate_writes_the_shim_with_lanes(tmp_path, capsys):
    assert main(["generate", "--links", "2", "--precision", "float", "--lanes", "2", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--lanes must be auto or one of 4, 8, 16 in float precision" in err
    assert not (tmp_path / "planar2.h").exists()
    assert main(["generate", "--links", "2", "--lanes", "4", "--out", str(tmp_path)]) == 0
    shim = tmp_path / "planar2_simd.c"
    assert "4 double lanes" in shim.read_text().splitlines()[1]
    compile_c([tmp_path / "planar2.c", shim], tmp_path / "lib.so", shared=True)
    assert main(["generate", "--links", "2", "--out", str(tmp_path / "plain")]) == 0
    assert not (tmp_path / "plain" / "planar2_simd.c").exists()
