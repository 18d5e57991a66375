"""The C printer on its own: expressions, typed array elements, float literals, operation counts
(and the numeric tape's reading of the same elements)."""
from __future__ import annotations

from functools import cmp_to_key

import numpy as np
import pytest
import sympy as sp

from generator.emission.c_printer import CText, DynamicsCPrinter, count_operations, operation_counts
from generator.derivation.arrays import ArrayElement, array_symbols, parameter_field
from generator.derivation.tape import Tape
from generator.derivation.numeric_tape import numpy_function

t1, t2, t3, t4 = sp.symbols("t1:5", real=True)
q = array_symbols("q", 3)


@pytest.mark.parametrize("expr, double, single", [
    (q[1], "q[1]", "q[1]"),
    (parameter_field("mass", 2), "p->mass[2]", "p->mass[2]"),
    (parameter_field("com", 2, 1), "p->com[2][1]", "p->com[2][1]"),
    (-t4 + t1 * parameter_field("com", 2, 1), "-t4 + p->com[2][1]*t1", "-t4 + p->com[2][1]*t1"),
    (sp.Rational(1, 3) * q[0] + t1, "t1 + 0.3333333333333333*q[0]", "t1 + 0.33333334F*q[0]"),
    (sp.Float(2.5) * parameter_field("mass", 0), "2.5*p->mass[0]", "2.5F*p->mass[0]"),
    (sp.Integer(3) * t1, "3*t1", "3*t1"),
    (sp.sin(q[1]), "sin(q[1])", "sinf(q[1])"),
    (sp.tanh(q[2] * t1), "tanh(q[2]*t1)", "tanhf(q[2]*t1)"),
    (sp.Abs(t1), "fabs(t1)", "fabsf(t1)"),
    (t2**2, "t2*t2", "t2*t2"),
    (1 / t3, "1.0/t3", "1.0F/t3"),
    (sp.sign(t2), "((t2) > 0.0 ? 1.0 : ((t2) < 0.0 ? -1.0 : 0.0))",
     "((t2) > 0.0F ? 1.0F : ((t2) < 0.0F ? -1.0F : 0.0F))"),
])
def test_expressions_print_as_c(expr, double, single):
    assert DynamicsCPrinter("double").print_expression(expr) == double
    assert DynamicsCPrinter("float").print_expression(expr) == single


def test_printed_text_is_generated_c_and_printed_once():
    printer = DynamicsCPrinter("double")
    text = printer.print_expression(t1 * q[0] + t2)
    assert isinstance(text, CText)
    assert printer.print_expression(t1 * q[0] + t2) is text


@pytest.mark.parametrize("value, double, single", [
    (0.5, "0.5", "0.5F"), (1, "1.0", "1.0F"), (1e-3, "0.001", "0.001F"), (0.1, "0.1", "0.1F")])
def test_literals(value, double, single):
    assert DynamicsCPrinter("double").literal(value) == double
    assert DynamicsCPrinter("float").literal(value) == single


def test_a_constant_that_overflows_float_is_refused():
    with pytest.raises(ValueError, match="overflows float"):
        DynamicsCPrinter("float").print_expression(sp.Float(1e300) * t1)


def test_array_elements_carry_their_place_and_no_c():
    com = parameter_field("com", 2, 1)
    assert (com.struct, com.array, com.index) == ("p", "com", (2, 1))
    assert (q[2].struct, q[2].array, q[2].index) == (None, "q", (2,))
    for element in (com, q[2]):
        assert not any(c in element.name for c in "[]->")
    assert ArrayElement("q", 2) == q[2]
    assert q[2] != sp.Symbol(q[2].name, real=True)


def test_array_elements_sort_as_the_c_they_print():
    """sympy orders the terms of sums and products by name: the generated files keep the order
    they had when the names were the C text."""
    printer = DynamicsCPrinter("double")
    symbols = ([ArrayElement(a, i) for a in ("q", "qd", "qdd", "tau", "u") for i in (0, 1, 2, 9, 10, 11)]
               + [parameter_field(f, i) for f in ("mass", "com", "coulomb_friction", "base") for i in (1, 10)]
               + [parameter_field("com", i, k) for i in (1, 10) for k in (1, 2, 10)]
               + list(sp.symbols("t0 t1 t9 t10 t100", real=True)))
    by_sympy = sorted(symbols, key=cmp_to_key(sp.Basic.compare))
    by_text = sorted(symbols, key=printer.print_expression)
    assert by_sympy == by_text


@pytest.mark.parametrize("expr, counts", [
    (t1 * t2 + 3 * t3 - t4, {"add": 2, "mul": 2}),        # the -1 of -t4 is the subtraction
    (t1 * t2 * t3, {"mul": 2}),
    (t1**3, {"mul": 2}),
    (1 / t1, {"div": 1}),
    (sp.sin(q[0]) + sp.cos(q[0]), {"add": 1, "call": 2}),
    (sp.sqrt(t1), {"call": 1}),
    (sp.Rational(1, 3) * q[0], {"mul": 1}),               # numbers are free
    (q[0], {}),
])
def test_operation_counts(expr, counts):
    assert dict(operation_counts(expr)) == counts
    assert count_operations(expr) == sum(counts.values())


def test_the_numeric_tape_reads_array_elements_as_rows():
    """generator/derivation/numeric_tape.py prints the same typed elements as rows of its input arrays,
    also inside what it hands to sympy's NumPy printer (a Piecewise)."""
    tape = Tape()
    a = tape.define(sp.sin(q[0]) * q[1])
    b = tape.define(sp.Piecewise((q[0], q[1] > 0), (q[1], True)))
    program = numpy_function(tape, ("q",), [a, b])
    x = np.array([[0.5, 1.0], [2.0, -1.0], [0.0, 0.0]])
    np.testing.assert_allclose(program(x), [np.sin(x[0]) * x[1], np.where(x[1] > 0, x[0], x[1])])
    with pytest.raises(ValueError, match="not an input"):
        numpy_function(tape, ("qd",), [a])
