"""Reference dynamics engines built directly from a ChainModel (a RobotModel is taken as its chain).

Two independent rigid-body libraries model the same robot so that the generated C
code (and each other) can be checked against them:

* ``PinocchioArm`` (``generator.verification.engines.pinocchio_engine``): a ``pin.Model`` assembled
  joint by joint on the chain's parents (a serial chain or a kinematic tree; aligned or
  unaligned revolute/prismatic joints), or ``PinocchioArm.from_urdf(path, chain)`` from Pinocchio's own URDF
  parser; CRBA / RNEA / ABA, and a classical RK4 in Python.
* ``MujocoArm`` (``generator.verification.engines.mujoco_engine``): an MJCF string compiled by MuJoCo
  (bodies nested as the parents say);
  ``mj_fullM`` / ``mj_rne`` / ``mj_inverse`` / ``mj_forward``, and MuJoCo's own RK4.

Both classes share one interface, every array numpy float64, q one angle (rad) or
displacement (m) per 1-DOF joint, continuous joints included, and a spherical or free joint's
entries in Pinocchio's conventions (q of nq entries, w-last quaternions; qd, qdd, tau of nv, a
free joint's velocity in its own frame: MuJoCo's are mapped, mujoco_engine.Convention). Shapes
below with n = nv::

    mass_matrix(q) -> (n, n)                 H(q)
    coriolis(q, qd) -> (n,)                  C(q, qd) qd   (gravity excluded)
    coriolis_matrix(q, qd) -> (n, n)         the Christoffel C (dH/dt - 2C skew-symmetric)
    gravity(q) -> (n,)                       G(q)
    inverse_dynamics(q, qd, qdd) -> (n,)     tau = H qdd + C qd + G + F(qd)
    regressor(q, qd, qdd) -> (n, p)          Pinocchio only: Y with tau = Y theta, theta the
                                             standard parameters (generator.model.standard_parameters)
    forward_dynamics(q, qd, tau) -> (n,)     qdd
    kinetic_energy(q, qd) -> float           1/2 qd^T H qd (rotors included)
    potential_energy(q) -> float             -sum m g . p_com (0 with every CoM at the base origin)
    forward_kinematics(q) -> (4, 4)          the tip frame's pose in the base frame
    joint_origins(q) -> (n, 3)               body i's frame origin (joint i's frame moved by q_i)
    tip_jacobian(q) -> (6, n)                linear rows first, at the tip origin, base-frame axes
                                             (the tip: the frame ChainModel.tip on the last body;
                                             a branched tree's registry asks for neither)
    simulate(duration, step, torque_fn, q0, qd0) -> (t, q, qd)    RK4, q on its manifold

H includes the joints' armature (reflected rotor inertia); the friction F(qd) of
``friction_torque`` is added to the engines' rigid-body torques. PinocchioArm also has the
analytic derivatives (MuJoCo has only finite-difference ones)::

    inverse_dynamics_derivatives(q, qd, qdd) -> (dtau/dq, dtau/dqd)      (n, n) each
    forward_dynamics_derivatives(q, qd, tau) -> (qdd, dqdd/dq, dqdd/dqd, H^-1)

Importing this package imports neither engine: ``ENGINES[name]``, ``PinocchioArm`` and
``MujocoArm`` load their module on first use, so a missing optional dependency only fails
when that engine is actually asked for.
"""
from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping

__all__ = ["ENGINES", "PinocchioArm", "MujocoArm", "available_engines", "get_engine"]

# engine name -> (module, class name)
_SOURCES = {
    "pinocchio": ("generator.verification.engines.pinocchio_engine", "PinocchioArm"),
    "mujoco": ("generator.verification.engines.mujoco_engine", "MujocoArm"),
}


def get_engine(name: str) -> type:
    """The engine class registered as ``name``; ImportError if its library is missing."""
    try:
        module_name, class_name = _SOURCES[name]
    except KeyError:
        raise KeyError(f"unknown engine {name!r}; known engines: {', '.join(_SOURCES)}") from None
    return getattr(importlib.import_module(module_name), class_name)


