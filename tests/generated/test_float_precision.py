"""Issue 4: the single-precision build against the double build.

The float code must be float throughout (F literals, sinf/cosf, no double anywhere) and as
accurate as the header says: about 1e-6 relative for every output at ordinary states, a few
1e-6 at worst, qdd up to ~1e-7 cond(H); the paper's 1 s RK4 run stays within 3e-5 rad.
Run with -s to see the measured figures.
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from conftest import friction_model, random_model, random_states
from generator.emission.options import GenerationOptions
from generator.model.planar import uniform_model
from generator.verification.numerics import relative_error
from generator.verification.paper_case import PAPER
from generator.emission.render import generate

OUTPUT_BOUND = 1e-5           # norm-wise relative, every output but qdd
QDD_BOUND_PER_COND = 1e-7     # qdd: max(OUTPUT_BOUND, this * cond(H))
# rad, max |q_float - q_double| over the paper's 1 s run. Float rounding (6e-8) grows along
# the trajectory: measured 1.2e-5 (n = 3), 5e-6 (7), 8e-6 (15), with libm's sinf or the inline
# kernel alike; a 6e-8 change of the torque alone moves the double run by 1.5e-6 at n = 3.
PAPER_Q_BOUND = 3e-5

MODELS = [uniform_model(3), uniform_model(7), uniform_model(15), random_model(7, 11),
          friction_model()]


def rel(a, b) -> float:
    """Purely relative, norm-wise: the float build against the double build."""
    return relative_error(a, b, floor=0.0)


def float_inputs(n, count, seed):
    """Random states already representable in float, so both builds see the same numbers."""
    for q, qd, tau in random_states(n, count, seed):
        yield tuple(x.astype(np.float32).astype(float) for x in (q, qd, 2 * tau))


@pytest.mark.parametrize("params", ["baked", "runtime"])
def test_float_source_has_no_double_left(params):
    for model in (uniform_model(7), friction_model()):
        files = generate(model, GenerationOptions(precision="float", params=params)).files
        for name in (f"{model.name}.c", f"{model.name}.h"):
            code = re.sub(r"/\*.*?\*/", "", files[name], flags=re.S)
            assert "double" not in code, name
            # every floating literal carries F
            literals = re.findall(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(F?)", code)
            assert all(suffix == "F" for _, suffix in literals), name
            if name.endswith(".c"):
                assert literals, name
            # every math call is the float variant
            calls = set(re.findall(r"\b(sin|cos|tan|sqrt|tanh|exp|log|pow|fabs|atan2)f?\s*\(", code))
            plain = re.findall(r"\b(sin|cos|tan|sqrt|tanh|exp|log|pow|fabs|atan2)\s*\(", code)
            assert plain == [], (name, plain)
            if name.endswith(".c"):
                assert {"sin", "cos"} <= calls


def test_header_documents_the_float_accuracy():
    header = generate(uniform_model(3), GenerationOptions(precision="float")).files["planar3.h"]
    assert "Expected accuracy against the double build" in header
    assert "typedef float planar3_real;" in header
    assert "Expected accuracy" not in generate(uniform_model(3), GenerationOptions(precision="double")).files["planar3.h"]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_float_matches_double_on_random_states(compiled, model):
    f32, f64 = compiled(model, "float"), compiled(model, "double")
    worst = {}
    for q, qd, tau in float_inputs(model.n, 60, 7):
        qdd = f64.forward_dynamics(q, qd, tau)
        qdd_in = (tau / 4).astype(np.float32).astype(float)      # any acceleration, +-10 rad/s^2
        errors = {
            "H": rel(f32.mass_matrix(q), f64.mass_matrix(q)),
            "C": rel(f32.coriolis_matrix(q, qd), f64.coriolis_matrix(q, qd)),
            "c": rel(f32.coriolis(q, qd), f64.coriolis(q, qd)),
            "G": rel(f32.gravity(q), f64.gravity(q)),
            "tau": rel(f32.inverse_dynamics(q, qd, qdd_in), f64.inverse_dynamics(q, qd, qdd_in)),
        }
        for key, e in errors.items():
            assert e <= OUTPUT_BOUND, (key, e, q, qd)
            worst[key] = max(worst.get(key, 0.0), e)
        e = rel(f32.forward_dynamics(q, qd, tau), qdd)
        cond = float(np.linalg.cond(f64.mass_matrix(q)))
        assert e <= max(OUTPUT_BOUND, QDD_BOUND_PER_COND * cond), (e, cond)
        worst["qdd"] = max(worst.get("qdd", 0.0), e)
    print(f"\n{model.name} float vs double, worst relative error over 60 random states: "
          + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))


@pytest.mark.parametrize("n", [3, 7, 15])
def test_float_matches_double_on_the_paper_case(compiled, n):
    """n rods of 1 m, 2 kg, tau = 20 sin(2 pi t), RK4 at 1 ms for 1 s, from rest."""
    model = uniform_model(n)
    torque, zero = PAPER.torque(n), np.zeros(n)
    _, q32, qd32 = compiled(model, "float").simulate(PAPER.duration, PAPER.step, torque, zero, zero)
    _, q64, qd64 = compiled(model, "double").simulate(PAPER.duration, PAPER.step, torque, zero, zero)
    dq = float(np.max(np.abs(q32 - q64)))
    assert dq <= PAPER_Q_BOUND, dq
    print(f"\nplanar{n} paper case, float vs double: max |dq| over the run {dq:.1e} rad, "
          f"q(1 s) relative {rel(q32[-1], q64[-1]):.1e}, qd(1 s) relative {rel(qd32[-1], qd64[-1]):.1e}")
