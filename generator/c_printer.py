"""C99 expression printer for generated dynamics code, double or single precision."""
from __future__ import annotations

import numpy as np
import sympy as sp
from sympy.codegen.ast import float32, float64, real
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE

PRECISIONS = ("double", "float")


class DynamicsCPrinter(C99CodePrinter):
    """sympy's C99 printer with the conventions of the generated files.

    - Small integer powers become products (x*x): exact in IEEE arithmetic and faster than pow().
    - In float mode every literal carries F and every call is the float variant (sinf), so no
      double arithmetic is left for a single-precision FPU (sympy's type-alias mechanism).
    - Symbols can be renamed at print time (`names`), so a function's temporaries read t0, t1, ...
      without rebuilding expressions.
    """

    def __init__(self, precision: str = "double", names: dict | None = None):
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        alias = float32 if precision == "float" else float64
        # order="none": print sums in sympy's stored (canonical, hash-independent) argument
        # order instead of re-sorting every term, which dominated generation time.
        super().__init__({"type_aliases": {real: alias}, "order": "none"})
        self.precision = precision
        self.names = names if names is not None else {}

    def _print_Symbol(self, expr):
        name = self.names.get(expr)
        return name if name is not None else super()._print_Symbol(expr)

    def literal(self, value) -> str:
        """Shortest literal that reads back as the nearest value of the target type."""
        number = float(value)
        if self.precision == "float":
            number = float(np.float32(number))
        if not np.isfinite(number):
            raise ValueError(f"a constant of the model ({float(value):.3g}) overflows {self.precision}; "
                             "check the model's magnitudes")
        text = str(np.float32(number)) if self.precision == "float" else repr(number)
        if not any(ch in text for ch in ".e"):
            text += ".0"
        return text + ("F" if self.precision == "float" else "")

    def _print_Rational(self, expr):
        # Constants were folded exactly; they are rounded once, here.
        return self.literal(expr)

    def _print_Float(self, expr):
        return self.literal(expr)

    def _print_Integer(self, expr):
        return str(int(expr)) if abs(int(expr)) <= 2**24 else self.literal(expr)

    def _print_Mul(self, expr):
        coeff, rest = expr.as_coeff_Mul()
        if coeff.is_Rational and not coeff.is_Integer:
            sign = "-" if coeff < 0 else ""
            return f"{sign}{self.literal(abs(coeff))}*{self.parenthesize(rest, PRECEDENCE['Mul'], strict=True)}"
        return super()._print_Mul(expr)

    def _print_sign(self, expr):
        # sign(0) = 0 as in sympy, in the real type: (x > 0) - (x < 0) would be an int,
        # which -Wconversion rejects in float builds.
        x = self._print(expr.args[0])
        one, zero = self.literal(1), self.literal(0)
        return f"(({x}) > {zero} ? {one} : (({x}) < {zero} ? -{one} : {zero}))"

    def _print_Pow(self, expr):
        base, exp = expr.args
        b = self.parenthesize(base, PRECEDENCE["Mul"])
        if exp.is_Integer and 2 <= exp <= 4:
            return "*".join([b] * int(exp))
        if exp == -1:
            return f"{self.literal(1)}/{b}"
        return super()._print_Pow(expr)


def count_operations(expr) -> int:
    """Floating-point operations as the printed C performs them (numbers are free)."""
    if expr.is_Atom:
        return 0
    args = expr.args
    inner = sum(count_operations(a) for a in args)
    if expr.is_Add:
        return inner + len(args) - 1
    if expr.is_Mul:
        # a -1 factor is a subtraction in the enclosing sum, not a multiply
        return inner + len(args) - 1 - (1 if args[0] == -1 else 0)
    if expr.is_Pow:
        exp = args[1]
        return inner + (int(exp) - 1 if exp.is_Integer and exp > 1 else 1)
    return inner + 1              # a function call
