"""A spatial chain's dynamics behind the API's one interface (see generator/api.py)."""
from __future__ import annotations

from ...chain import ChainModel
from ...expression_graph import Tape
from ..friction import friction as joint_friction
from ..ldlt import ldlt_solve
from ..regressor import LinearInParameters
from .coriolis import coriolis_matrix
from .energy import gravity, kinetic_energy, potential_energy
from .frames import SpatialChain
from .kinematics import forward_kinematics, tip_jacobian
from .mass_matrix import mass_matrix
from .newton_euler import newton_euler


class SpatialDynamics(LinearInParameters):
    kind = "spatial"
    forward_dynamics_methods = ("ldlt",)
    auto_ldlt_max_dof = 10**9

    def __init__(self, tape: Tape, model: ChainModel, q, qd, qdd, parameters="baked"):
        """parameters: "baked", "runtime" or a standard parameter sequence (frames.SpatialChain)."""
        self.tape, self.n, self.model = tape, model.n, model
        self.q, self.qd, self.qdd = q, qd, qdd
        self.chain = SpatialChain(tape, model, q, parameters)
        self._parameters = parameters
        self._friction = joint_friction(tape, self.chain.params, qd)
        self._H = None

    def mass_matrix(self):
        if self._H is None:
            self._H = mass_matrix(self.chain)
        return self._H

    def coriolis_matrix(self):
        return coriolis_matrix(self.chain, self.mass_matrix(), self.qd)

    def coriolis(self):
        return newton_euler(self.chain, self.qd, [0] * self.n, gravity=False)

    def gravity(self):
        return gravity(self.chain)

    def friction(self):
        return self._friction

    def inverse_dynamics(self):
        tau = newton_euler(self.chain, self.qd, self.qdd)
        return [self.tape.define(t + f) for t, f in zip(tau, self._friction)]

    def kinetic_energy(self):
        return kinetic_energy(self.chain, self.qd)

    def potential_energy(self):
        return potential_energy(self.chain)

    def potential_energy_at_zero(self):
        """V at q = 0 (parameters only)."""
        return potential_energy(SpatialChain(self.tape, self.model, [0] * self.n, self._parameters))

    def twin(self, theta):
        return SpatialDynamics(self.tape, self.model, self.q, self.qd, self.qdd, theta)

    def forward_kinematics(self):
        return forward_kinematics(self.chain)

    def tip_jacobian(self):
        return tip_jacobian(self.chain)

    def forward_dynamics(self, tau, methods, tolerance):
        """[(qdd, pivots, thresholds)]: LDL^T of H; pivot i must exceed tolerance H_ii(q)
        (a prismatic joint's travel is unbounded, so no parameter-only bound on H_ii exists)."""
        n, d = self.n, self.tape.define
        bias = newton_euler(self.chain, self.qd, [0] * n)
        H = self.mass_matrix()
        rhs = [d(tau[i] - self._friction[i] - bias[i]) for i in range(n)]
        thresholds = [d(tolerance * H[i][i]) for i in range(n)]
        qdd, pivots = ldlt_solve(self.tape, H, rhs)
        return [(qdd, pivots, thresholds) for _ in methods]