class _LazyEngines(Mapping):
    """Read-only ``{"pinocchio": PinocchioArm, "mujoco": MujocoArm}``, imported on access."""

    def __getitem__(self, name: str) -> type:
        return get_engine(name)

    def __iter__(self) -> Iterator[str]:
        return iter(_SOURCES)

    def __len__(self) -> int:
        return len(_SOURCES)

    def __repr__(self) -> str:
        return f"ENGINES({', '.join(_SOURCES)})"


ENGINES: Mapping[str, type] = _LazyEngines()


def available_engines() -> list[str]:
    """Names of the engines whose library can be imported here."""
    names = []
    for name in _SOURCES:
        try:
            get_engine(name)
        except ImportError:
            continue
        names.append(name)
    return names


def friction_torque(robot, qd) -> "numpy.ndarray":
    """The model's joint friction b qd + fc sign(qd) (fc tanh(qd / eps) where eps > 0).

    Neither engine has this friction law (MuJoCo's frictionloss is a constraint, Pinocchio
    has none in its algorithms), so both add it to their rigid-body results themselves.
    """
    import numpy as np
    qd = np.asarray(qd, dtype=np.float64)
    viscous = per_dof(robot, [j.viscous_friction for j in robot.joints])
    coulomb = per_dof(robot, [j.coulomb_friction for j in robot.joints])
    return viscous * qd + coulomb * coulomb_law(robot, qd)


def per_dof(robot, values) -> "numpy.ndarray":
    """A value per joint as one per degree of freedom (entry of qd): a multi-DOF joint's
    repeated over its nv entries."""
    import numpy as np
    from generator.model.joint_types import joint_type
    return np.repeat(np.asarray(values, dtype=np.float64), [joint_type(j).nv for j in robot.joints])


def coulomb_law(robot, qd) -> "numpy.ndarray":
    """What the Coulomb coefficient of each joint multiplies: sign(qd), or tanh(qd / eps) where
    the joint's smoothing eps > 0."""
    import numpy as np
    qd = np.asarray(qd, dtype=np.float64)
    eps = per_dof(robot, [j.coulomb_smoothing for j in robot.joints])
    return np.where(eps > 0, np.tanh(qd / np.where(eps > 0, eps, 1.0)), np.sign(qd))


def friction_derivative(robot, qd) -> "numpy.ndarray":
    """d(friction_torque)/dqd per joint (the Jacobian is diagonal): b + fc / eps (1 - tanh^2(qd /
    eps)) where smoothed, b for the exact sign(qd) (its derivative away from 0, taken at 0 too)."""
    import numpy as np
    qd = np.asarray(qd, dtype=np.float64)
    out = np.empty_like(qd)
    dof_joint = per_dof(robot, range(robot.n)).astype(int)      # the joint of each entry of qd
    for i, joint in enumerate(robot.joints[k] for k in dof_joint):
        eps = joint.coulomb_smoothing
        smooth = joint.coulomb_friction / eps * (1 - np.tanh(qd[i] / eps) ** 2) if eps > 0 else 0.0
        out[i] = joint.viscous_friction + smooth
    return out


def _vector(x, n: int, what: str) -> "numpy.ndarray":
    """``x`` as a fresh contiguous float64 vector of length n (shared by both engines)."""
    import numpy as np
    v = np.array(x, dtype=np.float64).reshape(-1)
    if v.shape != (n,):
        raise ValueError(f"{what} must have {n} entries, got shape {np.shape(x)}")
    return v


def _step_count(duration: float, step: float) -> int:
    """round(duration / step), refusing non-positive steps and negative durations."""
    import math
    duration, step = float(duration), float(step)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"step must be a positive number of seconds, got {step!r}")
    if not (math.isfinite(duration) and duration >= 0):
        raise ValueError(f"duration must be >= 0 s, got {duration!r}")
    return int(round(duration / step))


def __getattr__(attr: str):
    for module_name, class_name in _SOURCES.values():
        if attr == class_name:
            return getattr(importlib.import_module(module_name), class_name)
    raise AttributeError(f"module {__name__!r} has no attribute {attr!r}")
