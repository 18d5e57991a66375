"""A tape's program as a numpy function, vectorised over samples.

The generator needs numbers from its own derivation at generation time (the regressor on
random states, to find the base parameters) and on the host (identification from logged
data), without a C compiler: the straight-line program that the C prints is printed once
more as Python over numpy arrays, so each input is an array of samples and every
assignment is one array operation. Inputs are the derivation's array symbols, e.g. q[0]:
an input named q is passed as an array of shape (n, samples).
"""
from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter

from .expression_graph import Tape

_NAMESPACE = {name: getattr(np, name) for name in
              ("sin", "cos", "tanh", "sign", "abs", "sqrt", "select", "greater", "less", "nan")}


def numpy_function(tape: Tape, inputs: tuple[str, ...], outputs):
    """f(*arrays) -> array of shape (len(outputs), samples) evaluating `outputs` (tape
    expressions of the array symbols named in `inputs`)."""
    outputs = [sp.sympify(e) for e in outputs]
    program = tape.program_for(outputs)
    allowed = set(inputs)
    for e in [a.value for a in program] + outputs:
        for s in e.free_symbols:
            if s not in tape._value_of and s.name.split("[")[0] not in allowed:
                raise ValueError(f"{s} is not an input of the numeric program")
    printer = NumPyPrinter({"fully_qualified_modules": False})
    lines = [f"def program({', '.join(inputs)}):",
             f"    samples = {inputs[0]}.shape[1]"]
    lines += [f"    {a.target.name} = {printer.doprint(a.value)}" for a in program]
    lines.append("    out = empty((%d, samples))" % len(outputs))
    lines += [f"    out[{k}] = {printer.doprint(e)}" for k, e in enumerate(outputs)]
    lines.append("    return out")
    namespace = dict(_NAMESPACE, empty=np.empty)
    exec(compile("\n".join(lines), "<tape program>", "exec"), namespace)
    return namespace["program"]
