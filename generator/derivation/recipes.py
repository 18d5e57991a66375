"""How each function of the C API is derived from the dynamics: one Recipe per tape-derived
registry entry (generator/emission/api.py), keyed by its name. A recipe's derive callable asks the
dynamics (planar.py's PlanarDynamics or spatial/dynamics.py's SpatialDynamics) for the outputs
and returns its variants (derivation.ir.Derived), among which the code builder
(c_functions.build_functions) keeps the cheapest; an entry point of `parts` merges those
functions' chosen variants on one tape instead. The registry says what a function is in C;
this module says how it is computed, and imports nothing of the registry.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import sympy as sp

from .arrays import array_symbols
from .ir import ColumnLoop, Derived, Phase
from .ldlt import ldlt_factor, solve_factored
from .tree import blocks, dof_parents, factor_fill, is_serial, subtree_ends
from .planar import PlanarDynamics
from .spatial.dynamics import SpatialDynamics

# A pivot below this fraction of its bound (max_q H_ii) is reported as "not positive
# definite": H is then singular to working precision and qdd would be noise.
PIVOT_TOLERANCE = {"double": sp.Rational(1, 2**40), "float": sp.Rational(1, 2**20)}

# Time per operation of each forward-dynamics shape, relative (bench/run_bench.py, planar arm,
# both flag sets): the unrolled LDL^T's short dependency chains run ~20 % faster per operation
# than the articulated-body recursion's long ones (n = 7: 512 ops in 131 ns against 509 in 153).
FORWARD_DYNAMICS_SPEED = {"ldlt": 0.8, "aba": 1.0}
# A branched tree's: its L^T D L has no such edge (bench/run_bench.py --robots solo12
# --floating-base, -O2 and -O3 -march=native, ns per operation of the tree LDL^T / of the
# articulated-body algorithm: Solo12 1.08, 1.04; floating 0.97, 1.00), so its operations decide.
TREE_FORWARD_DYNAMICS_SPEED = {"ldlt": 1.0, "aba": 1.0}

# The shapes printed latency-scheduled on a serial chain: the articulated-body recursion ran
# slower scheduled than in tape order (the Panda's 207 -> 204 ns at -O2 but 182 -> 198 ns at -O3
# -march=native, the xArm7's 313 ns at -O2), the LDL^T faster (188 -> 149, 182 -> 129 ns).
SCHEDULED_SHAPES = frozenset({"ldlt"})

FORWARD_DYNAMICS_NOTES = {
    "ldlt": "by an unrolled LDL^T solve of H",
    "aba": "by the unrolled articulated-body algorithm, O(n)",
}


@dataclass(frozen=True, kw_only=True)
class Context:
    """The symbols and choices a derivation needs besides the dynamics."""
    tau: tuple
    precision: str
    forward_dynamics: str
    unrolled_max_dof: int
    sizes: object                              # the chain's sizes (c_functions.Sizes): its base parameters
    potential_relative_to_zero: bool = False   # V - V(q = 0): the base parameters fix no constant


@dataclass(frozen=True, kw_only=True)
class Recipe:
    derive: Callable | None = None     # (dynamics, Context) -> [Derived, ...] (variants)
    parts: tuple[str, ...] = ()        # or: these functions' chosen variants on one tape, their
                                       # shared work printed once
    form_free: bool = True             # outputs mean the same from either derivation (planar or
                                       # spatial), so both may offer variants (not the kinematics'
                                       # layouts, not V's reference height, not the regressors'
                                       # parameter layouts)
    dynamics: tuple[type, ...] = (PlanarDynamics, SpatialDynamics)   # the dynamics that offer it

    def offered_by(self, dynamics) -> bool:
        return isinstance(dynamics, self.dynamics)


def _flat(matrix):
    return [v for row in matrix for v in row]


def _matrix(method: str, output: str, kernel: str):
    """An O(n^2) output: unrolled, or beyond the dynamics' unrolled limit, its loop form: per-link
    vectors finished by a kernels.j2 loop, or a column loop."""
    def derive(d, ctx):
        if d.n <= d.unrolled_limit.get(method, ctx.unrolled_max_dof):
            return [Derived({output: _flat(getattr(d, method)())})]
        loop = getattr(d, f"{method}_loop")()
        if isinstance(loop, ColumnLoop):
            return [Derived({}, columns=loop)]
        return [Derived({}, phases=(Phase(tuple(loop), kernel),))]
    return derive


def _one(output: str, method: str, flat: bool = False):
    """The single output `output` = the dynamics' `method`() (row-major if `flat`)."""
    def derive(d, ctx):
        value = getattr(d, method)()
        return [Derived({output: _flat(value) if flat else value})]
    return derive


