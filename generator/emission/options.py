"""How to generate: the one validated options object every layer takes.

Each option changes the generated code, so every option is part of the stamp that the
files carry (and that the header exports as <NAME>_GENERATION for the .c to check).
"""
from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

from ..model.source_file import read_bytes
from ..paths import TEMPLATES

# The packaged templates: generator/templates is a link to the top-level templates/ in a
# checkout and a copy in an installed wheel (pyproject.toml's package data).
PACKAGED_TEMPLATES = TEMPLATES

PRECISIONS = ("double", "float")
# "baked" folds the model's numbers into the code; "runtime" reads them from a
# `const <prefix>_params *p` first argument; "base" reads the base parameters (an identified
# robot's, generator/derivation/base_parameters.py) from it instead.
PARAMETER_MODES = ("baked", "runtime", "base")
# sin/cos of the joint angles: "inline" (templates/trig.j2: one shared range reduction per
# angle, no branch on the angle, and in double all of a function's angles as one vectorisable
# block; bench/run_bench.py measures it) or the C library's.
TRIG_MODES = ("inline", "libm")
# How forward dynamics solves for qdd: "auto" emits whichever variant has the shorter expected
# time (operations weighted by the measured speed of each shape: derivation/recipes.FORWARD_DYNAMICS_SPEED).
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
    templates: str | None = None       # a directory of the user's own templates (--templates)
    # --params base: <prefix>_default_params's values (e.g. identified ones); () for the model's
    base_values: tuple = ()

    def __post_init__(self):
        for name, choices in _CHOICES.items():
            value = getattr(self, name)
            if value not in choices:
                option = "--" + name.replace("_", "-")
                raise ValueError(f"{option} must be one of {', '.join(choices)}, got {value!r}")
        if self.templates is not None:
            if not (Path(self.templates) / "header.h.j2").is_file():
                raise ValueError(f"--templates {self.templates!r} is not a directory of templates "
                                 "(no header.h.j2 in it): start from a copy of the packaged ones, "
                                 f"{PACKAGED_TEMPLATES.resolve()}")
            _template_bytes(Path(self.templates))        # refuses a FIFO or a huge file now
        values = tuple(float(v) for v in self.base_values)      # (a manifest reads back a list)
        if values and self.params != "base":
            raise ValueError("base parameter values need --params base")
        if not all(math.isfinite(v) for v in values):
            raise ValueError("every base parameter value must be a finite number")
        object.__setattr__(self, "base_values", values)

    @property
    def template_dir(self) -> Path:
        return PACKAGED_TEMPLATES if self.templates is None else Path(self.templates)

    @property
    def runtime_params(self) -> bool:
        """The functions read their parameters from `const <prefix>_params *p`."""
        return self.params != "baked"

    def replace(self, **changes) -> "GenerationOptions":
        return dataclasses.replace(self, **changes)

    def stamp(self) -> dict[str, str]:
        """Every option, for the generation stamp."""
        return dataclasses.asdict(self)

    def code_stamp(self) -> dict[str, str]:
        """What decides the code: every option, the templates by their content (the packaged
        ones too: an edited template is another generation), not by where they are."""
        stamp = dict(self.stamp(), templates=templates_digest(self.template_dir))
        values = stamp.pop("base_values")       # given base parameters: by their digest
        if values:
            stamp["base_values"] = hashlib.sha256(repr(values).encode()).hexdigest()[:8]
        return stamp


def templates_digest(directory: Path) -> str:
    """The templates of `directory` (its *.j2, not its subdirectories) by their content."""
    digest = hashlib.sha256()
    for name, data in _template_bytes(directory).items():
        digest.update(name.encode() + b"\0" + data + b"\0")
    return digest.hexdigest()[:8]


def _template_bytes(directory: Path) -> dict[str, bytes]:
    """Every *.j2 of a template directory, by name in order, read as model files are (regular
    files of at most 1 MiB: a FIFO among them would block the digest)."""
    return {path.name: read_bytes(path, what="template", kind="template",
                                  limit_hint="templates are kilobytes: check the file")
            for path in sorted(directory.glob("*.j2"))}
