"""Joint friction torques: viscous b qd plus Coulomb fc sign(qd), or fc tanh(qd / eps).

The same law for every joint kind and every chain: it reads only the per-joint viscous,
coulomb and smoothing parameters of a planar or a spatial parameter set.
"""
from __future__ import annotations

import sympy as sp

from .tape import Tape


def friction(tape: Tape, params, qd):
    """Joint friction torques b qd + fc sign(qd), or fc tanh(qd / eps) where eps > 0."""
    d, out = tape.define, []
    for i in range(len(qd)):
        eps = sp.sympify(params.smoothing[i])
        if eps.is_Number:
            coulomb = sp.sign(qd[i]) if eps == 0 else sp.tanh(qd[i] / eps)
        else:     # chosen at run time: the smoothing is a parameter
            coulomb = sp.Piecewise((sp.tanh(qd[i] / eps), eps > 0), (sp.sign(qd[i]), True))
        out.append(d(params.viscous[i] * qd[i] + params.coulomb[i] * coulomb))
    return out