def _checked_guards(pivots, thresholds):
    """(pivot, threshold) guards for the C; a pivot and bound that are both numbers are
    decided here (the pivot must clear its bound), the rest at run time."""
    guards = []
    for pivot, threshold in zip(pivots, map(sp.sympify, thresholds)):
        if not (pivot.is_Number and threshold.is_Number):
            guards.append((pivot, threshold))
        elif not pivot > threshold:
            raise ValueError("the model's mass matrix is singular for every q: give the last "
                             "body a positive inertia or a centre of mass off its joint axis")
    return tuple(guards)


def _ldlt_within_auto(d) -> bool:
    """Whether auto derives the LDL^T at all: while its factorisation (tree.factor_fill, with the
    tree's sparsity) costs no more than that of a serial chain of d.auto_ldlt_max_dof joints. A
    tree of short branches keeps it well beyond that many joints (TALOS fixed, 44: 1008 against
    1330 multiply-adds for 20; its LDL^T, 12644 operations against ABA's 12752, measured 0.95x
    ABA's time at -O2 and 0.91x at -O3 -march=native), a floating base's deep one does not
    (TALOS floating: 3395)."""
    return factor_fill(d.dof_parents) <= factor_fill(tuple(range(-1, d.auto_ldlt_max_dof - 1)))


def _forward_dynamics(d, ctx):
    if ctx.forward_dynamics != "auto":
        methods = [m for m in d.forward_dynamics_methods if m == ctx.forward_dynamics]
    elif _ldlt_within_auto(d) or "aba" not in d.forward_dynamics_methods:
        methods = list(d.forward_dynamics_methods)
    else:
        methods = ["aba"]
    if not methods:
        return []
    speed = FORWARD_DYNAMICS_SPEED if is_serial(d.dof_parents) else TREE_FORWARD_DYNAMICS_SPEED
    variants = []
    for method, (qdd, pivots, thresholds) in zip(
            methods, d.forward_dynamics(ctx.tau, methods, PIVOT_TOLERANCE[ctx.precision])):
        variants.append(Derived({"qdd": list(qdd)}, note=FORWARD_DYNAMICS_NOTES[method],
                                speed=speed[method], scheduled=method in SCHEDULED_SHAPES,
                                guards=_checked_guards(pivots, thresholds)))
    return variants


def _derivatives_looped(d, ctx) -> bool:
    """Whether the O(n^2) derivative matrices come from per-link vectors and a loop
    (templates/kernels.j2 derivative_pairs) rather than unrolled code."""
    return d.n > d.unrolled_limit.get("derivatives", ctx.unrolled_max_dof)


def _inverse_dynamics_derivatives(d, ctx):
    if _derivatives_looped(d, ctx):
        return [Derived({}, phases=(Phase(tuple(d.derivatives_loop()), "derivative_pairs", ("dtau_dq", "dtau_dqd")),))]
    dq, dqd = d.inverse_dynamics_derivatives()
    return [Derived({"dtau_dq": _flat(dq), "dtau_dqd": _flat(dqd)})]


