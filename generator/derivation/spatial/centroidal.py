"""The centroidal momentum matrix A_G(q) and its drift A_G-dot(q, v) v, O(n) recursions.

h_G = A_G v is the whole tree's momentum about its centre of mass c, linear then angular,
in world (base) axes: Pinocchio's ccrba (Orin, Goswami and Lee, "Centroidal dynamics of a
humanoid robot", Autonomous Robots 2013). Both come from what CRBA and Newton-Euler already
compute in the link frames, with the physical parameters (the regrouped ones keep only what
the joint torques see, not the whole momentum):

- The composite body of i's subtree Y_i = (M_i, hc_i, Ic_i) about o_i in frame i (CRBA's
  backward pass, mass_matrix.composite_bodies) moves with joint i's column S_ik as one rigid
  body, so that column's momentum is the force Y_i S_ik = (n, f) (the joint model's
  subspace_force). Moved to the centre of mass with world axes (R_i, o_i body i's frame from
  forward kinematics): A_G column = (R_i f, R_i n + (o_i - c) x R_i f).
- The centre of mass c is center_of_mass.py's.
- The drift: with qdd = 0 and no gravity, Newton-Euler's backward pass gives for each root
  the wrench its subtree needs (newton_euler.composite_forces): the rate of change of that
  subtree's momentum about o_r, a force system. The rate of h_G is the whole tree's
  (f, n_O - c x f) about the world origin O moved to c (c-dot x M c-dot = 0), so
  A_G-dot v = sum_r (R_r f_r, R_r n_r + (o_r - c) x R_r f_r) (Pinocchio's dccrba(q, v) v,
  the data.dhg of computeCentroidalMomentumTimeVariation at a = 0).
"""
from __future__ import annotations

from .center_of_mass import center_of_mass
from .frames import SpatialChain, add, cross, scale
from .kinematics import frames
from .mass_matrix import composite_bodies
from .newton_euler import composite_forces
from .vectors import dot


def _rotated(R, v):
    """R v for R as rows."""
    return tuple(dot(row, v) for row in R)


def _at_centre(chain: SpatialChain, pose, wrench, c):
    """(force, moment about c), world axes, of a wrench (moment about o, force) of a frame
    at pose (R, o)."""
    R, o = pose
    f = chain.define(_rotated(R, wrench[1]))
    lever = chain.define(add(o, scale(-1, c)))
    return f, chain.define(add(_rotated(R, wrench[0]), cross(lever, f)))


def centroidal_momentum_matrix(chain: SpatialChain):
    """A_G, 6 x nv row-major (linear rows first)."""
    poses, _ = frames(chain)
    composite = composite_bodies(chain, chain.physical_params)
    c = center_of_mass(chain)["com"]
    columns = []
    for i, joint in enumerate(chain.joints):
        for moment, force in joint.subspace_force(*composite[i]):
            f, n = _at_centre(chain, poses[i], (chain.define(moment), chain.define(force)), c)
            columns.append(f + n)
    return [column[row] for row in range(6) for column in columns]


def centroidal_momentum_drift(chain: SpatialChain, qd):
    """A_G-dot v (6: linear then angular) at the velocities qd."""
    d = chain.tape.define
    poses, _ = frames(chain)
    c = center_of_mass(chain)["com"]
    wrenches = composite_forces(chain, qd, [0] * chain.nv, gravity=False, params=chain.physical_params)
    at_c = [_at_centre(chain, poses[r], wrenches[r], c) for r in chain.children(-1)]
    return [d(x) for x in add(*(f for f, _ in at_c)) + add(*(n for _, n in at_c))]
