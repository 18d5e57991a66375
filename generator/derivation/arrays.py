"""Typed symbols for what the generated code reads from memory: an element of an array
argument (q[3]) or of an array field of the parameter struct (p->com[2][1]). The derivation
creates them, the C printer (generator/emission/c_printer.py) and the numeric tape print them from
their attributes; their names hold no C and are never parsed."""
from __future__ import annotations

import sympy as sp

# the pointer through which every function reads the parameter struct (--params runtime, base)
PARAMS_POINTER = "p"


class ArrayElement(sp.Symbol):
    """array[index[0]][index[1]]..., or with `struct` struct->array[index[0]]...

    sympy orders the terms of every sum and product by class name, then by symbol name, and
    the generated C prints them in that order: this class therefore sorts as a Symbol
    (__name__ below), and its name ("q_{3}", "p.com_{2}_{1}") orders as the C text it stands
    for, so the files come out as they did when the names were that text."""

    __slots__ = ("array", "index", "struct")

    def __new__(cls, array: str, *index: int, struct: str | None = None):
        name = (f"{struct}." if struct else "") + array + "".join(f"_{{{i}}}" for i in index)
        element = super().__new__(cls, name, real=True)
        element.array, element.index, element.struct = array, tuple(index), struct
        return element

    def __getnewargs_ex__(self):
        return (self.array, *self.index), {"struct": self.struct}


ArrayElement.__name__ = "Symbol"


def array_symbols(name: str, n: int) -> tuple[ArrayElement, ...]:
    """The C array argument `name` of length n, element by element (q[0], q[1], ...)."""
    return tuple(ArrayElement(name, i) for i in range(n))


def parameter_field(name: str, *index: int) -> ArrayElement:
    """Element `index` of the parameter struct's array field `name` (p->name[i]...)."""
    return ArrayElement(name, *index, struct=PARAMS_POINTER)
