"""The paper's Uicker/Kahn formulation (generator.derivation.paper_formulation) against textbook
closed forms (symbolic), an independent numpy reference (numeric), the Christoffel /
skew-symmetry properties, and the paper's printed 7-link H_53.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

_HERE = Path(__file__).resolve().parent
for _p in (str(_HERE.parent), str(_HERE)):
    if _p not in sys.path:
        sys.path.insert(0, _p)

import numpy_reference as ref                                   # noqa: E402
from generator.tools.fourier import is_zero                           # noqa: E402
from generator.verification.numerics import relative_error                  # noqa: E402
from generator.model.planar import Link, RobotModel, uniform_model     # noqa: E402
from generator.derivation.paper_formulation import (            # noqa: E402
    joint_symbols, paper_coriolis, paper_coriolis_matrix, paper_mass_matrix, paper_terms,
    paper_terms_for_model, symbolic_link_parameters, symbolic_parameters,
)

cos, sin = sp.cos, sp.sin


# ----------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------

def symbolic_terms(n):
    L, M, C, I, g = symbolic_link_parameters(n)
    q = joint_symbols(n)
    H, D3, G = paper_terms(n, L, M, C, I, g, q, "sympy")
    return (L, M, C, I, g), q, H, D3, G


_SYMBOLIC_CACHE = {}


def cached_symbolic(n):
    if n not in _SYMBOLIC_CACHE:
        _SYMBOLIC_CACHE[n] = symbolic_terms(n) + (None,)
    return _SYMBOLIC_CACHE[n]


def christoffel(H, q, i, k, m):
    """Gamma_{i,km} = 1/2 (dH_ik/dq_m + dH_im/dq_k - dH_km/dq_i)."""
    return sp.Rational(1, 2) * (sp.diff(H[i][k], q[m]) + sp.diff(H[i][m], q[k])
                                - sp.diff(H[k][m], q[i]))


def random_model(n, rng, uniform=False, gravity=None):
    if gravity is None:
        gravity = tuple(rng.normal(scale=5.0, size=3)) if not uniform else (0.0, -9.81, 0.0)
    links = []
    for _ in range(n):
        a = rng.uniform(0.2, 1.5)
        m = rng.uniform(0.3, 3.0)
        if uniform:
            links.append(Link(length=a, mass=m, com=a / 2, inertia=m * a * a / 12))
        else:
            links.append(Link(length=a, mass=m, com=rng.uniform(-0.3, 1.3) * a,
                              inertia=rng.uniform(0.0, 0.3) * m * a * a))
    return RobotModel(name=f"r{n}", links=tuple(links), gravity=tuple(float(x) for x in gravity))


def natural_scales(model, q, qd):
    """Magnitudes against which near-zero entries are judged: |H|, |H| |qd|^2, sum m |g| sum a."""
    hscale = float(np.max(np.abs(ref.mass_matrix(model, q))))
    cscale = hscale * float(np.max(np.abs(qd))) ** 2
    gscale = (sum(l.mass for l in model.links) * float(np.hypot(*model.gravity[:2]))
              * sum(l.length for l in model.links))
    return hscale, cscale, gscale


def relerr(a, b, scale=0.0):
    """max |a - b| / max(max |b|, scale): relative error, judged against ``scale`` when b ~ 0."""
    return relative_error(a, b, floor=scale, norm=math.inf)


# ----------------------------------------------------------------------------------------
# (a) symbolic, fully symbolic parameters
# ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_symbolic_H_symmetric(n):
    _, q, H, D3, G, _ = cached_symbolic(n)
    for i in range(n):
        for k in range(i + 1, n):
            assert is_zero(H[i][k] - H[k][i], q), (i, k)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_symbolic_D3_symmetric_in_last_two(n):
    _, q, H, D3, G, _ = cached_symbolic(n)
    for i in range(n):
        for k in range(n):
            for m in range(n):
                assert sp.expand(D3[i][k][m] - D3[i][m][k]) == 0


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_symbolic_D3_is_christoffel_of_H(n):
    _, q, H, D3, G, _ = cached_symbolic(n)
    for i in range(n):
        for k in range(n):
            for m in range(k, n):       # D3 is mirrored in (k, m); so is Gamma
                assert is_zero(D3[i][k][m] - christoffel(H, q, i, k, m), q), (i, k, m)


def test_symbolic_one_link():
    (L, M, C, I, g), q, H, D3, G, _ = cached_symbolic(1)
    (a1,), (m1,), (c1,), (I1,), (gx, gy, gz) = L, M, C, I, g
    assert is_zero(H[0][0] - (I1 + m1 * c1 ** 2), q)
    assert is_zero(D3[0][0][0], q)
    assert is_zero(G[0] + m1 * c1 * (gy * cos(q[0]) - gx * sin(q[0])), q)


def test_symbolic_two_link_textbook():
    """The classical two-link arm (e.g. Spong, Hutchinson & Vidyasagar, sec. 7.4)."""
    (L, M, C, I, g), q, H, D3, G, _ = cached_symbolic(2)
    (a1, a2), (m1, m2), (c1, c2), (I1, I2), (gx, gy, gz) = L, M, C, I, g
    q1, q2 = q
    qd = sp.symbols("qd1 qd2", real=True)
    H_tb = [[m1 * c1**2 + I1 + m2 * (a1**2 + c2**2 + 2 * a1 * c2 * cos(q2)) + I2,
             m2 * (c2**2 + a1 * c2 * cos(q2)) + I2],
            [m2 * (c2**2 + a1 * c2 * cos(q2)) + I2, m2 * c2**2 + I2]]
    h = -m2 * a1 * c2 * sin(q2)
    c_tb = [h * (2 * qd[0] * qd[1] + qd[1] ** 2), -h * qd[0] ** 2]
    # Christoffel symbols Gamma_{i,km} of the classical arm
    D3_tb = [[[0, h], [h, h]], [[-h, 0], [0, 0]]]
    # V = -m1 g.r1 - m2 g.r2 with g = (gx, gy)
    G_tb = [-m1 * c1 * (gy * cos(q1) - gx * sin(q1))
            - m2 * (a1 * (gy * cos(q1) - gx * sin(q1)) + c2 * (gy * cos(q1 + q2) - gx * sin(q1 + q2))),
            -m2 * c2 * (gy * cos(q1 + q2) - gx * sin(q1 + q2))]
    c_paper = paper_coriolis(D3, qd)
    for i in range(2):
        assert is_zero(G[i] - G_tb[i], q)
        assert is_zero(c_paper[i] - c_tb[i], q)
        for k in range(2):
            assert is_zero(H[i][k] - H_tb[i][k], q)
            for m in range(2):
                assert is_zero(D3[i][k][m] - D3_tb[i][k][m], q)
    # with the textbook gravity (0, -g0, 0): G1 = (m1 c1 + m2 a1) g0 cos q1 + m2 c2 g0 cos(q1+q2)
    g0 = sp.Symbol("g0", positive=True)
    G1 = G[0].subs({gx: 0, gy: -g0})
    assert is_zero(G1 - ((m1 * c1 + m2 * a1) * g0 * cos(q1) + m2 * c2 * g0 * cos(q1 + q2)), q)


def test_symbolic_three_link_textbook():
    (L, M, C, I, g), q, H, D3, G, _ = cached_symbolic(3)
    (a1, a2, a3), (m1, m2, m3), (c1, c2, c3), (I1, I2, I3), (gx, gy, gz) = L, M, C, I, g
    q1, q2, q3 = q
    H33 = m3 * c3**2 + I3
    H23 = m3 * (c3**2 + a2 * c3 * cos(q3)) + I3
    H13 = m3 * (c3**2 + a2 * c3 * cos(q3) + a1 * c3 * cos(q2 + q3)) + I3
    H22 = m2 * c2**2 + I2 + m3 * (a2**2 + c3**2 + 2 * a2 * c3 * cos(q3)) + I3
    H12 = (m2 * (c2**2 + a1 * c2 * cos(q2)) + I2
           + m3 * (a2**2 + c3**2 + a1 * a2 * cos(q2) + 2 * a2 * c3 * cos(q3)
                   + a1 * c3 * cos(q2 + q3)) + I3)
    H11 = (m1 * c1**2 + I1 + m2 * (a1**2 + c2**2 + 2 * a1 * c2 * cos(q2)) + I2
           + m3 * (a1**2 + a2**2 + c3**2 + 2 * a1 * a2 * cos(q2) + 2 * a2 * c3 * cos(q3)
                   + 2 * a1 * c3 * cos(q2 + q3)) + I3)
    H_tb = [[H11, H12, H13], [H12, H22, H23], [H13, H23, H33]]
    up = lambda th: gy * cos(th) - gx * sin(th)     # g . d(e(theta))/... : g . (cos, sin) rotated
    # G_i = -sum_{k>=i} m_k g . d r_k / dq_i, written out
    G_tb = [-(m1 * c1 * up(q1) + m2 * (a1 * up(q1) + c2 * up(q1 + q2))
              + m3 * (a1 * up(q1) + a2 * up(q1 + q2) + c3 * up(q1 + q2 + q3))),
            -(m2 * c2 * up(q1 + q2) + m3 * (a2 * up(q1 + q2) + c3 * up(q1 + q2 + q3))),
            -(m3 * c3 * up(q1 + q2 + q3))]
    for i in range(3):
        assert is_zero(G[i] - G_tb[i], q), i
        for k in range(3):
            assert is_zero(H[i][k] - H_tb[i][k], q), (i, k)


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_symbolic_matches_numeric_reference(n):
    """The sympy expressions, evaluated, equal the independent reference."""
    (L, M, C, I, g), q, H, D3, G, _ = cached_symbolic(n)
    qd = joint_symbols(n, "qd")
    c = paper_coriolis(D3, qd)
    args = list(L) + list(M) + list(C) + list(I) + list(g) + list(q) + list(qd)
    f = sp.lambdify(args, [H, c, G], "numpy")
    rng = np.random.default_rng(100 + n)
    for _ in range(3):
        model = random_model(n, rng)
        qv, qdv = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n)
        vals = ([l.length for l in model.links] + [l.mass for l in model.links]
                + [l.com for l in model.links] + [l.inertia for l in model.links]
                + list(model.gravity) + list(qv) + list(qdv))
        Hs, cs, Gs = f(*vals)
        _, cscale, gscale = natural_scales(model, qv, qdv)
        assert relerr(Hs, ref.mass_matrix(model, qv)) < 1e-12
        assert relerr(cs, ref.coriolis(model, qv, qdv), scale=cscale) < 1e-12
        assert relerr(Gs, ref.gravity(model, qv), scale=gscale) < 1e-12


def test_symbolic_parameters_names():
    p = symbolic_parameters(2)
    assert set(p) == {"a1", "a2", "m1", "m2", "c1", "c2", "I1", "I2", "gx", "gy", "gz"}
    assert p["a1"].is_positive and p["m2"].is_positive and p["c1"].is_real
    assert p["I1"].is_nonnegative and p["gz"].is_real


def test_for_model_exact_sympy_matches_numpy():
    model = random_model(3, np.random.default_rng(7))
    q = joint_symbols(3)
    H, D3, G = paper_terms_for_model(model, q, "sympy")
    qv = [0.3, -1.1, 2.0]
    sub = dict(zip(q, qv))
    Hn, D3n, Gn = paper_terms_for_model(model, qv, "numpy")
    Hs = np.array([[float(x.subs(sub)) for x in row] for row in H])
    Gs = np.array([float(x.subs(sub)) for x in G])
    D3s = np.array([[[float(x.subs(sub)) for x in r2] for r2 in r1] for r1 in D3])
    hscale, _, gscale = natural_scales(model, qv, [1.0])
    assert relerr(Hs, Hn) < 1e-13 and relerr(Gs, Gn, gscale) < 1e-13
    assert relerr(D3s, D3n, hscale) < 1e-13
    # exact conversion: the model's floats appear as their exact binary values, no Floats
    for expr in (H[2][2], G[0], D3[0][1][2]):
        assert not expr.atoms(sp.Float)
    # H_33 = I3 + m3 com3^2 (the CoM's distance from joint 3), exactly
    l3 = model.links[2]
    assert is_zero(
        H[2][2] - (sp.Rational(l3.inertia) + sp.Rational(l3.mass) * sp.Rational(l3.com) ** 2), q)


# ----------------------------------------------------------------------------------------
# (b) numeric: paper formulation (numpy backend) vs. the independent reference
# ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("n", range(1, 9))
@pytest.mark.parametrize("uniform", [True, False])
def test_numeric_against_reference(n, uniform):
    rng = np.random.default_rng(1000 * n + uniform)
    for trial in range(4):
        model = uniform_model(n) if (uniform and trial == 0) else random_model(n, rng, uniform)
        q = rng.uniform(-np.pi, np.pi, n)
        qd = rng.normal(scale=2.0, size=n)
        qdd = rng.normal(scale=3.0, size=n)
        H, D3, G = paper_terms_for_model(model, q, "numpy")
        hscale, cscale, gscale = natural_scales(model, q, qd)
        assert relerr(H, ref.mass_matrix(model, q)) <= 1e-12
        assert relerr(G, ref.gravity(model, q), scale=gscale) <= 1e-12
        c = paper_coriolis(D3, qd)
        assert relerr(c, ref.coriolis(model, q, qd), scale=cscale) <= 1e-12
        C = paper_coriolis_matrix(D3, qd)
        Cscale = hscale * float(np.max(np.abs(qd)))
        assert relerr(C, ref.coriolis_matrix(model, q, qd), scale=Cscale) <= 1e-12
        tau = H @ qdd + c + G
        tscale = hscale * float(np.max(np.abs(qdd))) + cscale + gscale
        assert relerr(tau, ref.inverse_dynamics(model, q, qd, qdd), scale=tscale) <= 1e-12
        assert relerr(np.linalg.solve(H, tau - c - G), qdd) <= 1e-10


def test_numeric_n15():
    """n = 15 numerically (its run time is reported by the benchmark, bench/run_bench.py)."""
    rng = np.random.default_rng(15)
    model = random_model(15, rng)
    q = rng.uniform(-np.pi, np.pi, 15)
    H, D3, G = paper_terms_for_model(model, q, "numpy")
    assert H.shape == (15, 15) and D3.shape == (15, 15, 15) and G.shape == (15,)
    assert relerr(H, ref.mass_matrix(model, q)) <= 1e-12


def test_printed_eq2_is_not_symmetric():
    """Paper eq. (2) as printed, sum tr(U_jk J_j U_jk^T), gives a non-symmetric 'H'."""
    from generator.derivation.paper_formulation import _kinematics
    model = uniform_model(3)
    L = [l.length for l in model.links]
    M = [l.mass for l in model.links]
    C = [l.com for l in model.links]
    I = [l.inertia for l in model.links]
    kin = _kinematics(3, L, M, C, I, model.gravity, [0.4, -0.7, 1.1], "numpy")
    printed = np.array([[sum(kin.be.frob(kin.U(j, k), kin.UJ(j, k)) for j in range(max(i, k), 4))
                         for k in range(1, 4)] for i in range(1, 4)])
    assert np.max(np.abs(printed - printed.T)) > 0.1
    correct = np.array([[kin.D2(i, k) for k in range(1, 4)] for i in range(1, 4)])
    assert np.allclose(correct, ref.mass_matrix(model, [0.4, -0.7, 1.1]), rtol=1e-13, atol=0)


def test_sympy_backend_exact_and_irrational_parameters():
    """Floats are taken exactly; non-polynomial parameters (sqrt, 1/x) still work (EX)."""
    q = joint_symbols(2)
    x = sp.Symbol("x", positive=True)
    qv = [0.3, -0.8]
    for lengths, masses in (([1.5, 0.25], [2, 3]), ([sp.sqrt(2), 1 / x], [sp.Rational(1, 3), x])):
        H, D3, G = paper_terms(2, lengths, masses, [0.5, 0.1], [0, 0.2], (0.5, -9.81, 0), q)
        for expr in (H[0][0], D3[0][1][1], G[0]):
            assert not expr.atoms(sp.Float)
        sub = {x: 1.7, q[0]: qv[0], q[1]: qv[1]}
        num = [float(sp.sympify(v).subs(sub)) for v in lengths], [float(sp.sympify(v).subs(sub))
                                                                   for v in masses]
        Hn, D3n, Gn = paper_terms(2, num[0], num[1], [0.5, 0.1], [0, 0.2], (0.5, -9.81, 0), qv,
                                  "numpy")
        assert np.allclose([[float(v.subs(sub)) for v in r] for r in H], Hn, rtol=1e-13, atol=0)
        assert np.allclose([float(v.subs(sub)) for v in G], Gn, rtol=1e-13, atol=1e-13)


def test_bad_arguments():
    with pytest.raises(ValueError):
        paper_terms(2, [1, 1], [1, 1], [0.5, 0.5], [0, 0], (0, -9.81, 0), [0.0, 0.0], "torch")
    with pytest.raises(TypeError):
        paper_terms(2, [1, 1], [1, 1], [0.5, 0.5], [0, 0], (0, -9.81, 0), [0.0, 0.0], "sympy")
    with pytest.raises(ValueError):
        paper_terms(2, [1], [1, 1], [0.5, 0.5], [0, 0], (0, -9.81, 0), [0.0, 0.0], "numpy")


def test_numeric_gravity_perpendicular_to_plane_is_zero():
    """The paper's printed g = [0 0 -g 0] gives G = 0 identically (a printed error)."""
    model = RobotModel(name="r", links=uniform_model(3).links, gravity=(0.0, 0.0, -9.81))
    _, _, G = paper_terms_for_model(model, [0.1, 0.2, 0.3], "numpy")
    assert np.all(G == 0.0)


