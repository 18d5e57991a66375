"""The default (recursive) derivation equals the paper's trace formulation.

Symbolically for n <= 4 with every parameter a symbol (the difference reduces to 0 modulo
sin^2 + cos^2 = 1, a decision procedure, not a numeric spot check), numerically beyond.
"""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import numpy_reference as ref
from conftest import random_model, random_states, rel_err
from generator.derivation.tape import Tape
from generator.tools.fourier import is_zero
from generator.derivation.paper_formulation import (paper_coriolis, paper_coriolis_matrix, paper_terms,
                                                    paper_terms_for_model)
from generator.derivation.arm import PlanarArm
from generator.derivation.coriolis import coriolis_matrix
from generator.derivation.energy import gravity
from generator.derivation.mass_matrix import mass_matrix
from generator.derivation.newton_euler import newton_euler
from generator.derivation.parameters import numeric_parameters, symbolic_parameters


def symbols(name, n):
    return sp.symbols(f"{name}1:{n + 1}", real=True)


@pytest.mark.parametrize("n,frame", [(1, "base"), (2, "base"), (3, "base"),
                                     pytest.param(4, "base", marks=pytest.mark.slow),
                                     (2, "link1"), (3, "link1"),
                                     pytest.param(4, "link1", marks=pytest.mark.slow)])
def test_default_path_equals_paper_symbolically(n, frame):
    """In either frame of the derivation: every output is frame-independent."""
    q, qd, qdd = symbols("q", n), symbols("qd", n), symbols("qdd", n)
    P = symbolic_parameters(n)
    gz = sp.Symbol("gz", real=True)
    H_p, D3, G_p = paper_terms(n, P.length, P.mass, P.com, P.inertia, (*P.gravity, gz), q, "sympy")
    tape = Tape()
    arm = PlanarArm(tape, P, q, frame)
    x = tape.expand
    ours = {
        "H": [[x(e) for e in row] for row in mass_matrix(arm)],
        "C": [[x(e) for e in row] for row in coriolis_matrix(arm, qd)],
        "G": [x(e) for e in gravity(arm)],
        "c": [x(e) for e in newton_euler(arm, qd, [0] * n, gravity=False)],
        "tau": [x(e) for e in newton_euler(arm, qd, qdd)],
    }
    c_p = paper_coriolis(D3, qd)
    theirs = {
        "H": H_p,
        "C": paper_coriolis_matrix(D3, qd),
        "G": G_p,
        "c": c_p,
        "tau": [sum(H_p[i][k] * qdd[k] for k in range(n)) + c_p[i] + G_p[i] for i in range(n)],
    }
    for key in ours:
        a, b = np.array(ours[key], dtype=object).ravel(), np.array(theirs[key], dtype=object).ravel()
        for i, (u, v) in enumerate(zip(a, b)):
            assert is_zero(sp.expand(u - v), q), (key, i)


@pytest.mark.parametrize("n", [5, 6, 8, 10])
def test_default_path_equals_paper_numerically(compiled, n):
    model = random_model(n, seed=100 + n)
    arm = compiled(model)
    for q, qd, qdd in random_states(n, 10, seed=n):
        H_p, D3, G_p = paper_terms_for_model(model, q, "numpy")
        assert rel_err(arm.mass_matrix(q), H_p) <= 1e-12
        assert rel_err(arm.coriolis_matrix(q, qd), paper_coriolis_matrix(D3, qd)) <= 1e-12
        assert rel_err(arm.gravity(q), G_p) <= 1e-12
        assert rel_err(arm.coriolis(q, qd), paper_coriolis(D3, qd)) <= 1e-12


def test_two_link_textbook_closed_form_symbolically():
    """Spong/Craig two-link arm: H, the Christoffel C and G in closed form."""
    q, qd = symbols("q", 2), symbols("qd", 2)
    P = symbolic_parameters(2)
    (l1, l2), (m1, m2), (c1, c2), (I1, I2) = P.length, P.mass, P.com, P.inertia
    gx, gy = P.gravity
    tape = Tape()
    arm = PlanarArm(tape, P, q)
    cq2, sq2 = sp.cos(q[1]), sp.sin(q[1])
    H = [[I1 + I2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cq2), I2 + m2 * (c2**2 + l1 * c2 * cq2)],
         [I2 + m2 * (c2**2 + l1 * c2 * cq2), I2 + m2 * c2**2]]
    h = -m2 * l1 * c2 * sq2
    C = [[h * qd[1], h * (qd[0] + qd[1])], [-h * qd[0], 0]]
    # V = -sum m g.p; with g = (gx, gy): G = dV/dq
    p1 = (c1 * sp.cos(q[0]), c1 * sp.sin(q[0]))
    p2 = (l1 * sp.cos(q[0]) + c2 * sp.cos(q[0] + q[1]), l1 * sp.sin(q[0]) + c2 * sp.sin(q[0] + q[1]))
    V = -m1 * (gx * p1[0] + gy * p1[1]) - m2 * (gx * p2[0] + gy * p2[1])
    G = [sp.diff(V, qi) for qi in q]
    ours_H, ours_C, ours_G = mass_matrix(arm), coriolis_matrix(arm, qd), gravity(arm)
    for i in range(2):
        assert is_zero(sp.expand(tape.expand(ours_G[i]) - G[i]), q)
        for j in range(2):
            assert is_zero(sp.expand(tape.expand(ours_H[i][j]) - H[i][j]), q)
            assert is_zero(sp.expand(tape.expand(ours_C[i][j]) - C[i][j]), q)


def test_numeric_parameters_fold_exactly():
    """Baked parameters are exact rationals of the model's doubles: no rounding before C."""
    model = random_model(3, seed=1)
    P = numeric_parameters(model)
    assert all(isinstance(v, sp.Rational) for v in P.length + P.mass + P.com + P.inertia)
    assert float(P.mass[0]) == model.links[0].mass
    q = np.array([0.3, -0.2, 1.1])
    tape = Tape()
    qs = symbols("q", 3)
    H = mass_matrix(PlanarArm(tape, P, qs))
    value = float(tape.expand(H[0][0]).subs(dict(zip(qs, q))))
    assert abs(value - ref.mass_matrix(model, q)[0, 0]) <= 1e-13 * abs(value)
