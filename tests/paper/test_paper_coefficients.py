"""The paper's printed 7-link coefficients, checked; its 2- and 3-link claim, checked.

Every true value is derived twice -- by the default derivation (generator.derivation on a
Tape, expanded with Tape.expand) and by the paper's own U-matrix/trace formulation
(generator.derivation.paper_formulation) -- and both must agree exactly with the expressions written in
docs/paper_errata.md, which this module generates:

    python tests/paper/test_paper_coefficients.py           # print the generated doc blocks
    python tests/paper/test_paper_coefficients.py --write   # rewrite them in docs/paper_errata.md

Expressions are compared in their unique Fourier form (generator/tools/fourier.py): two are equal
iff their series are, and a "term" is one monomial of a coefficient times one cos/sin, the
paper's way of counting (22 terms for D53, 12 for D263). No simplify/trigsimp is involved.
"""
from __future__ import annotations

import re
import sys
import time
from dataclasses import replace
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import pytest
import sympy as sp

# Run as a script (the module docstring) too, where neither conftest nor the checkout is on sys.path.
ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from generator.derivation import paper_formulation as pf            # noqa: E402
from generator.derivation.tape import Tape                          # noqa: E402
from generator.tools.fourier import combine, derivative, fourier, term_expr  # noqa: E402
from generator.derivation.arm import PlanarArm                       # noqa: E402
from generator.derivation.coriolis import coriolis_matrix            # noqa: E402
from generator.derivation.energy import gravity                      # noqa: E402
from generator.derivation.mass_matrix import mass_matrix             # noqa: E402
from generator.derivation.newton_euler import newton_euler           # noqa: E402
from generator.derivation.parameters import symbolic_parameters      # noqa: E402

DOC = ROOT / "docs" / "paper_errata.md"
N = 7

# The paper's printed excerpts that paper.md gives exactly (see shared/paper.md):
PRINTED_D263_TERM = "-m6*a2*a6*sin(q3 + q4 + q5 + q6)/2"


# ----------------------------------------------------------------------------------------------
# rendering (the doc's format: sympy-parsable, one term per line, the paper's term order)
# ----------------------------------------------------------------------------------------------

def _order(item):
    (kind, K, mono), _ = item
    idx = {letter: [] for letter in "amcI"}
    for name, x in mono:
        letter, i = re.fullmatch(r"([a-zA-Z]+?)(\d+)", name).groups()
        idx.setdefault(letter, []).extend([int(i)] * x)
    return (sorted(idx["a"]), sorted(idx["m"]), sorted(idx.get("c", [])),
            sorted(idx.get("I", [])), ["1", "cos", "sin"].index(kind), K)


def render(name: str, series: dict, q) -> str:
    items = sorted(series.items(), key=_order)
    lines = []
    pad = " " * len(f"{name} =")
    for i, (key, value) in enumerate(items):
        text = str(term_expr(key, value, q))
        sign = "-" if text.startswith("-") else "+"
        text = text.lstrip("-")
        if i == 0:
            lines.append(f"{name} = {'-' if sign == '-' else ''}{text}")
        else:
            lines.append(f"{pad[:-1]}{sign} {text}")
    return "\n".join(lines)


def parse_terms(block: str, q) -> list[sp.Expr]:
    """The terms of a rendered block, one per line, as sympy expressions."""
    local = {f"q{i + 1}": qi for i, qi in enumerate(q)}
    terms = []
    for i, line in enumerate(block.strip().splitlines()):
        if i == 0:
            line = line.split("=", 1)[1]
        line = line.strip()
        terms.append(sp.sympify(line, locals=local))
    return terms


# ----------------------------------------------------------------------------------------------
# the two derivations, for uniform rods (com = a/2, inertia about the CoM = m a^2 / 12)
# ----------------------------------------------------------------------------------------------

Q7 = pf.joint_symbols(N)
QD7 = pf.joint_symbols(N, "qd")


