"""The one decider of trigonometric identities (generator/tools/fourier.py): its Fourier form is
canonical, so identities are recognised and any changed coefficient is seen."""
from __future__ import annotations

import sympy as sp
from sympy import cos, sin

from generator.tools.fourier import derivative, equal, fourier, is_zero, to_expr


X, Y = sp.symbols("x y", real=True)
A = sp.Symbol("a")


def test_identities_are_zero():
    assert is_zero(sin(X) ** 2 + cos(X) ** 2 - 1, [X, Y])
    assert is_zero(cos(X + Y) - cos(X) * cos(Y) + sin(X) * sin(Y), [X, Y])
    assert is_zero(sin(X) ** 4 - (1 - cos(X) ** 2) ** 2, [X, Y])
    assert equal(2 * sin(X) * cos(X), sin(2 * X), [X, Y])
    assert equal(sin(X) ** 3, 3 * sin(X) / 4 - sin(3 * X) / 4, [X])


def test_non_identities_are_not():
    assert not is_zero(sin(X) ** 2 - cos(X) ** 2, [X, Y])
    assert not is_zero(cos(X + Y) - cos(X), [X, Y])
    assert not equal(A * cos(X), 2 * A * cos(X), [X, Y])


def test_the_form_is_unique_and_round_trips():
    assert fourier(sin(X) ** 2 + cos(X) ** 2, [X, Y]) == {("1", (0, 0), ()): 1}
    assert fourier(A * cos(X - Y), [X, Y]) == {("cos", (1, -1), (("a", 1),)): 1}
    assert fourier(sin(-X), [X, Y]) == {("sin", (1, 0), ()): -1}
    e = A * cos(X) ** 2 * sin(Y) - 3 * sin(X + 2 * Y) / 7
    assert equal(to_expr(fourier(e, [X, Y]), [X, Y]), e, [X, Y])
    assert derivative(fourier(A * cos(X + 2 * Y), [X, Y]), 1) == fourier(-2 * A * sin(X + 2 * Y), [X, Y])