def test_reference_self_consistency():
    """The reference's pieces agree with one another (energies, finite differences)."""
    rng = np.random.default_rng(3)
    for n in (1, 2, 5):
        model = random_model(n, rng)
        q, qd, qdd = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        H = ref.mass_matrix(model, q)
        assert np.allclose(H, H.T, rtol=0, atol=1e-14)
        assert np.all(np.linalg.eigvalsh(H) > 0)
        assert np.isclose(ref.kinetic_energy(model, q, qd), 0.5 * qd @ H @ qd, rtol=1e-13)
        assert np.allclose(ref.coriolis_matrix(model, q, qd) @ qd, ref.coriolis(model, q, qd),
                           rtol=1e-12, atol=1e-12)
        tau = ref.inverse_dynamics(model, q, qd, qdd)
        assert np.allclose(tau, H @ qdd + ref.coriolis(model, q, qd) + ref.gravity(model, q),
                           rtol=1e-12, atol=1e-12)
        assert np.allclose(ref.forward_dynamics(model, q, qd, tau), qdd, rtol=1e-10, atol=1e-10)
        h = 1e-6
        eye = np.eye(n)
        Gfd = [(ref.potential_energy(model, q + h * eye[i]) - ref.potential_energy(model, q - h * eye[i]))
               / (2 * h) for i in range(n)]
        assert np.allclose(Gfd, ref.gravity(model, q), rtol=1e-7, atol=1e-7)
        Hdot_fd = (ref.mass_matrix(model, q + h * qd) - ref.mass_matrix(model, q - h * qd)) / (2 * h)
        assert np.allclose(Hdot_fd, ref.mass_matrix_dot(model, q, qd), rtol=1e-7, atol=1e-7)


