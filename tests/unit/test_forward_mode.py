"""Forward mode (generator/derivation/forward_mode.py) against sympy's diff: the tangent of
a tape program along a direction, expanded, equals the derivative of the expanded output."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from generator.derivation.forward_mode import ForwardMode
from generator.derivation.tape import Tape

q = sp.symbols("q0:3", real=True)
qd = sp.symbols("qd0:3", real=True)
c = sp.Symbol("c", positive=True)


def program(tape: Tape):
    """A small chain-like program: angle sums, products, a power, friction-like terms."""
    d = tape.define
    s01, c01 = d(sp.sin(q[0] + q[1])), d(sp.cos(q[0] + q[1]))
    r = d(c * s01 + q[2] ** 2)
    k = d(r * c01 - d(sp.tanh(qd[0] / c)) * q[1])
    p = d(sp.Abs(q[2]) * k + d(1 / (2 + c01)) ** 3)
    w = d(sp.Piecewise((p * q[0], q[0] > 0), (p, True)))
    return [k, p, w, d(sp.sign(qd[1]) * q[2])]


def _equal(a, b):
    """Equal at random points (exact symbolic equality of such forms is not decidable in
    general, and sign/Abs/Piecewise are piecewise): 1e-12 relative at 20 points."""
    free = sorted(a.free_symbols | b.free_symbols, key=str)
    f = sp.lambdify(free, a - b, "numpy")
    g = sp.lambdify(free, b, "numpy")
    rng = np.random.default_rng(0)
    for _ in range(20):
        point = [rng.uniform(0.3, 2) if s == c else rng.uniform(-2, 2) for s in free]
        assert abs(f(*point)) <= 1e-12 * max(1.0, abs(g(*point))), (a, b, point)


@pytest.mark.parametrize("j", range(3))
def test_partial_derivatives_equal_sympy_diff(j):
    tape = Tape()
    outputs = program(tape)
    tangents = ForwardMode(tape).tangents(outputs, {q[j]: 1}, key=("dq", j))
    for out, t in zip(outputs, tangents):
        _equal(tape.expand(t), sp.diff(tape.expand(out), q[j]))


def test_time_derivative_along_qd():
    tape = Tape()
    outputs = program(tape)
    tangents = ForwardMode(tape).tangents(outputs, {qi: qdi for qi, qdi in zip(q, qd)}, key="dt")
    for out, t in zip(outputs, tangents):
        e = tape.expand(out)
        _equal(tape.expand(t), sum(sp.diff(e, qi) * qdi for qi, qdi in zip(q, qd)))


def test_what_does_not_move_has_tangent_zero_and_costs_nothing():
    tape = Tape()
    d = tape.define
    still = d(sp.cos(qd[0]) * c)
    moving = d(still * sp.sin(q[0]))
    before = len(tape)
    fm = ForwardMode(tape)
    assert fm.tangents([still], {q[0]: 1}, key="q0") == [0]
    assert len(tape) == before
    (t,) = fm.tangents([moving], {q[0]: 1}, key="q0")
    _equal(tape.expand(t), sp.diff(tape.expand(moving), q[0]))
    # asking again under the same key reuses the tangents already on the tape
    after = len(tape)
    assert fm.tangents([moving], {q[0]: 1}, key="q0") == [t] and len(tape) == after


def test_sign_has_derivative_zero_and_unknown_functions_are_refused():
    tape = Tape()
    s = tape.define(sp.sign(q[0]) * 3)
    assert ForwardMode(tape).tangents([s], {q[0]: 1}, key="q0") == [0]
    e = tape.define(sp.exp(q[0]))
    with pytest.raises(NotImplementedError, match="exp"):
        ForwardMode(tape).tangents([e], {q[0]: 1}, key="q0")
    p = tape.define(q[0] ** q[1])
    with pytest.raises(NotImplementedError):
        ForwardMode(tape).tangents([p], {q[0]: 1}, key="q0")
