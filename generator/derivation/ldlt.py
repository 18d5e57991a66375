"""Unrolled LDL^T solve of a symmetric positive definite system on a Tape.

H = L D L^T with unit lower-triangular L, then L y = b, x = L^-T (D^-1 y). No square roots;
one division per pivot. The pivots are returned so the caller can reject an H that is not
positive definite (a pivot <= 0) before dividing by it.
"""
from __future__ import annotations

import sympy as sp

from ..expression_graph import Tape


def ldlt_solve(tape: Tape, H, b):
    """Return (x, pivots) with H x = b; pivots[j] = D_j, in the order they are needed."""
    d, n = tape.define, len(b)
    L = [[None] * n for _ in range(n)]
    W = [[None] * n for _ in range(n)]     # W_ij = L_ij D_j, shared by D and L updates
    D, Dinv = [None] * n, [None] * n
    for j in range(n):
        D[j] = d(H[j][j] - sp.Add(*(L[j][k] * W[j][k] for k in range(j))))
        Dinv[j] = d(1 / D[j])
        for i in range(j + 1, n):
            W[i][j] = d(H[i][j] - sp.Add(*(W[i][k] * L[j][k] for k in range(j))))
            L[i][j] = d(W[i][j] * Dinv[j])
    y = [None] * n
    for i in range(n):
        y[i] = d(b[i] - sp.Add(*(L[i][k] * y[k] for k in range(i))))
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = d(y[i] * Dinv[i] - sp.Add(*(L[k][i] * x[k] for k in range(i + 1, n))))
    return x, D
