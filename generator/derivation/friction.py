"""Joint friction torques: viscous b qd plus Coulomb fc sign(qd), or fc tanh(qd / eps).

The same law for every joint kind and every chain: it reads only the per-joint viscous,
coulomb and smoothing parameters of a planar or a spatial parameter set, a joint's for each of
its degrees of freedom.
"""
from __future__ import annotations

import sympy as sp

from .tape import Tape


def friction(tape: Tape, params, qd, joints=None):
    """Joint friction torques b qd + fc sign(qd), or fc tanh(qd / eps) where eps > 0, per entry
    k of qd with the parameters of joint joints[k] (default: joint k)."""
    d, out = tape.define, []
    for k, i in enumerate(joints or range(len(qd))):
        eps = sp.sympify(params.smoothing[i])
        if eps.is_Number:
            coulomb = sp.sign(qd[k]) if eps == 0 else sp.tanh(qd[k] / eps)
        else:     # chosen at run time: the smoothing is a parameter
            coulomb = sp.Piecewise((sp.tanh(qd[k] / eps), eps > 0), (sp.sign(qd[k]), True))
        out.append(d(params.viscous[i] * qd[k] + params.coulomb[i] * coulomb))
    return out