# ----------------------------------------------------------------------------------------
# (c) skew symmetry of dH/dt - 2C with the paper's C
# ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [2, 3, 5, 8])
def test_skew_symmetry(n):
    rng = np.random.default_rng(50 + n)
    model = random_model(n, rng)
    q, qd = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n)
    H, D3, G = paper_terms_for_model(model, q, "numpy")
    C = paper_coriolis_matrix(D3, qd)
    Hdot = ref.mass_matrix_dot(model, q, qd)
    N = Hdot - 2 * C
    scale = float(np.max(np.abs(Hdot)))
    assert np.max(np.abs(N + N.T)) <= 1e-12 * scale
    # contracting the second index gives the same matrix (D_ikm symmetric in k, m) ...
    C2 = np.einsum("ikm,k->im", D3, qd)
    assert np.max(np.abs(C2 - C)) <= 1e-12 * scale
    # ... but contracting the first (the equation index) does not give a valid C
    C_wrong = np.einsum("ikm,i->km", D3, qd)
    N_wrong = Hdot - 2 * C_wrong
    assert np.max(np.abs(N_wrong + N_wrong.T)) > 1e-3 * scale


# ----------------------------------------------------------------------------------------
# (d) the paper's 7-link H_53
# ----------------------------------------------------------------------------------------

