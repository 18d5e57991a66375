"""How a model presents itself in the C API and the tools: the planar arm's face (a model
given as the planar arm: 2-D kinematics, the planar parameter set, the paper's case) or a
chain's spatial one. Every choice that depends on the face is a field here, or a table keyed
by the face in the layer that owns the choice, so that no module asks which face it has."""
from __future__ import annotations

from dataclasses import dataclass

from .standard_parameters import PLANAR_KINDS, SPATIAL_KINDS


@dataclass(frozen=True)
class Face:
    name: str                          # "planar" / "spatial": the header's and the manifest's word
    joints_word: str                   # what messages call the degrees of freedom
    parameter_kinds: tuple[str, ...]   # the standard parameters of a link, in theta's order
    gravity_axes: int                  # the leading gravity components that can act on the joints
    run: str                           # the default run's name (its CSV's stem)


# in the plane only gravity's x and y act: z lies along every joint axis
PLANAR = Face(name="planar", joints_word="links", parameter_kinds=PLANAR_KINDS, gravity_axes=2,
              run="paper_case")
SPATIAL = Face(name="spatial", joints_word="joints", parameter_kinds=SPATIAL_KINDS, gravity_axes=3,
               run="simulation")
