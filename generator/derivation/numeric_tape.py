"""A tape's program as a numpy function, vectorised over samples.

The generator needs numbers from its own derivation at generation time (the regressor on
random states, to find the base parameters) and on the host (identification from logged
data), without a C compiler: the straight-line program that the C prints is printed once
more as Python over numpy arrays, so each input is an array of samples and every
assignment is one array operation. Inputs are the derivation's array elements, e.g. q[0]
(derivation/arrays.py): an input named q is passed as an array of shape (n, samples).
"""
from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from .arrays import ArrayElement
from .tape import Tape

_NAMESPACE = {name: getattr(np, name) for name in
              ("sin", "cos", "tanh", "sign", "abs", "sqrt", "select", "greater", "less", "equal", "nan")}


def _row(e: ArrayElement) -> str:
    """An input array's row, q[3] (an input is an array of samples per element)."""
    return e.array + "".join(f"[{i}]" for i in e.index)


class _NumPyPrinter(NumPyPrinter):
    def _print_Symbol(self, expr):
        return _row(expr) if isinstance(expr, ArrayElement) else super()._print_Symbol(expr)


class _Printer:
    """Python text of a small expression: sums, products, integer powers and the functions
    the derivation uses print directly (fully parenthesised, every number the nearest value
    of the arithmetic's type: the double the C printer rounds it to, or in long double the
    exact rational's nearest); anything else goes to sympy's NumPyPrinter."""

    FUNCTIONS = {sp.sin: "sin", sp.cos: "cos", sp.tanh: "tanh", sp.sign: "sign", sp.Abs: "abs"}

    def __init__(self, extended: bool):
        self._numpy = _NumPyPrinter({"fully_qualified_modules": False})
        self._extended = extended

    def __call__(self, e) -> str:
        if isinstance(e, ArrayElement):
            return _row(e)
        if e.is_Symbol:
            return e.name
        if e.is_Number:
            if self._extended and e.is_Rational:
                return f"L({e.p})/L({e.q})"
            return repr(float(e))
        if e.is_Add:
            return " + ".join(f"({self(a)})" for a in e.args)
        if e.is_Mul:
            return "*".join(f"({self(a)})" for a in e.args)
        if e.is_Pow and e.exp.is_Integer:
            return f"({self(e.base)})**{int(e.exp)}"
        name = self.FUNCTIONS.get(type(e))
        if name is not None:
            return f"{name}({self(e.args[0])})"
        return self._numpy.doprint(e)


def numpy_function(tape: Tape, inputs: tuple[str, ...], outputs, dtype=np.float64):
    """f(*arrays) -> array of shape (len(outputs), samples) evaluating `outputs` (tape
    expressions of the array symbols named in `inputs`) in `dtype` (np.float64, or
    np.longdouble for extended precision where the platform has it); the inputs must be of
    that type."""
    outputs = [sp.sympify(e) for e in outputs]
    program = tape.program_for(outputs)
    allowed = set(inputs)
    for e in [a.value for a in program] + outputs:
        for s in e.free_symbols:
            if s not in tape._value_of and not (isinstance(s, ArrayElement) and s.struct is None
                                                and s.array in allowed):
                raise ValueError(f"{s} is not an input of the numeric program")
    text = _Printer(extended=np.dtype(dtype) != np.float64)
    lines = [f"def program({', '.join(inputs)}):",
             f"    samples = {inputs[0]}.shape[1]"]
    lines += [f"    {a.target.name} = {text(a.value)}" for a in program]
    lines.append("    out = empty((%d, samples), dtype=L)" % len(outputs))
    lines += [f"    out[{k}] = {text(e)}" for k, e in enumerate(outputs)]
    lines.append("    return out")
    namespace = dict(_NAMESPACE, empty=np.empty, L=np.dtype(dtype).type)
    exec(compile("\n".join(lines), "<tape program>", "exec"), namespace)
    return namespace["program"]
