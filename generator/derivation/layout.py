"""How a derivation lays out its kinematics in the C API and where those arrays sit in the
reference engines' spatial quantities: one Layout per kind of dynamics (planar.py's
PlanarDynamics.layout, spatial/dynamics.py's SpatialDynamics.layout). The registry's shapes
(api.py) and the engine references (engines/references.py) read it instead of asking which
kind of chain it is. Data only: imports nothing of the project."""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class Pose(Enum):
    """How the tip pose is written."""
    PLANAR = "(x, y, angle of the last link)"
    FRAME = "3 x 4 row-major [R | p]"


@dataclass(frozen=True, kw_only=True)
class Layout:
    point: int                      # coordinates of a joint position: joints is n x point
    pose: Pose
    pose_shape: tuple[int, ...]
    jacobian_rows: int              # J is jacobian_rows x n
    # the rows of the engines' 6 x n (v, omega) tip Jacobian that J holds, in order; their
    # positions are the first `point` coordinates of the engines' 3-D points
    engine_rows: tuple[int, ...]


PLANAR = Layout(point=2, pose=Pose.PLANAR, pose_shape=(3,), jacobian_rows=3, engine_rows=(0, 1, 5))
SPATIAL = Layout(point=3, pose=Pose.FRAME, pose_shape=(3, 4), jacobian_rows=6, engine_rows=(0, 1, 2, 3, 4, 5))
