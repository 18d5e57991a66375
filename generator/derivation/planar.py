"""The planar arm's dynamics behind the API's one interface (see generator/emission/api.py).

A specialised fast path: vectors in the plane, link angles by angle addition, and the
base-rotation-invariant quantities (H, C, C qd, tau, T) in link 1's frame. The spatial
chain (derivation/spatial) implements the same methods.
"""
from __future__ import annotations

import sympy as sp

from .tape import Tape
from .arm import PlanarArm
from .articulated_body import articulated_body_factors, articulated_body_forward_dynamics
from .coriolis import coriolis_matrix, coriolis_vectors
from .energy import gravity, kinetic_energy, potential_energy
from .friction import friction as joint_friction
from .kinematics import joint_positions, tip_jacobian
from .layout import PLANAR
from .ldlt import ldlt_solve
from .mass_matrix import mass_matrix, mass_matrix_diagonal
from .newton_euler import newton_euler
from .parameters import Parameters
from .regressor import LinearInParameters, planar_linear_parameters
from .spatial.derivatives import ChainDerivatives, planar_pair_vectors
from .spatial.frames import SpatialChain


class PlanarDynamics(LinearInParameters, ChainDerivatives):
    kind = "planar"
    layout = PLANAR          # the kinematics' C layout (derivation/layout.py)
    forward_dynamics_methods = ("ldlt", "aba")
    # Building the O(n^3) LDL^T program is itself slow at large n, where the O(n) algorithm
    # always wins (measured: ABA has fewer operations from n = 7 on), so auto stops there.
    offers = None            # as an alternative derivation: the functions it competes on (None: all)
    # function -> largest n still unrolled (default: the generator's). The derivatives' loop
    # (templates/kernels.j2 derivative_pairs) compiles in a fraction of straight-line code's
    # time (gcc -O2 on planar15 8 s instead of 12, planar20 11 s against 30), and from 11 links
    # on the forward dynamics derivatives are faster with it, by the articulated-body solves,
    # than by the unrolled LDL^T tail (bench/derivatives.py, ns at -O2 / -O3 -march=native:
    # n = 10 looped 1136 / 1056 against unrolled 1270 / 995, n = 11 1395 / 1119 against
    # 1548 / 1293, n = 12 1531 / 1432 against 1917 / 1562), while the inverse dynamics
    # derivatives stay well below their target either way (n = 12: 0.11x Pinocchio's looped).
    unrolled_limit: dict = {"derivatives": 10}
    auto_ldlt_max_dof = 12

    @property
    def dof_parents(self):
        """H's sparsity: a serial chain's parent array."""
        return tuple(range(-1, self.n - 1))

    def __init__(self, tape: Tape, parameters: Parameters, q, qd, qdd, model=None):
        self.tape, self.n, self.model = tape, parameters.n, model
        self.q, self.qd, self.qdd = q, qd, qdd
        # Quantities invariant under a base rotation come cheaper in link 1's frame (measured at
        # n = 7: H 171 -> 143 ops, C 338 -> 284, C qd 184 -> 163, tau 261 -> 242, one sin/cos
        # pair fewer); G, V and the kinematics are cheaper, or only meaningful, in the base frame.
        self.arm = PlanarArm(tape, parameters, q)
        self.body = PlanarArm(tape, parameters, q, frame="link1")
        self._points, self._jacobian = joint_positions(self.arm), tip_jacobian(self.arm)
        self._friction = joint_friction(tape, parameters, qd)
        self._rigid_body_tau = newton_euler(self.body, qd, qdd)
        self._parameters = parameters
        self._chain = None

    @property
    def chain(self) -> SpatialChain:
        """The arm as a chain of link frames, for the derivatives (written once for chains)."""
        if self._chain is None:
            self._chain = SpatialChain.planar(self.tape, self._parameters, self.q)
        return self._chain

    # -- the API's quantities, each a list (matrices row-major, nested) of tape expressions --

    def mass_matrix(self):
        return mass_matrix(self.body)

    def mass_matrix_loop(self):
        """The per-link vectors templates/kernels.j2's mass_matrix loop combines into H."""
        body, h = self.body, self.body.h()
        return [("r_x", [r[0] for r in body.r]), ("r_y", [r[1] for r in body.r]),
                ("h_x", [v[0] for v in h[:-1]]), ("h_y", [v[1] for v in h[:-1]]),
                ("Iz", body.composite_inertias()), ("Hd", mass_matrix_diagonal(body))]

    def coriolis_matrix(self):
        return coriolis_matrix(self.body, self.qd)

    def coriolis_matrix_loop(self):
        """The per-link vectors templates/kernels.j2's coriolis_matrix loop combines into C."""
        body, h = self.body, self.body.h()
        w, hdot, A = coriolis_vectors(body, self.qd)
        return [("r_x", [r[0] for r in body.r]), ("r_y", [r[1] for r in body.r]),
                ("h_x", [v[0] for v in h[:-1]]), ("h_y", [v[1] for v in h[:-1]]),
                ("hd_x", [v[0] for v in hdot[:-1]]), ("hd_y", [v[1] for v in hdot[:-1]]),
                ("w", w), ("A", A)]

    def coriolis(self):
        return newton_euler(self.body, self.qd, [0] * self.n, gravity=False)

    def gravity(self):
        return gravity(self.arm)

    def friction(self):
        return self._friction

    def inverse_dynamics(self):
        return [self.tape.define(t + f) for t, f in zip(self._rigid_body_tau, self._friction)]

    def kinetic_energy(self):
        return kinetic_energy(self.body, self.qd)

    def potential_energy(self):
        return potential_energy(self.arm)

    def potential_energy_at_zero(self):
        """V at q = 0 (parameters only)."""
        return potential_energy(PlanarArm(self.tape, self.arm.p, [0] * self.n))

    def twin(self, theta):
        return PlanarDynamics(self.tape, planar_linear_parameters(self.model, theta, like=self.arm.p),
                              self.q, self.qd, self.qdd, self.model)

    def forward_kinematics(self):
        """joints: (x, y) of joints 1..n; tip_pose: (x, y, angle of the last link)."""
        points = self._points
        return {"joints": [c for o in points[:self.n] for c in o],
                "tip_pose": [points[self.n][0], points[self.n][1], self.tape.define(sp.Add(*self.q))]}

    def tip_jacobian(self):
        return [v for row in self._jacobian for v in row]

    def forward_dynamics(self, tau, methods, tolerance):
        """[(qdd, pivots, thresholds)] per method: pivot i belongs to joint i and must exceed
        threshold i (tolerance times the largest H_ii over q, a parameter-only bound)."""
        n, d = self.n, self.tape.define
        bias = newton_euler(self.body, self.qd, [0] * n)
        drive = [d(tau[i] - self._friction[i]) for i in range(n)]   # torque left after friction
        # parameter-only, so defined ahead of the pivots they are checked against
        thresholds = [d(tolerance * b) for b in self.arm.diagonal_bounds()]
        solvers = {
            "ldlt": lambda: ldlt_solve(self.tape, mass_matrix(self.body),
                                       [drive[i] - bias[i] for i in range(n)]),
            "aba": lambda: articulated_body_forward_dynamics(self.arm, self.qd, drive),
        }
        return [(*solvers[m](), thresholds) for m in methods]

    def derivatives_loop(self):
        """The per-link vectors templates/kernels.j2's derivative_pairs loop finishes the
        derivatives from (accelerations qdd[i]: the input, or forward dynamics' output)."""
        return planar_pair_vectors(self.chain, self.qd, self.qdd, self._friction)

    def forward_dynamics_factors(self, tau, tolerance):
        """(qdd, pivots, thresholds, factors) by the articulated-body algorithm: its factors
        solve H x = b at O(n) for every b (the derivatives' loop beyond the unrolled size)."""
        drive = [self.tape.define(tau[i] - self._friction[i]) for i in range(self.n)]
        qdd, pivots, factors = articulated_body_factors(self.arm, self.qd, drive)
        return qdd, pivots, [self.tape.define(tolerance * b) for b in self.arm.diagonal_bounds()], factors

    def forward_dynamics_rhs(self, tau, tolerance):
        """(tau - C qd - G - F, thresholds of the LDL^T pivots of H as in forward_dynamics)."""
        d, n = self.tape.define, self.n
        bias = newton_euler(self.body, self.qd, [0] * n)
        return ([d(tau[i] - self._friction[i] - bias[i]) for i in range(n)],
                [d(tolerance * b) for b in self.arm.diagonal_bounds()])
