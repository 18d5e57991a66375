"""The statements of a generated function body, one class per kind: what c_functions.py
builds from the tape and the C printer (c_printer.py, DynamicsCPrinter.statement) turns into
lines; the templates place them and expand the sin/cos prologue and the kernel loops. Values
are sympy expressions of tape temporaries and typed array elements (derivation/arrays.py)."""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..derivation.arrays import ArrayElement


@dataclass(frozen=True)
class Temporary:
    """const real name = value;"""
    name: str
    value: sp.Expr


@dataclass(frozen=True)
class Store:
    """array[index] = value; in a column loop array[index + column] (column: its variable)."""
    array: str
    index: int
    value: sp.Expr
    column: str | None = None


@dataclass(frozen=True)
class Return:
    value: sp.Expr


@dataclass(frozen=True)
class SinCos:
    """sine, cosine = sin(angle), cos(angle), computed by the function's prologue
    (templates/trig.j2); a partner nobody reads (reads_sine / reads_cosine false) only has
    a name."""
    sine: str
    cosine: str
    angle: sp.Expr
    reads_sine: bool = True
    reads_cosine: bool = True

    @property
    def element(self) -> ArrayElement | None:
        """The angle when it is an input element itself (q[3]): runs of those are one block."""
        return self.angle if isinstance(self.angle, ArrayElement) else None


@dataclass(frozen=True)
class Guard:
    """Status NOT_POSITIVE_DEFINITE unless pivot > threshold."""
    pivot: sp.Expr
    threshold: sp.Expr


@dataclass(frozen=True)
class BeginColumnLoop:
    """for variable = 0 .. size-1 with the local array seed = e_variable (column `variable`
    of an output: derivation.ir.ColumnLoop), up to the next EndColumnLoop."""
    variable: str
    size: int
    seed: str


@dataclass(frozen=True)
class EndColumnLoop:
    pass


@dataclass(frozen=True)
class KernelCall:
    """The loop `name` of templates/kernels.j2 with its arguments (C names, or a tree's
    parent array)."""
    name: str
    arguments: tuple = ()


# Jinja tests (render.py): `s is sin_cos`, `s is kernel_call`, ...
NODE_TESTS = {"temporary": Temporary, "store": Store, "return_value": Return, "sin_cos": SinCos,
              "guard": Guard, "begin_column_loop": BeginColumnLoop, "end_column_loop": EndColumnLoop,
              "kernel_call": KernelCall}
