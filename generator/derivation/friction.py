"""Joint friction torques: viscous b qd plus Coulomb fc sign(qd), or fc tanh(qd / eps)."""
from __future__ import annotations

import sympy as sp

from .arm import PlanarArm


def friction(arm: PlanarArm, qd):
    """Joint friction torques b qd + fc sign(qd), or fc tanh(qd / eps) where eps > 0."""
    d, p, out = arm.tape.define, arm.p, []
    for i in range(arm.n):
        eps = sp.sympify(p.smoothing[i])
        if eps.is_Number:
            coulomb = sp.sign(qd[i]) if eps == 0 else sp.tanh(qd[i] / eps)
        else:     # chosen at run time: the smoothing is a parameter
            coulomb = sp.Piecewise((sp.tanh(qd[i] / eps), eps > 0), (sp.sign(qd[i]), True))
        out.append(d(p.viscous[i] * qd[i] + p.coulomb[i] * coulomb))
    return out