def _forward_dynamics_derivatives(d, ctx):
    """Phases: qdd by an unrolled LDL^T solve of H (pivots checked as forward_dynamics') into
    its output array; dtau/dq and dtau/dqd at those accelerations (the inverse dynamics
    derivatives' own expressions, which read qdd[i]) left in dqdd_dq and dqdd_dqd; a loop
    making dqdd/dq = -H^-1 dtau/dq, dqdd/dqd = -H^-1 dtau/dqd and H^-1 = dqdd/dtau from the
    same factors (O(n^3) with a small constant: loops, as that much straight-line code takes
    gcc minutes). A branched tree's factors are the tree L^T D L (ldlt.py), without fill-in, and
    its loop walks the parent array (of the velocity coordinates, tree.dof_parents): O(n^2 d),
    d the tree's depth, each block of trees on its own columns (tree.blocks); its dtau/dq and
    dtau/dqd come from a call of inverse_dynamics_derivatives at qdd. n is nv: the
    derivatives with respect to q are along v-space increments (q (+) dv, Pinocchio's). Beyond the unrolled size the same with the articulated-body
    factorisation instead, O(n) per column."""
    n, tolerance = d.n, PIVOT_TOLERANCE[ctx.precision]
    if _derivatives_looped(d, ctx):
        # O(n^2) in all: qdd by the articulated-body algorithm, whose factors then solve for
        # each column of dtau/dq, dtau/dqd and the identity at O(n)
        qdd, pivots, thresholds, factors = d.forward_dynamics_factors(ctx.tau, tolerance)
        return [Derived({}, guards=_checked_guards(pivots, thresholds), phases=(
            Phase((("qdd", qdd),) + tuple(factors)),
            Phase(tuple(d.derivatives_loop()), "derivative_pairs", ("dqdd_dq", "dqdd_dqd")),
            Phase((), "articulated_solves")))]
    rhs, thresholds = d.forward_dynamics_rhs(ctx.tau, tolerance)
    # a branched tree's H = L^T D L has no fill-in, and its tail loop follows the parent array
    parents = dof_parents(d.model.parents, d.model.idx_v, d.model.nv)     # (a free joint's are serial)
    parents = None if is_serial(parents) else parents
    factors = ldlt_factor(d.tape, d.mass_matrix(), parents)
    qdd = solve_factored(d.tape, factors, rhs)
    # the tail loop reads L below the diagonal of dqdd_dtau (where it leaves H^-1) and 1/D
    # (a tree's 0 where j is not an ancestor of i: its tail reads whole columns of a subtree)
    L = [(0 if factors.L[i][j] is None else factors.L[i][j]) if j < i else None for i in range(n) for j in range(n)]
    guards, first = _checked_guards(factors.D, thresholds), (("qdd", qdd), ("dqdd_dtau", L), ("Dinv", factors.Dinv))
    if parents is None:
        dq, dqd = d.inverse_dynamics_derivatives()
        return [Derived({}, guards=guards, phases=(
            Phase(first), Phase((("dqdd_dq", _flat(dq)), ("dqdd_dqd", _flat(dqd))), "forward_dynamics_tail")))]
    # A tree's dtau/dq and dtau/dqd come from a call of inverse_dynamics_derivatives at qdd
    # rather than a second unrolled copy of its code, whose kinematics the call repeats: gcc
    # -O2 compiled TALOS's (44 DOF) function in 35.9 s and 1.16 GB with the copy, 3.4 s and
    # 0.22 GB with the call. With the tail by blocks (kernels.j2) it ran in (us, before ->
    # after, -O2 | -O3 -march=native): Solo12 1.51 -> 1.26 | 1.02 -> 1.10, Solo12 floating
    # 5.83 -> 5.31 | 3.61 -> 3.66, TALOS 25.8 -> 21.2 (-O2); 3 interleaved rounds on a
    # loaded machine, spread < 2 %.
    return [Derived({}, guards=guards, phases=(
        Phase(first, "call_function", ("inverse_dynamics_derivatives", ("q", "qd", "qdd", "dqdd_dq", "dqdd_dqd"))),
        Phase((), "forward_dynamics_tree_tail", (parents, subtree_ends(parents), blocks(parents)))))]