@lru_cache(maxsize=None)
def default_arm(n: int):
    """(tape, H, C) of the default derivation with symbolic uniform-rod parameters."""
    p = symbolic_parameters(n)
    uniform = replace(p, com=tuple(a / 2 for a in p.length),
                      inertia=tuple(m * a ** 2 / 12 for m, a in zip(p.mass, p.length)))
    q, qd = pf.joint_symbols(n), pf.joint_symbols(n, "qd")
    tape = Tape()
    arm = PlanarArm(tape, uniform, q)
    return tape, mass_matrix(arm), coriolis_matrix(arm, qd)


def default_H(i: int, k: int) -> dict:
    """H_ik (1-based) of the 7-link arm from the default derivation."""
    tape, H, _ = default_arm(N)
    return fourier(tape.expand(H[i - 1][k - 1]), Q7)


def default_D3(i: int, k: int, m: int) -> dict:
    """D_ikm = dC_ik/dqd_m (C is linear in qd) from the default derivation's Coriolis matrix."""
    tape, _, C = default_arm(N)
    unit = {QD7[j]: (1 if j == m - 1 else 0) for j in range(N)}
    return fourier(tape.expand(C[i - 1][k - 1]).xreplace(unit), Q7)


def _uniform_lists(n):
    L, M, _, _, _ = pf.symbolic_link_parameters(n)
    return L, M, [a / 2 for a in L], [m * a ** 2 / 12 for m, a in zip(M, L)]


@lru_cache(maxsize=None)
def paper_H(i: int, k: int) -> dict:
    L, M, C, I = _uniform_lists(N)
    H = pf.paper_mass_matrix(N, L, M, C, I, q=Q7, entries=[(i - 1, k - 1)])
    return fourier(H[i - 1][k - 1], Q7)


@lru_cache(maxsize=None)
def paper_D3(i: int, k: int, m: int) -> dict:
    """D_ikm = sum_j tr(U_jkm J_j U_ji^T) by the paper's formulation, one entry only."""
    L, M, C, I = _uniform_lists(N)
    kinematics = getattr(pf, "_kinematics", None)
    if kinematics is not None:       # one entry: well under a second
        kin = kinematics(N, L, M, C, I, (0, 0, 0), Q7, "sympy")
        return fourier(kin.D3(i, k, m).as_expr(), Q7)
    _, D3, _ = pf.paper_terms(N, L, M, C, I, (0, 0, 0), Q7, "sympy")   # all of D3: ~80 s
    return fourier(D3[i - 1][k - 1][m - 1], Q7)


def christoffel_from_default_H(i: int, k: int, m: int) -> dict:
    """Gamma_{i,km} = 1/2 (dH_ik/dq_m + dH_im/dq_k - dH_km/dq_i), from the default H."""
    return combine((Fraction(1, 2), derivative(default_H(i, k), m - 1)),
                   (Fraction(1, 2), derivative(default_H(i, m), k - 1)),
                   (Fraction(-1, 2), derivative(default_H(k, m), i - 1)))


# ----------------------------------------------------------------------------------------------
# the doc
# ----------------------------------------------------------------------------------------------

WRONG_D53_TERM = "a5**2*m5/3"          # the true term ...
PRINTED_D53_TERM = "a5**2*m6/3"        # ... and what the paper prints in its place


def blocks() -> dict[str, str]:
    """name -> generated text of every doc block."""
    h53 = render("H_53", default_H(5, 3), Q7)
    # The paper's printed D53 as shared/paper.md describes it: the true 22 terms with the one
    # wrong term, m6 a5^2/3 printed where the true H_53 has m5 a5^2/3.
    printed = []
    for line in render("D53", default_H(5, 3), Q7).splitlines():
        if line.endswith(WRONG_D53_TERM):
            line = line[: -len(WRONG_D53_TERM)] + PRINTED_D53_TERM + \
                f"    <-- printed; the true term is {WRONG_D53_TERM}"
        printed.append(line)
    return {
        "H_53": h53,
        "D53_printed": "\n".join(printed),
        "H_42": render("H_42", default_H(4, 2), Q7),
        "h_263": render("h_263", default_D3(2, 6, 3), Q7),
    }


