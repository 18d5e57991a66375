"""Trigonometric polynomials in the joint angles in their unique Fourier form.

Every coefficient of a planar arm's H, C and G is a trigonometric polynomial in the joint
angles q with polynomial coefficients in the parameters. Rewritten (cos q = (z + 1/z)/2,
sin q = (z - 1/z)/2i, expanded, paired back) it is a finite Fourier series
    sum_K  A_K cos(K.q) + B_K sin(K.q)
whose coefficients A_K, B_K are polynomials in the parameters. The series is unique, so two
expressions are equal iff their series are equal (an exact decision, no simplify/trigsimp),
and it is the paper's way of writing a coefficient: one parameter monomial times one cosine
or sine of a sum of joint angles per term (`generator.tools.equations` prints it, the tests
compare with it).
"""
from __future__ import annotations

from fractions import Fraction
from functools import lru_cache

import sympy as sp
from sympy.polys.rings import ring

__all__ = ["fourier", "derivative", "combine", "term_expr", "to_expr", "is_zero", "equal"]


def _cmul(a, b):
    return (a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


_ZERO = (Fraction(0), Fraction(0))
_COS = {1: (Fraction(1, 2), Fraction(0)), -1: (Fraction(1, 2), Fraction(0))}
_SIN = {1: (Fraction(0), Fraction(-1, 2)), -1: (Fraction(0), Fraction(1, 2))}


@lru_cache(maxsize=None)
def _cs_series(a: int, b: int):
    """cos^a x sin^b x as a Laurent series sum_k g_k z^k, z = e^{ix}: ((k, g_k), ...)."""
    out = {0: (Fraction(1), Fraction(0))}
    for factor in [_COS] * a + [_SIN] * b:
        new = {}
        for k1, v1 in out.items():
            for k2, v2 in factor.items():
                p = _cmul(v1, v2)
                o = new.get(k1 + k2, _ZERO)
                new[k1 + k2] = (o[0] + p[0], o[1] + p[1])
        out = new
    return tuple((k, v) for k, v in sorted(out.items()) if v != _ZERO)


def fourier(expr, q) -> dict:
    """{(kind, K, params): Fraction}: the unique Fourier form of a trig polynomial in q.

    kind is "1" (K = 0), "cos" or "sin" (first non-zero entry of K positive); params is the
    parameter monomial as ((name, exponent), ...) sorted by name.
    """
    q = list(q)
    n = len(q)
    e = sp.sympify(expr)
    compound = {f: sp.expand_trig(f) for f in e.atoms(sp.cos, sp.sin) if not f.args[0].is_Symbol}
    if compound:
        e = e.xreplace(compound)
    c = [sp.Dummy(f"c{i}") for i in range(n)]
    s = [sp.Dummy(f"s{i}") for i in range(n)]
    e = e.xreplace({sp.cos(qi): ci for qi, ci in zip(q, c)})
    e = e.xreplace({sp.sin(qi): si for qi, si in zip(q, s)})
    params = sorted(e.free_symbols - set(c) - set(s), key=lambda x: x.name)
    if set(params) & set(q):
        raise ValueError("the joint angles may only appear inside cos/sin")
    R, *_ = ring(c + s + params, sp.QQ)
    P = R.from_expr(e)
    # convert one variable at a time, merging equal keys after each (keeps it small)
    state = {}
    for mon, coef in P.terms():
        key = ((), tuple(zip(mon[:n], mon[n:2 * n])), mon[2 * n:])
        state[key] = (Fraction(int(coef.numerator), int(coef.denominator)), Fraction(0))
    for _ in range(n):
        new = {}
        for (K, rest, pe), v in state.items():
            (a, b), rest2 = rest[0], rest[1:]
            for k, g in _cs_series(a, b):
                p = _cmul(v, g)
                key = (K + (k,), rest2, pe)
                o = new.get(key, _ZERO)
                new[key] = (o[0] + p[0], o[1] + p[1])
        state = {k: v for k, v in new.items() if v != _ZERO}
    out = {}
    for (K, _, pe), g in state.items():
        mono = tuple((p.name, x) for p, x in zip(params, pe) if x)
        lead = next((k for k in K if k), 0)
        if lead == 0:
            assert g[1] == 0, "a real expression has a real constant term"
            out[("1", K, mono)] = g[0]
        elif lead > 0:                     # g z^K + conj(g) z^-K = 2 Re g cos - 2 Im g sin
            if g[0]:
                out[("cos", K, mono)] = 2 * g[0]
            if g[1]:
                out[("sin", K, mono)] = -2 * g[1]
    return out


def derivative(series: dict, j: int) -> dict:
    """d/dq_j of a Fourier form (0-based j)."""
    out = {}
    for (kind, K, mono), v in series.items():
        k = K[j]
        if kind == "1" or k == 0:
            continue
        if kind == "cos":                   # d cos(K.q) = -k sin(K.q)
            key, val = ("sin", K, mono), -k * v
        else:
            key, val = ("cos", K, mono), k * v
        out[key] = out.get(key, 0) + val
    return {k: v for k, v in out.items() if v}


def combine(*pairs) -> dict:
    """sum of coefficient * series over (coefficient, series) pairs."""
    out = {}
    for coef, series in pairs:
        for key, v in series.items():
            out[key] = out.get(key, 0) + Fraction(coef) * v
    return {k: v for k, v in out.items() if v}


# ----------------------------------------------------------------------------------------------
# rendering (the doc's format: sympy-parsable, one term per line, the paper's term order)
# ----------------------------------------------------------------------------------------------

def _angle(K, q):
    return sum(k * qi for k, qi in zip(K, q))


def term_expr(key, value, q) -> sp.Expr:
    kind, K, mono = key
    factor = {"1": sp.Integer(1), "cos": sp.cos(_angle(K, q)), "sin": sp.sin(_angle(K, q))}[kind]
    m = sp.Mul(*[sp.Symbol(name) ** x for name, x in mono])
    return sp.Rational(value.numerator, value.denominator) * m * factor



def to_expr(series: dict, q) -> sp.Expr:
    """The series as one sympy expression (parameters as plain symbols of their names)."""
    return sp.Add(*[term_expr(key, value, q) for key, value in series.items()])


def is_zero(expr, q) -> bool:
    """True iff `expr` vanishes identically in q (given sin^2 + cos^2 = 1)."""
    return not fourier(expr, q)


def equal(a, b, q) -> bool:
    """True iff a and b are the same trig polynomial. Parameters are told apart by name, so
    a parsed `a1` equals a derivation's Symbol("a1", positive=True)."""
    return fourier(a, q) == fourier(b, q)
