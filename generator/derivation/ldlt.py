"""Unrolled LDL^T factorisation of a symmetric positive definite matrix on a Tape.

H = L D L^T with unit lower-triangular L; then H x = b is L y = b, x = L^-T (D^-1 y), and
H^-1 = L^-T D^-1 L^-1. No square roots; one division per pivot. The pivots are returned so
the caller can reject an H that is not positive definite (a pivot <= 0) before dividing.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .tape import Tape


@dataclass(frozen=True)
class LDLT:
    L: list          # L[i][j], j < i (unit diagonal not stored)
    D: list          # the pivots, in the order they are needed
    Dinv: list


def ldlt_factor(tape: Tape, H) -> LDLT:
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


def ldlt_solve(tape: Tape, H, b):
    """Return (x, pivots) with H x = b; pivots[j] = D_j, in the order they are needed."""
    f = ldlt_factor(tape, H)
    return solve_factored(tape, f, b), f.D


def solve_factored(tape: Tape, f: LDLT, b):
    d, n, L = tape.define, len(b), f.L
    y = [None] * n
    for i in range(n):
        y[i] = d(b[i] - sp.Add(*(L[i][k] * y[k] for k in range(i))))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = d(y[i] * f.Dinv[i] - sp.Add(*(L[k][i] * x[k] for k in range(i + 1, n))))
    return x


def inverse_factored(tape: Tape, f: LDLT):
    """H^-1 (n x n nested, symmetric) as L^-T D^-1 L^-1: L^-1 by forward substitution, then
    each entry of the upper triangle once, about n^3 / 3 multiply-adds in all."""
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