_BLOCK = re.compile(r"<!-- generated: (?P<name>\S+) -->\n```text\n(?P<body>.*?)\n```\n<!-- end: (?P=name) -->",
                    re.S)


def doc_blocks(text: str | None = None) -> dict[str, str]:
    text = DOC.read_text(encoding="utf-8") if text is None else text
    return {m.group("name"): m.group("body") for m in _BLOCK.finditer(text)}


def write_doc() -> None:
    text = DOC.read_text(encoding="utf-8")
    generated = blocks()

    def sub(m):
        name = m.group("name")
        return f"<!-- generated: {name} -->\n```text\n{generated[name]}\n```\n<!-- end: {name} -->"

    DOC.write_text(_BLOCK.sub(sub, text), encoding="utf-8")


def _strip_annotations(block: str) -> str:
    return "\n".join(line.split("<--")[0].rstrip() for line in block.splitlines())


def series_of_terms(terms, q=Q7) -> dict:
    return combine(*[(1, fourier(t, q)) for t in terms])


# ----------------------------------------------------------------------------------------------
# tests: the 7-link coefficients
# ----------------------------------------------------------------------------------------------

def test_doc_blocks_are_generated_from_the_derivation():
    """docs/paper_errata.md holds exactly what this module generates (--write refreshes it)."""
    stored = doc_blocks()
    generated = blocks()
    assert set(stored) == set(generated), f"doc blocks {sorted(stored)} != {sorted(generated)}"
    for name, text in generated.items():
        assert stored[name] == text, (f"docs/paper_errata.md block {name} is stale: run "
                                      "python tests/paper/test_paper_coefficients.py --write")


def test_H53_true_value_both_derivations_and_doc():
    default, paper = default_H(5, 3), paper_H(5, 3)
    assert default == paper
    assert len(default) == 22
    doc = series_of_terms(parse_terms(doc_blocks()["H_53"], Q7))
    assert doc == default
    # symmetric: H_35 is the same expression
    assert default_H(3, 5) == default


def test_printed_D53_has_m6_where_the_true_H53_has_m5():
    printed_terms = parse_terms(_strip_annotations(doc_blocks()["D53_printed"]), Q7)
    assert len(printed_terms) == 22                      # as many terms as the true H_53
    true = default_H(5, 3)
    wrong = []
    for term in printed_terms:
        (key, value), = fourier(term, Q7).items()        # each printed line is one term
        if true.get(key) != value:
            wrong.append(term)
    a5, m5, m6 = sp.symbols("a5 m5 m6")
    assert wrong == [a5 ** 2 * m6 / 3]                   # the one printed term that is wrong
    # as a sum, printed - true = (m6 - m5) a5^2 / 3: the printed D53 is not H_53
    diff = combine((1, series_of_terms(printed_terms)), (-1, true))
    assert diff == fourier(a5 ** 2 * (m6 - m5) / 3, Q7)


def test_H42_true_value_both_derivations_and_doc():
    default, paper = default_H(4, 2), paper_H(4, 2)
    assert default == paper
    assert len(default) == 40
    assert series_of_terms(parse_terms(doc_blocks()["H_42"], Q7)) == default
    # The printed D42 repeats the m5/m6/m7 a2 a4 cos(q3+q4) line; in the true H_42 the
    # cos(q3 + q4) coefficient is a2 a4 (m4/2 + m5 + m6 + m7), each mass once.
    a2, a4, m4, m5, m6, m7 = sp.symbols("a2 a4 m4 m5 m6 m7")
    K = (0, 0, 1, 1, 0, 0, 0)
    part = {k: v for k, v in default.items() if k[0] == "cos" and k[1] == K}
    q3, q4 = Q7[2], Q7[3]
    assert part == fourier(a2 * a4 * (m4 / 2 + m5 + m6 + m7) * sp.cos(q3 + q4), Q7)
    repeated = fourier(a2 * a4 * (m4 / 2 + 2 * (m5 + m6 + m7)) * sp.cos(q3 + q4), Q7)
    assert part != repeated