_TRUE_H53 = """
a3*a5*m5*cos(q4+q5)/2 + a3*a5*m6*cos(q4+q5) + a3*a5*m7*cos(q4+q5) + a3*a6*m6*cos(q4+q5+q6)/2
+ a3*a6*m7*cos(q4+q5+q6) + a3*a7*m7*cos(q4+q5+q6+q7)/2 + a4*a5*m5*cos(q5)/2 + a4*a5*m6*cos(q5)
+ a4*a5*m7*cos(q5) + a4*a6*m6*cos(q5+q6)/2 + a4*a6*m7*cos(q5+q6) + a4*a7*m7*cos(q5+q6+q7)/2
+ a5**2*m5/3 + a5**2*m6 + a5**2*m7 + a5*a6*m6*cos(q6) + 2*a5*a6*m7*cos(q6) + a5*a7*m7*cos(q6+q7)
+ a6**2*m6/3 + a6**2*m7 + a6*a7*m7*cos(q7) + a7**2*m7/3
"""
# the printed excerpt: m6 a5^2/3 where m5 a5^2/3 belongs
_PRINTED_H53 = _TRUE_H53.replace("a5**2*m5/3", "a5**2*m6/3")


def _paper_expr(text, a, m, q):
    names = {f"a{i + 1}": a[i] for i in range(7)}
    names.update({f"m{i + 1}": m[i] for i in range(7)})
    names.update({f"q{i + 1}": q[i] for i in range(7)})
    # count the printed terms: '+' at parenthesis depth 0
    depth, count = 0, 1
    for ch in text.strip():
        depth += (ch == "(") - (ch == ")")
        count += ch == "+" and depth == 0
    assert count == 22
    return sp.sympify(text.replace("\n", " "), locals=names)


