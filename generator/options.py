"""How to generate: the one validated options object every layer takes.

Each option changes the generated code, so every option is part of the stamp that the
files carry (and that the header exports as <NAME>_GENERATION for the .c to check).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

PRECISIONS = ("double", "float")
# "baked" folds the model's numbers into the code; "runtime" reads them from a
# `const <prefix>_params *p` first argument.
PARAMETER_MODES = ("baked", "runtime")
# sin/cos of the joint angles: "inline" (templates/trig.j2: one shared range reduction per
# angle, no branch on the angle, and in double all of a function's angles as one vectorisable
# block; bench/run_bench.py measures it) or the C library's.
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

    def __post_init__(self):
        for name, choices in _CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                option = "--" + name.replace("_", "-")
                raise ValueError(f"{option} must be one of {', '.join(choices)}, got {value!r}")

    @property
    def runtime_params(self) -> bool:
        return self.params == "runtime"

    def replace(self, **changes) -> "GenerationOptions":
        return dataclasses.replace(self, **changes)

    def stamp(self) -> dict[str, str]:
        """Every option, for the generation stamp."""
        return dataclasses.asdict(self)