@pytest.mark.slow
def test_h263_true_value_twelve_terms_and_the_printed_one_among_them():
    """The paper's D_ikm multiplies qd_k qd_m in equation i: D263 = Gamma_{2,63}."""
    default = default_D3(2, 6, 3)
    assert default == paper_D3(2, 6, 3) == christoffel_from_default_H(2, 6, 3)
    assert default == default_D3(2, 3, 6)              # symmetric in the last two indices
    assert len(default) == 12
    assert series_of_terms(parse_terms(doc_blocks()["h_263"], Q7)) == default
    printed = fourier(sp.sympify(PRINTED_D263_TERM, locals={f"q{i + 1}": q for i, q in enumerate(Q7)}), Q7)
    assert len(printed) == 1
    (key, value), = printed.items()
    assert default.get(key) == value                    # one of the 12, exactly
    # Which index convention gives 12 terms: only equation index first. Gamma_{6,23} and
    # Gamma_{3,26} (the other readings of "263") have 9 terms and lack the printed one.
    for i, k, m in ((6, 2, 3), (3, 2, 6)):
        other = default_D3(i, k, m)
        assert other == christoffel_from_default_H(i, k, m)
        assert len(other) == 9 and key not in other


# ----------------------------------------------------------------------------------------------
# tests: the 2- and 3-link textbook equations (general parameters, g along -y)
# ----------------------------------------------------------------------------------------------

def _textbook(n):
    """Textbook planar 2R/3R dynamics (e.g. Spong et al., ch. 7; Craig ch. 6), CoM c_i from
    joint i, inertia I_i about the CoM, gravity g along -y."""
    a = sp.symbols(f"a1:{n + 1}", positive=True)
    m = sp.symbols(f"m1:{n + 1}", positive=True)
    c = sp.symbols(f"c1:{n + 1}", real=True)
    I = sp.symbols(f"I1:{n + 1}", nonnegative=True)
    g = sp.Symbol("g", positive=True)
    q, qd = pf.joint_symbols(n), pf.joint_symbols(n, "qd")
    cos, sin = sp.cos, sp.sin
    if n == 2:
        H = [[I[0] + I[1] + m[0] * c[0] ** 2 + m[1] * (a[0] ** 2 + c[1] ** 2 + 2 * a[0] * c[1] * cos(q[1])),
              I[1] + m[1] * (c[1] ** 2 + a[0] * c[1] * cos(q[1]))],
             [I[1] + m[1] * (c[1] ** 2 + a[0] * c[1] * cos(q[1])), I[1] + m[1] * c[1] ** 2]]
        h = m[1] * a[0] * c[1] * sin(q[1])
        Cqd = [-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2]
        G = [(m[0] * c[0] + m[1] * a[0]) * g * cos(q[0]) + m[1] * c[1] * g * cos(q[0] + q[1]),
             m[1] * c[1] * g * cos(q[0] + q[1])]
    else:
        c2, c3, c23 = cos(q[1]), cos(q[2]), cos(q[1] + q[2])
        H11 = (I[0] + I[1] + I[2] + m[0] * c[0] ** 2
               + m[1] * (a[0] ** 2 + c[1] ** 2 + 2 * a[0] * c[1] * c2)
               + m[2] * (a[0] ** 2 + a[1] ** 2 + c[2] ** 2 + 2 * a[0] * a[1] * c2
                         + 2 * a[0] * c[2] * c23 + 2 * a[1] * c[2] * c3))
        H12 = (I[1] + I[2] + m[1] * (c[1] ** 2 + a[0] * c[1] * c2)
               + m[2] * (a[1] ** 2 + c[2] ** 2 + a[0] * a[1] * c2 + a[0] * c[2] * c23
                         + 2 * a[1] * c[2] * c3))
        H13 = I[2] + m[2] * (c[2] ** 2 + a[0] * c[2] * c23 + a[1] * c[2] * c3)
        H22 = I[1] + I[2] + m[1] * c[1] ** 2 + m[2] * (a[1] ** 2 + c[2] ** 2 + 2 * a[1] * c[2] * c3)
        H23 = I[2] + m[2] * (c[2] ** 2 + a[1] * c[2] * c3)
        H33 = I[2] + m[2] * c[2] ** 2
        H = [[H11, H12, H13], [H12, H22, H23], [H13, H23, H33]]
        A = (m[1] * c[1] + m[2] * a[1]) * a[0] * sin(q[1])
        B = m[2] * a[0] * c[2] * sin(q[1] + q[2])
        D = m[2] * a[1] * c[2] * sin(q[2])
        Cqd = [-A * (2 * qd[0] * qd[1] + qd[1] ** 2)
               - B * (qd[1] + qd[2]) * (2 * qd[0] + qd[1] + qd[2])
               - D * qd[2] * (2 * qd[0] + 2 * qd[1] + qd[2]),
               A * qd[0] ** 2 + B * qd[0] ** 2 - D * qd[2] * (2 * qd[0] + 2 * qd[1] + qd[2]),
               B * qd[0] ** 2 + D * (qd[0] + qd[1]) ** 2]
        G3 = m[2] * c[2] * g * cos(q[0] + q[1] + q[2])
        G2 = (m[1] * c[1] + m[2] * a[1]) * g * cos(q[0] + q[1]) + G3
        G = [(m[0] * c[0] + (m[1] + m[2]) * a[0]) * g * cos(q[0]) + G2, G2, G3]
    return (a, m, c, I, g), q, qd, H, Cqd, G


