"""The generated C API as its callers see it, without deriving anything: the status codes
and the description of one argument. Kept free of sympy and jinja2 so that loading a built
library (generator.load, compiled.load_manifest) imports neither."""
from __future__ import annotations

from dataclasses import dataclass

# Return codes of the status-returning functions; part of the C API.
STATUS_OK = 0
STATUS_NOT_FINITE = 1
STATUS_NOT_POSITIVE_DEFINITE = 2
STATUS_NOT_UNIT_QUATERNION = 3     # a quaternion of q farther than 1e-6 from unit length (models with them)


def description_symbol(prefix: str) -> str:
    """The data symbol in which a library describes itself (generator/emission/batch.py writes it)."""
    return f"{prefix}_python_description"


@dataclass(frozen=True)
class Argument:
    name: str
    length: int        # array length (0 for the params pointer)
    const: bool
    is_params: bool = False   # `const <prefix>_params *p` in runtime-parameter mode
    shape: tuple = ()         # outputs: the array's shape, row-major (e.g. (n, n) for H)