def _potential_energy(d, ctx):
    V = d.potential_energy()
    if ctx.potential_relative_to_zero:
        V = d.tape.define(V - d.potential_energy_at_zero())
    return [Derived({"return": [V]})]


def _base_regressor(d, ctx):
    return [Derived({"Yb": _flat(d.regressor(ctx.sizes.base.independent))})]


def _contact(method: str, outputs: tuple[str, str], *inputs):
    """contact_dynamics or contact_impulse: the dynamics' `method` with the mask `active` (a
    real per contact), the pivots of H and of the contacts' Lambda checked."""
    def derive(d, ctx):
        active = array_symbols("active", len(d.model.contacts))
        *values, pivots, thresholds = getattr(d, method)(*(getattr(ctx, i) for i in inputs), active,
                                                         PIVOT_TOLERANCE[ctx.precision])
        return [Derived(dict(zip(outputs, map(list, values))), guards=_checked_guards(pivots, thresholds))]
    return derive


RECIPES: dict[str, Recipe] = {
    "mass_matrix": Recipe(derive=_matrix("mass_matrix", "H", "mass_matrix")),
    "coriolis_matrix": Recipe(derive=_matrix("coriolis_matrix", "C", "coriolis_matrix")),
    "coriolis": Recipe(derive=_one("c", "coriolis")),
    "gravity": Recipe(derive=_one("G", "gravity")),
    "friction": Recipe(derive=_one("F", "friction")),
    "inverse_dynamics": Recipe(derive=_one("tau", "inverse_dynamics")),
    "kinetic_energy": Recipe(derive=lambda d, ctx: [Derived({"return": [d.kinetic_energy()]})]),
    "potential_energy": Recipe(derive=_potential_energy, form_free=False),
    "forward_kinematics": Recipe(derive=lambda d, ctx: [Derived(d.forward_kinematics())], form_free=False),
    "tip_jacobian": Recipe(derive=lambda d, ctx: [Derived({"J": d.tip_jacobian()})], form_free=False),
    "frame_placements": Recipe(derive=_one("X", "frame_placements"), form_free=False, dynamics=(SpatialDynamics,)),
    "frame_jacobians": Recipe(derive=_one("J", "frame_jacobians"), form_free=False, dynamics=(SpatialDynamics,)),
    "frame_accelerations_drift": Recipe(derive=_one("a", "frame_accelerations_drift"), form_free=False,
                                        dynamics=(SpatialDynamics,)),
    "center_of_mass": Recipe(derive=lambda d, ctx: [Derived(d.center_of_mass())], form_free=False,
                             dynamics=(SpatialDynamics,)),
    "forward_dynamics": Recipe(derive=_forward_dynamics),
    "dynamics": Recipe(parts=("mass_matrix", "coriolis", "gravity")),
    "inverse_dynamics_derivatives": Recipe(derive=_inverse_dynamics_derivatives),
    "forward_dynamics_derivatives": Recipe(derive=_forward_dynamics_derivatives),
    "regressor": Recipe(derive=_one("Y", "regressor", flat=True), form_free=False),
    "base_regressor": Recipe(derive=_base_regressor, form_free=False),
    "centroidal_momentum_matrix": Recipe(derive=_one("A", "centroidal_momentum_matrix"), form_free=False,
                                         dynamics=(SpatialDynamics,)),
    "centroidal_momentum_drift": Recipe(derive=_one("dh", "centroidal_momentum_drift"), form_free=False,
                                        dynamics=(SpatialDynamics,)),
    "contact_dynamics": Recipe(derive=_contact("contact_dynamics", ("qdd", "lambda"), "tau"),
                               dynamics=(SpatialDynamics,)),
    "contact_impulse": Recipe(derive=_contact("contact_impulse", ("v_plus", "impulse")),
                              dynamics=(SpatialDynamics,)),
}