def test_seven_link_H53_matches_paper():
    a = sp.symbols("a1:8", positive=True)
    m = sp.symbols("m1:8", positive=True)
    q = joint_symbols(7)
    # (how long this takes is reported by the benchmark, bench/run_bench.py, not asserted)
    H = paper_mass_matrix(7, a, m, [x / 2 for x in a], [mi * x**2 / 12 for mi, x in zip(m, a)],
                          q, "sympy", entries=[(4, 2), (2, 4)])
    H53 = H[4][2]
    true = _paper_expr(_TRUE_H53, a, m, q)
    printed = _paper_expr(_PRINTED_H53, a, m, q)
    assert is_zero(H53 - true, q)
    assert is_zero(H[2][4] - true, q)            # H_35, by symmetry
    assert not is_zero(H53 - printed, q)
    # the discrepancy is exactly (m6 - m5) a5^2 / 3
    assert is_zero(printed - H53 - (m[5] - m[4]) * a[4] ** 2 / 3, q)
    # and numerically, at a random state and random parameters
    rng = np.random.default_rng(53)
    args = list(a) + list(m) + list(q)
    f = sp.lambdify(args, [H53, true, printed], "math")
    ours, paper_true, paper_printed = f(*rng.uniform(0.5, 2.0, 21))
    assert abs(ours - paper_true) < 1e-12 * abs(paper_true)
    assert abs(ours - paper_printed) > 1e-3 * abs(paper_true)


def test_seven_link_H53_numeric_paper_case():
    """The paper's arm (a = 1 m, m = 2 kg): the numpy path reproduces the true H_53."""
    model = uniform_model(7)
    rng = np.random.default_rng(7)
    qv = rng.uniform(-np.pi, np.pi, 7)
    H, _, _ = paper_terms_for_model(model, qv, "numpy")
    a = sp.symbols("a1:8", positive=True)
    m = sp.symbols("m1:8", positive=True)
    q = joint_symbols(7)
    true = _paper_expr(_TRUE_H53, a, m, q)
    sub = {**{x: 1.0 for x in a}, **{x: 2.0 for x in m}, **dict(zip(q, qv))}
    assert abs(H[4][2] - float(true.subs(sub))) < 1e-12 * abs(H[4][2]) + 1e-12
