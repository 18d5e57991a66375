"""A spatial chain's dynamics behind the API's one interface (see generator/emission/api.py)."""
from __future__ import annotations

import math

from ...model.chain import ChainModel
from ...model.joint_types import neutral_configuration
from ...model.planar import ModelError
from ..tape import Tape
from ..friction import friction as joint_friction
from ..layout import SPATIAL
from ..ldlt import ldlt_solve
from ..parameters import exact
from ..regressor import LinearInParameters
from .articulated_body import articulated_body
from .centroidal import centroidal_momentum_drift, centroidal_momentum_matrix
from .contact import contact_dynamics, contact_impulse
from .coriolis import coriolis_columns, coriolis_matrix
from .derivatives import ChainDerivatives
from .energy import gravity, kinetic_energy, potential_energy
from .center_of_mass import center_of_mass
from .frame_kinematics import frame_accelerations_drift, frame_jacobians, frame_placements
from .frames import SpatialChain, linear_parameters
from .kinematics import forward_kinematics, tip_jacobian
from .mass_matrix import mass_matrix
from .newton_euler import newton_euler


class SpatialDynamics(LinearInParameters, ChainDerivatives):
    kind = "spatial"
    layout = SPATIAL         # the kinematics' C layout (derivation/layout.py)
    offers = None            # as an alternative derivation: the functions it competes on (None: all)
    # Unrolled, the tangent form of C grows to ~57 000 statements at 20 dense joints (gcc -O2:
    # 100 s); beyond this it is a loop over the columns of C = dc/dqd / 2. H stays unrolled
    # (about 25 operations per entry), and so do the derivatives' O(n^2) entries and their
    # LDL^T of H (their O(n^3) tail is a loop already); the per-link vector form is the planar
    # arm's only, so a chain has no loop form of these and is refused beyond max_joints.
    unrolled_limit = {"coriolis_matrix": 10, "mass_matrix": math.inf, "derivatives": math.inf}
    max_joints = 200
    # beyond the LDL^T's cost at this many serial joints (a tree's is far less: recipes.py,
    # _ldlt_within_auto) it is not even derived: the O(n) algorithm wins by far
    auto_ldlt_max_dof = 20

    def __init__(self, tape: Tape, model: ChainModel, q, qd, qdd, parameters="baked"):
        """parameters: "baked", "runtime" or a standard parameter sequence (frames.SpatialChain)."""
        if model.n > self.max_joints:
            raise ModelError(f"the chain has {model.n} joints; URDF and DH chains are generated up to "
                             f"{self.max_joints} (their mass matrix and derivatives are straight-line code, "
                             "O(n^2) and O(n^3) statements: 60 joints take minutes), whatever --max-links says")
        # n: the velocity coordinates (nv; the joints' count for a chain of 1-DOF joints), the
        # size of every joint-space vector and matrix; q has model.nq entries
        self.tape, self.n, self.model = tape, model.nv, model
        self.q, self.qd, self.qdd = q, qd, qdd
        self.chain = SpatialChain(tape, model, q, parameters)
        self._parameters = parameters
        self._friction = joint_friction(tape, self.chain.params, qd, self.chain.dof_joints())
        self._H = None

    def mass_matrix(self):
        if self._H is None:
            self._H = mass_matrix(self.chain)
        return self._H

    def coriolis_matrix(self):
        return coriolis_matrix(self.chain, self.mass_matrix(), self.qd)

    def coriolis_matrix_loop(self):
        return coriolis_columns(self.chain, self.qd)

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
        return potential_energy(SpatialChain(self.tape, self.model, neutral_configuration(self.model), self._parameters))

    def twin(self, theta):
        return SpatialDynamics(self.tape, self.model, self.q, self.qd, self.qdd,
                               linear_parameters(self.chain, theta, like=self.chain.params))

    def forward_kinematics(self):
        return forward_kinematics(self.chain)

    def tip_jacobian(self):
        return tip_jacobian(self.chain)

    def centroidal_momentum_matrix(self):
        return centroidal_momentum_matrix(self.chain)

    def centroidal_momentum_drift(self):
        return centroidal_momentum_drift(self.chain, self.qd)

    def frame_placements(self):
        return frame_placements(self.chain)

    def frame_jacobians(self):
        return frame_jacobians(self.chain)

    def frame_accelerations_drift(self):
        return frame_accelerations_drift(self.chain, self.qd)

    def center_of_mass(self):
        return center_of_mass(self.chain)

    @property
    def dof_parents(self):
        """H's sparsity, the parent array of the velocity coordinates (tree.dof_parents)."""
        return self.chain.dof_parents()

    @property
    def forward_dynamics_methods(self):
        # the articulated-body pivots are checked against a parameter-only bound on H_ii, which
        # a prismatic joint below a revolute one (unbounded lever) does not have
        return ("ldlt", "aba") if self.chain.diagonal_bounds() is not None else ("ldlt",)

    def pivot_thresholds(self, tolerance):
        """tolerance times a bound on H_ii that does not shrink with the pivot (against H_ii(q),
        a pivot that is a diagonal entry was tested against itself): the largest H_ii over q,
        parameters only (constants in a baked build); where a prismatic joint under a revolute
        one leaves that unbounded, trace H(q), which is at least the mass the prismatic joint
        moves. Every pivot D_i, LDL^T or articulated-body, is >= the smallest eigenvalue of H."""
        bounds = self.chain.diagonal_bounds()
        if bounds is not None:
            return [self.tape.define(tolerance * b) for b in bounds]
        H = self.mass_matrix()
        return [self.tape.define(tolerance * sum(H[i][i] for i in range(self.n)))] * self.n

    def forward_dynamics(self, tau, methods, tolerance):
        """[(qdd, pivots, thresholds)] per method, the thresholds of pivot_thresholds."""
        n, d = self.n, self.tape.define
        drive = [d(tau[i] - self._friction[i]) for i in range(n)]
        out = []
        for method in methods:
            if method == "ldlt":
                bias = newton_euler(self.chain, self.qd, [0] * n)
                H = self.mass_matrix()
                qdd, pivots = ldlt_solve(self.tape, H, [d(drive[i] - bias[i]) for i in range(n)],
                                         self.chain.dof_parents())
            else:
                qdd, pivots = articulated_body(self.chain, self.qd, drive)
            out.append((qdd, pivots, self.pivot_thresholds(tolerance)))
        return out

    def contact_dynamics(self, tau, active, tolerance):
        """(qdd, lambda, pivots, thresholds) under the model's contacts with the mask `active`
        (contact.py; the model's contact damping as Baumgarte's velocity gain)."""
        return contact_dynamics(self, self.model.contacts, tau, active, exact(self.model.contact_damping), tolerance)

    def contact_impulse(self, active, tolerance):
        """(v_plus, impulse, pivots, thresholds) of an impact at the velocity qd (contact.py)."""
        return contact_impulse(self, self.model.contacts, active, tolerance)

    def forward_dynamics_rhs(self, tau, tolerance):
        """(tau - C qd - G - F, thresholds of the LDL^T pivots of H as in forward_dynamics)."""
        d, n = self.tape.define, self.n
        bias = newton_euler(self.chain, self.qd, [0] * n)
        return [d(tau[i] - self._friction[i] - bias[i]) for i in range(n)], self.pivot_thresholds(tolerance)
