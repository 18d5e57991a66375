"""Decide polynomial trigonometric identities exactly, without simplify/trigsimp.

An expression polynomial in cos/sin of (integer combinations of) the joint angles q_i,
with arbitrary polynomial/rational coefficients in other symbols, is rewritten as a
polynomial in c_i = cos q_i, s_i = sin q_i (expand_trig turns cos(q4 + q5) etc. into
products) and reduced modulo the ideal {s_i^2 + c_i^2 - 1}: every s_i^(2h+e) becomes
s_i^e (1 - c_i^2)^h. The generators s_i^2 + c_i^2 - 1 have pairwise coprime leading terms,
so they form a Groebner basis and the result -- linear in each s_i -- is a canonical normal
form: the expression is identically zero iff the normal form is 0.
"""
from __future__ import annotations

from math import comb

import sympy as sp
from sympy.polys.rings import ring as _poly_ring

__all__ = ["trig_normal_form", "trig_identity_is_zero", "trig_equal"]


def _cs_symbols(q):
    c = [sp.Dummy(f"c_{qi}") for qi in q]
    s = [sp.Dummy(f"s_{qi}") for qi in q]
    return c, s


def _to_poly_dict(e, gens):
    """({monomial: coefficient}, domain) of ``e`` as a polynomial whose generators begin
    with ``gens`` (further generators: the other symbols, when they enter polynomially).

    sympy's sparse-polynomial ring builds the polynomial by ring arithmetic on the
    expression tree, far faster than Expr.expand() on large sums; expressions whose
    coefficients are not polynomial in the other symbols go through Poly instead.
    """
    others = sorted(e.free_symbols - set(gens), key=lambda x: x.name)
    try:
        R, *_ = _poly_ring(list(gens) + others, sp.QQ)
        return dict(R.from_expr(e)), sp.QQ, list(gens) + others
    except Exception:
        P = sp.Poly(e, *gens)
        return P.rep.to_dict(), P.get_domain(), list(gens)


def _reduced_dict(expr, q):
    """Normal form as {monomial: coefficient}; monomials start with (s_1..s_n, c_1..c_n)."""
    q = list(q)
    n = len(q)
    c, s = _cs_symbols(q)
    e = sp.sympify(expr)
    # cos/sin of sums -> products of cos/sin of single angles (only those atoms)
    compound = {f: sp.expand_trig(f) for f in e.atoms(sp.cos, sp.sin) if not f.args[0].is_Symbol}
    if compound:
        e = e.xreplace(compound)
    e = e.xreplace({sp.cos(qi): ci for qi, ci in zip(q, c)})
    e = e.xreplace({sp.sin(qi): si for qi, si in zip(q, s)})
    left = e.free_symbols & set(q)
    if left:
        raise ValueError(f"{sorted(map(str, left))} still appear outside cos/sin of single "
                         "angles; the expression is not a trigonometric polynomial in q")
    terms, dom, gens = _to_poly_dict(e, s + c)
    acc = {}
    for monom, coeff in terms.items():
        # s_i^(2h+r) -> s_i^r (1 - c_i^2)^h, expanded binomially into c_i's exponent
        partial = {monom: coeff}
        for i in range(n):
            h = monom[i] // 2
            if not h:
                continue
            new = {}
            for mon, cf in partial.items():
                for t in range(h + 1):
                    m2 = list(mon)
                    m2[i] -= 2 * h
                    m2[n + i] += 2 * t
                    m2 = tuple(m2)
                    new[m2] = new.get(m2, dom.zero) + cf * dom.convert(comb(h, t) * (-1) ** t)
            partial = new
        for mon, cf in partial.items():
            acc[mon] = acc.get(mon, dom.zero) + cf
    acc = {k: v for k, v in acc.items() if v}
    return acc, dom, gens


def trig_normal_form(expr, q):
    """Canonical form (as a sympy expression in cos q_i, sin q_i) modulo sin^2 + cos^2 = 1."""
    q = list(q)
    acc, dom, gens = _reduced_dict(expr, q)
    n = len(q)
    back = [sp.sin(qi) for qi in q] + [sp.cos(qi) for qi in q] + gens[2 * n:]
    terms = []
    for mon, cf in acc.items():
        t = dom.to_sympy(cf)
        for g, e in zip(back, mon):
            if e:
                t = t * g ** e
        terms.append(t)
    return sp.Add(*terms)


def trig_identity_is_zero(expr, q) -> bool:
    """True iff ``expr`` vanishes identically in q (given sin^2 q_i + cos^2 q_i = 1)."""
    acc, _, _ = _reduced_dict(expr, q)
    return not acc


def trig_equal(a, b, q) -> bool:
    return trig_identity_is_zero(sp.sympify(a) - sp.sympify(b), q)
