"""The derivation's output as the code builder (c_functions.py) reads it: what the dynamics
give for one function (Derived), in stored phases with loop kernels (Phase) or as a loop over
an output's columns (ColumnLoop). Data only: the derivation modules and their recipes
(recipes.py) import it, and it imports nothing."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Phase:
    """Tape values stored into arrays, then a templates/kernels.j2 loop that reads them."""
    stores: tuple                      # (array, values): an output, or a local array of the function;
                                       # a value None is not stored
    kernel: str | None = None
    kernel_args: tuple = ()            # the loop macro's arguments (C names, or a tree's parents)


@dataclass(frozen=True)
class Derived:
    """What the dynamics give for one function (one variant of it)."""
    values: dict                       # output name -> flat row-major list of tape expressions
    guards: tuple = ()                 # (pivot, threshold): status NOT_POSITIVE_DEFINITE unless pivot > threshold
    note: str = ""                     # appended to the summary (which variant this is)
    phases: tuple = ()                 # Phases before `values` are stored (loops for large outputs)
    columns: "ColumnLoop | None" = None  # outputs computed one column at a time in a C loop
    speed: float = 1.0                 # measured time per operation relative to other variants
    scheduled: bool = True             # may be printed latency-scheduled (emission/schedule.py)


@dataclass(frozen=True)
class ColumnLoop:
    """An n x n output as a loop over its columns j: the program reads u = e_j through the
    symbols `seeds` (u[k]), and column j is `column` (one expression per row). What does not
    depend on u is computed once, before the loop: O(n) code for O(n^2) work."""
    output: str
    seeds: tuple
    column: tuple
