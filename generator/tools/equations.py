"""`equations`: the closed forms themselves, entry by entry, for readers of the paper.

Prints, with every parameter a symbol (a_i length, m_i mass, c_i centre of mass from joint
i, I_i inertia about it, gravity (gx, gy) in the plane; --rods puts the paper's uniform
rods c_i = a_i/2, I_i = m_i a_i^2/12), in the paper's notation (indices 1-based):

    D_ik  = H_ik                        the mass matrix, i >= k (H is symmetric)
    D_ikm = Gamma_{i,km}                the Christoffel coefficients, k >= m (D_imk = D_ikm);
                                        C_ik = sum_m D_ikm qd_m, and sum_km D_ikm qd_k qd_m = (C qd)_i
    D_i   = G_i                         gravity

so that tau = H qdd + C qd + G (rigid links: no rotor inertia or friction). Each entry is
derived by the recursive derivation (generator/derivation), expanded and written in its
unique Fourier form (generator/tools/fourier.py): one line per distinct cos/sin of a sum of joint
angles, its coefficient a polynomial in the parameters collected by link mass.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from functools import reduce

import sympy as sp

from ..derivation.arm import PlanarArm
from ..derivation.coriolis import coriolis_matrix
from ..derivation.energy import gravity
from ..derivation.mass_matrix import mass_matrix
from ..derivation.parameters import symbolic_parameters
from ..errors import ModelError, UsageError
from ..derivation.tape import Tape
from .fourier import fourier, term_expr
from ..model.planar import parse_link_count

FORMATS = ("markdown", "latex")

# Up to this many links the closed forms fit on a few pages (4 links: 228 terms in 129
# lines: 97 terms of H, 91 of the D_ikm, 40 of G). Each link more multiplies them by about
# 2.5 (5 links: 567 terms in 304 lines; 6: 1260 in 637), no longer something to read. The
# generated C and the Python API have no such limit.
MAX_READABLE_LINKS = 4


class EquationsError(ValueError):
    """A request `equations` refuses; the message is one sentence."""


@dataclass(frozen=True)
class Entry:
    name: str                 # "H_53", "D_263", "G_2"
    lines: tuple              # sympy expressions, one per distinct trig factor, summing to the entry


@dataclass(frozen=True)
class Section:
    title: str
    note: str
    entries: tuple[Entry, ...]


def joint_angles(n: int):
    return tuple(sp.symbols(f"q1:{n + 1}", real=True))


def _masses(n: int):
    return [sp.Symbol(f"m{i + 1}") for i in range(n)]


def _collected(series: dict, q, masses) -> tuple:
    """One expression per distinct cos/sin factor, constant first: its parameter polynomial
    with the factor common to all its terms taken out, the rest collected by link mass
    (2 a1 (a2 m3 + c2 m2), m2 (a1^2 + c2^2) rather than 2 a1 a2 m3 + 2 a1 c2 m2 + ...)."""
    groups: dict = {}
    for key, value in series.items():
        kind, K, _ = key
        groups[(kind, K)] = groups.get((kind, K), 0) + term_expr(key, value, q) / _trig(kind, K, q)

    def order(item):
        (kind, K), _ = item
        joints = [i for i, k in enumerate(K) if k]
        return (kind != "1", joints[:1], len(joints), kind, K)

    return tuple(_common_factor_out(sp.expand(coeff), masses) * _trig(kind, K, q)
                 for (kind, K), coeff in sorted(groups.items(), key=order))


def _common_factor_out(coeff, masses):
    """g * collect(coeff / g, masses), g the largest monomial with an integer coefficient
    (and the sign, if every term is negative) that divides every term: fractions stay with
    their terms (a1^2 m1/3 + m2 (a1^2 + a2^2/3), not (a1^2 m1 + m2 (3 a1^2 + a2^2))/3)."""
    poly = sp.Poly(coeff, *sorted(coeff.free_symbols, key=lambda s: s.name))
    terms = poly.terms()
    powers = [min(e) for e in zip(*(m for m, _ in terms))]
    numerator = reduce(math.gcd, (int(c.p) for _, c in terms))
    if all(c < 0 for _, c in terms):
        numerator = -numerator
    g = numerator * sp.Mul(*(s ** k for s, k in zip(poly.gens, powers)))
    return g * sp.collect(sp.expand(coeff / g), masses)


def _trig(kind, K, q):
    angle = sum(k * qi for k, qi in zip(K, q))
    return {"1": sp.Integer(1), "cos": sp.cos(angle), "sin": sp.sin(angle)}[kind]


def closed_forms(n: int, rods: bool = False) -> list[Section]:
    """The three sections (H, the D_ikm, G) for n links."""
    if n > MAX_READABLE_LINKS:
        raise EquationsError(
            f"equations stops at {MAX_READABLE_LINKS} links: from 5 links on the closed forms "
            "have hundreds of terms (567 in 304 lines at 5, about 2.5 times more per link) and are "
            "no longer readable; use generate for the C or generator.compile for numbers")
    p = symbolic_parameters(n)
    if rods:
        p = replace(p, com=tuple(a / 2 for a in p.length),
                    inertia=tuple(m * a ** 2 / 12 for m, a in zip(p.mass, p.length)))
    q, qd = joint_angles(n), tuple(sp.symbols(f"qd1:{n + 1}", real=True))
    tape = Tape()
    arm = PlanarArm(tape, p, q)
    H, C, G = mass_matrix(arm), coriolis_matrix(arm, qd), gravity(arm)
    masses = _masses(n)
    entry = lambda name, expr: Entry(name, _collected(fourier(expr, q), q, masses))

    h = tuple(entry(f"H_{i + 1}{k + 1}", tape.expand(H[i][k])) for i in range(n) for k in range(i + 1))
    d = []
    for i in range(n):
        for k in range(n):
            c_ik = tape.expand(C[i][k])
            for m in range(k + 1):     # D_ikm = dC_ik/dqd_m, C being linear in qd
                e = entry(f"D_{i + 1}{k + 1}{m + 1}", c_ik.xreplace({v: int(j == m) for j, v in enumerate(qd)}))
                if e.lines:
                    d.append(e)
    g = tuple(entry(f"G_{i + 1}", tape.expand(G[i])) for i in range(n))
    model = ("uniform rods: c_i = a_i/2, I_i = m_i a_i^2/12" if rods else
             "c_i the centre of mass from joint i along link i, I_i the inertia about it")
    return [
        Section("H(q): D_ik = H_ik", f"H_ki = H_ik. a_i link lengths, m_i masses, {model}.", h),
        Section("C(q, qd): the Christoffel coefficients D_ikm",
                "C_ik = sum_m D_ikm qd_m and (C qd)_i = sum_k sum_m D_ikm qd_k qd_m; D_imk = D_ikm, "
                "and every D_ikm (k >= m) not listed is 0.", tuple(d)),
        Section("G(q): D_i = G_i", "Gravity g = (gx, gy) in the plane of motion (y up: gy = -9.81).", g),
    ]


# -- printing ----------------------------------------------------------------------------------

def _plain(expr) -> str:
    return sp.sstr(expr).replace("**", "^")


def _latex_name(name: str) -> str:
    letter, index = name.split("_")
    return f"{letter}_{{{index}}}"


_LATEX_NAMES = {sp.Symbol("gx"): "g_{x}", sp.Symbol("gy"): "g_{y}"}


def _latex(expr) -> str:
    text = sp.latex(expr, symbol_names=_LATEX_NAMES)
    # "a_{1} \left(...\right)" would read as a function a_1 applied to (...): an explicit product
    return re.sub(r"(?<=[}\w]) \\left\(", r" \\cdot \\left(", text)


def _split_sign(text: str) -> tuple[str, str]:
    return ("-", text[1:].lstrip()) if text.startswith("-") else ("+", text)


def render_markdown(n: int, sections: list[Section], rods: bool) -> str:
    out = [f"# Closed-form dynamics of the {n}-link planar arm", "",
           "tau = H(q) qdd + C(q, qd) qd + G(q), in the paper's notation (Feng & Wang 2021, "
           "corrected: docs/paper_errata.md); one line per cos/sin of a sum of joint angles."]
    for section in sections:
        out += ["", f"## {section.title}", "", section.note]
        if not section.entries:
            out.append("All of them are 0.")
            continue
        out += ["", "```text"]
        for e in section.entries:
            pad = " " * len(e.name)
            for j, line in enumerate(e.lines):
                sign, text = _split_sign(_plain(line))
                if j == 0:
                    out.append(f"{e.name} = {'-' if sign == '-' else ''}{text}")
                else:
                    out.append(f"{pad} {sign} {text}")
        out.append("```")
    return "\n".join(out) + "\n"


def render_latex(n: int, sections: list[Section], rods: bool) -> str:
    out = [f"% Closed-form dynamics of the {n}-link planar arm: tau = H qdd + C qd + G.",
           "% written by the generator's equations command; needs amsmath."]
    for section in sections:
        out += ["", f"% {section.title}. {section.note}"]
        if not section.entries:
            out.append("% All of them are 0.")
            continue
        out.append(r"\begin{align*}")
        rows = []
        for e in section.entries:
            for j, line in enumerate(e.lines):
                sign, text = _split_sign(_latex(line))
                lead = f"{_latex_name(e.name)} &= " if j == 0 else "&\\quad "
                rows.append(lead + ("-" if j == 0 else "- ") + text if sign == "-" else
                            lead + ("" if j == 0 else "+ ") + text)
        out.append(" \\\\\n".join(rows))
        out.append(r"\end{align*}")
    return "\n".join(out) + "\n"


RENDERERS = {"markdown": render_markdown, "latex": render_latex}


def cmd_equations(args) -> int:
    """The `equations` subcommand (generator/cli.py)."""
    try:
        n = parse_link_count(args.links)
        sections = closed_forms(n, rods=args.rods)
    except (ModelError, EquationsError) as exc:
        raise UsageError(str(exc)) from None
    print(RENDERERS[args.format](n, sections, args.rods), end="")
    return 0


def add_equations_command(sub) -> None:
    e = sub.add_parser("equations", help="print the closed-form H, C (Christoffel D_ikm) and G, "
                       f"entry by entry with symbolic parameters (up to {MAX_READABLE_LINKS} links)")
    e.add_argument("--links", default="3", help="number of links, 1 to "
                   f"{MAX_READABLE_LINKS} (default 3)")
    e.add_argument("--format", choices=FORMATS, default="markdown",
                   help="markdown (plain expressions, sympy syntax with ^) or latex (align* blocks)")
    e.add_argument("--rods", action="store_true",
                   help="the paper's uniform rods: c_i = a_i/2, I_i = m_i a_i^2/12")
    e.set_defaults(run=cmd_equations)
