"""How to generate: the one validated options object every layer takes.

Each option changes the generated code, so every option is part of the stamp that the
files carry (and that the header exports as <NAME>_GENERATION for the .c to check).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

PRECISIONS = ("double", "float")
# "baked" folds the model's numbers into the code; "runtime" reads them from a
# `const <prefix>_params *p` first argument; "base" reads the base parameters (an identified
# robot's, generator/base_parameters.py) from it instead.
PARAMETER_MODES = ("baked", "runtime", "base")
# sin/cos of the joint angles: "inline" (templates/trig.j2, shared range reduction) or libm's.
TRIG_MODES = ("inline", "libm")
# How forward dynamics solves for qdd: "auto" emits whichever variant takes fewer operations.
FORWARD_DYNAMICS_METHODS = ("auto", "ldlt", "aba")

_CHOICES = {
    "precision": PRECISIONS,
    "params": PARAMETER_MODES,
    "trig": TRIG_MODES,
    "forward_dynamics": FORWARD_DYNAMICS_METHODS,
}


@dataclass(frozen=True)
class GenerationOptions:
    precision: str = "double"
    params: str = "baked"
    trig: str = "inline"
    forward_dynamics: str = "auto"
    # --params base: <prefix>_default_params's values (e.g. identified ones); () for the model's
    base_values: tuple = ()

    def __post_init__(self):
        for name, choices in _CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                option = "--" + name.replace("_", "-")
                raise ValueError(f"{option} must be one of {', '.join(choices)}, got {value!r}")
        values = tuple(float(v) for v in self.base_values)      # (a manifest reads back a list)
        if values and self.params != "base":
            raise ValueError("base parameter values need --params base")
        if not all(math.isfinite(v) for v in values):
            raise ValueError("every base parameter value must be a finite number")
        object.__setattr__(self, "base_values", values)

    @property
    def runtime_params(self) -> bool:
        """The functions read their parameters from `const <prefix>_params *p`."""
        return self.params != "baked"

    def replace(self, **changes) -> "GenerationOptions":
        return dataclasses.replace(self, **changes)

    def stamp(self) -> dict[str, str]:
        """Every option, for the generation stamp."""
        return dataclasses.asdict(self)
