"""Unrolled LDL^T factorisation of a symmetric positive definite matrix on a Tape.

Dense (a serial chain, or no tree given): H = L D L^T with unit lower-triangular L,
eliminated from the first index to the last; then H x = b is L y = b, x = L^-T (D^-1 y), and
H^-1 = L^-T D^-1 L^-1. No square roots; one division per pivot. The pivots are returned so
the caller can reject an H that is not positive definite (a pivot <= 0) before dividing.

Kinematic tree (parents, lambda(i) < i, not serial): the mass matrix has H_ij = 0 unless one
of i, j supports the other, and H = L^T D L eliminated from the last index to the first has
no fill-in (Featherstone, "Efficient factorization of the joint-space inertia matrix for
branched kinematic trees", IJRR 2005): L unit lower triangular with L_ij != 0 (j < i) only
for j an ancestor of i. With W_ij = D_i L_ij,

  W_ij = H_ij - sum_k L_ki W_kj,   D_i = W_ii,   L_ij = W_ij / D_i,

j = i or an ancestor of i, the sums over the descendants k of i (every k on whose support
path both i and j lie): each row costs (its depth) x (its subtree), not n^2. Then H x = b
is L^T y = b (leaves to base), z = D^-1 y, L x = z (base to leaves), and
H^-1 = L^-1 D^-1 L^-T, L^-1 with L's pattern. The pivots are D_i of joint i in both forms
(pivots[i] belongs to joint i); the dense form computes them first to last, the tree form
last to first.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .tape import Tape
from .tree import ancestors, is_serial, subtree


@dataclass(frozen=True)
class LDLT:
    L: list          # L[i][j], j < i (unit diagonal not stored; None where L is 0 on a tree)
    D: list          # the pivots, D[i] joint i's
    Dinv: list
    parents: tuple | None = None     # a branched tree's: H = L^T D L; None: dense, H = L D L^T


def ldlt_factor(tape: Tape, H, parents=None) -> LDLT:
    if parents is not None and not is_serial(parents):
        return _tree_factor(tape, H, tuple(parents))
    d, n = tape.define, len(H)
    L = [[None] * n for _ in range(n)]
    W = [[None] * n for _ in range(n)]     # W_ij = L_ij D_j, shared by D and L updates
    D, Dinv = [None] * n, [None] * n
    for j in range(n):
        D[j] = d(H[j][j] - sp.Add(*(L[j][k] * W[j][k] for k in range(j))))
        Dinv[j] = d(1 / D[j])
        for i in range(j + 1, n):
            W[i][j] = d(H[i][j] - sp.Add(*(W[i][k] * L[j][k] for k in range(j))))
            L[i][j] = d(W[i][j] * Dinv[j])
    return LDLT(L, D, Dinv)


def _tree_factor(tape: Tape, H, parents) -> LDLT:
    d, n = tape.define, len(H)
    L = [[None] * n for _ in range(n)]
    W = [[None] * n for _ in range(n)]     # W_ij = D_i L_ij, j = i or an ancestor of i
    D, Dinv = [None] * n, [None] * n
    for i in reversed(range(n)):
        below = subtree(parents, i)[1:]
        for j in (i, *ancestors(parents, i)):
            W[i][j] = d(H[i][j] - sp.Add(*(L[k][i] * W[k][j] for k in below)))
        D[i] = W[i][i]
        Dinv[i] = d(1 / D[i])
        for j in ancestors(parents, i):
            L[i][j] = d(W[i][j] * Dinv[i])
    return LDLT(L, D, Dinv, parents)


def ldlt_solve(tape: Tape, H, b, parents=None):
    """Return (x, pivots) with H x = b; pivots[j] = D_j, joint j's (module doc: their order)."""
    f = ldlt_factor(tape, H, parents)
    return solve_factored(tape, f, b), f.D


def solve_factored(tape: Tape, f: LDLT, b):
    return finish_solve(tape, f, half_solve(tape, f, b))