@pytest.mark.parametrize("n", (2, 3))
def test_textbook_equations_for_two_and_three_links(n):
    """The paper's claim, symbolically, for both derivations: H, C qd and G are the textbook ones."""
    (a, m, c, I, g), q, qd, H_tb, C_tb, G_tb = _textbook(n)
    F = lambda e: fourier(e, q)

    # default derivation
    p = symbolic_parameters(n)
    params = replace(p, length=a, mass=m, com=c, inertia=I, gravity=(0, -g))
    tape = Tape()
    arm = PlanarArm(tape, params, q)
    H = mass_matrix(arm)
    Cm = coriolis_matrix(arm, qd)
    ne = newton_euler(arm, qd, [0] * n, gravity=False)
    G = gravity(arm)
    for i in range(n):
        assert F(tape.expand(G[i])) == F(G_tb[i]), f"G_{i + 1}"
        assert F(tape.expand(ne[i])) == F(C_tb[i]), f"(C qd)_{i + 1} (Newton-Euler)"
        assert F(sum(tape.expand(Cm[i][k]) * qd[k] for k in range(n))) == F(C_tb[i]), \
            f"(C qd)_{i + 1} (Christoffel matrix)"
        for k in range(n):
            assert F(tape.expand(H[i][k])) == F(H_tb[i][k]), f"H_{i + 1}{k + 1}"

    # the paper's formulation
    Hp, D3, Gp = pf.paper_terms(n, list(a), list(m), list(c), list(I), (0, -g, 0), q, "sympy")
    Cp = pf.paper_coriolis(D3, qd)
    for i in range(n):
        assert F(Gp[i]) == F(G_tb[i]), f"paper G_{i + 1}"
        assert F(Cp[i]) == F(C_tb[i]), f"paper (C qd)_{i + 1}"
        for k in range(n):
            assert F(Hp[i][k]) == F(H_tb[i][k]), f"paper H_{i + 1}{k + 1}"


if __name__ == "__main__":
    start = time.perf_counter()
    if "--write" in sys.argv[1:]:
        write_doc()
        print(f"rewrote the generated blocks of {DOC} ({time.perf_counter() - start:.1f} s)")
    else:
        for name, text in blocks().items():
            print(f"<!-- generated: {name} -->\n```text\n{text}\n```\n<!-- end: {name} -->\n")