def half_solve(tape: Tape, f: LDLT, b):
    """The first half of H x = b: y = L^-1 b (dense) or L^-T b (a tree, leaves to base: y_i =
    b_i - sum over the rows k below i of L_ki y_k). Either way H^-1 = G^T D^-1 G with G the
    half solve, so x^T H^-1 z = y^T D^-1 y' of the two halves; on a tree y keeps b's support
    when b is nonzero on a body's ancestors only (a frame's Jacobian row): only they are below
    a nonzero entry."""
    d, n, L = tape.define, len(b), f.L
    y = [None] * n
    if f.parents is not None:
        for i in reversed(range(n)):
            y[i] = d(b[i] - sp.Add(*(L[k][i] * y[k] for k in subtree(f.parents, i)[1:])))
        return y
    for i in range(n):
        y[i] = d(b[i] - sp.Add(*(L[i][k] * y[k] for k in range(i))))
    return y


def finish_solve(tape: Tape, f: LDLT, y):
    """x = G^T D^-1 y from a half solve's y (dense: L^T x = D^-1 y, last to first; a tree:
    L x = D^-1 y base to leaves, x_i = y_i / D_i - sum over the ancestors j of L_ij x_j)."""
    d, n, L = tape.define, len(y), f.L
    x = [None] * n
    if f.parents is not None:
        for i in range(n):
            x[i] = d(y[i] * f.Dinv[i] - sp.Add(*(L[i][j] * x[j] for j in ancestors(f.parents, i))))
        return x
    for i in reversed(range(n)):
        x[i] = d(y[i] * f.Dinv[i] - sp.Add(*(L[k][i] * x[k] for k in range(i + 1, n))))
    return x


def inverse_factored(tape: Tape, f: LDLT):
    """H^-1 (n x n nested, symmetric) as L^-T D^-1 L^-1: L^-1 by forward substitution, then
    each entry of the upper triangle once, about n^3 / 3 multiply-adds in all (a tree's:
    L^-1 D^-1 L^-T, _tree_inverse)."""
    if f.parents is not None:
        return _tree_inverse(tape, f)
    d, n, L = tape.define, len(f.D), f.L
    Li = [[None] * n for _ in range(n)]        # L^-1, unit lower triangular
    for j in range(n):
        for i in range(j + 1, n):
            Li[i][j] = d(-L[i][j] - sp.Add(*(L[i][k] * Li[k][j] for k in range(j + 1, i))))
    scaled = [[f.Dinv[k] if k == i else d(f.Dinv[k] * Li[k][i]) if k > i else None for i in range(n)]
              for k in range(n)]             # D^-1 L^-1, row k
    Hinv = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            Hinv[i][j] = Hinv[j][i] = d(sp.Add(*(scaled[k][i] * (1 if k == j else Li[k][j])
                                                for k in range(j, n))))
    return Hinv


def _tree_inverse(tape: Tape, f: LDLT):
    """H^-1 = M D^-1 M^T with M = L^-1 (a tree's L^-1 has L's pattern: M_ij for j an ancestor
    of i, M_ij = -L_ij - sum over the ancestors k of i below j of L_ik M_kj), so entry (i, j)
    sums over the common ancestors k of i and j (i and j included): dense where two bodies
    share an ancestor (bodies on two branches share their ancestors' accelerations)."""
    d, n, L, parents = tape.define, len(f.D), f.L, f.parents
    M = [[None] * n for _ in range(n)]
    support = []
    for i in range(n):
        up = ancestors(parents, i)
        M[i][i] = 1
        for a, j in enumerate(up):
            M[i][j] = d(-L[i][j] - sp.Add(*(L[i][k] * M[k][j] for k in up[:a])))
        support.append((i, *up))
    Hinv = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            common = [k for k in support[i] if k in support[j]]
            Hinv[i][j] = Hinv[j][i] = d(sp.Add(*(M[i][k] * f.Dinv[k] * M[j][k] for k in common)))
    return Hinv
