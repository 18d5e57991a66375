"""C99 expression printer for generated dynamics code, double or single precision."""
from __future__ import annotations

import math
import struct
from collections import Counter
from functools import singledispatchmethod

import sympy as sp
from sympy.codegen.ast import float32, float64, real
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE

from ..derivation.arrays import ArrayElement
from .options import PRECISIONS
from .statements import BeginColumnLoop, EndColumnLoop, Guard, Return, Store, Temporary


def _to_float32(x: float) -> float:
    try:
        return struct.unpack("f", struct.pack("f", x))[0]
    except OverflowError:
        return math.copysign(math.inf, x)


def _shortest_float32(x: float) -> str:
    """Fewest significant digits that read back as the same single-precision value."""
    for digits in range(1, 10):
        text = f"{x:.{digits}g}"
        if _to_float32(float(text)) == x:
            return text
    return f"{x:.9g}"


class CText(str):
    """C the generator wrote (this printer's expressions, a template's macros and blocks), as
    opposed to a model's text: render.comment_safe passes it through unchanged (a printed
    Piecewise spans lines)."""


def c_string_literal(text: str) -> CText:
    """`text` as a C99 string literal holding exactly its UTF-8 bytes: printable ASCII as itself
    but for \\, \" and ? (\\?, so that no trigraph forms), every other byte as a three-digit
    octal escape (which no following character can extend, unlike a hex escape)."""
    out = []
    for byte in text.encode("utf-8"):
        c = chr(byte)
        if c in '\\"?':
            out.append("\\" + c)
        elif " " <= c <= "~":
            out.append(c)
        else:
            out.append(f"\\{byte:03o}")
    return CText('"' + "".join(out) + '"')


class DynamicsCPrinter(C99CodePrinter):
    """sympy's C99 printer with the conventions of the generated files.

    - Small integer powers become products (x*x): exact in IEEE arithmetic and faster than pow().
    - In float mode every literal carries F and every call is the float variant (sinf), so no
      double arithmetic is left for a single-precision FPU (sympy's type-alias mechanism).
    - Sums and products of the derivation's small expressions print on a fast path that
      builds no new sympy objects (sympy's general Mul printer splits numerator and
      denominator by arithmetic, which dominated generation time at 100 links).
    - Typed array elements (derivation/arrays.py) print as q[3] or p->com[2][1].
    - statement(node, prefix) prints a node of generator/emission/statements.py as its C lines.
    """

    def __init__(self, precision: str = "double"):
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        alias = float32 if precision == "float" else float64
        # order="none": print sums in sympy's stored (canonical, hash-independent) argument
        # order instead of re-sorting every term, which dominated generation time.
        super().__init__({"type_aliases": {real: alias}, "order": "none"})
        self.precision = precision
        self._printed: dict = {}     # a tape value shared by many functions is printed once

    def literal(self, value) -> str:
        """Shortest literal that reads back as the nearest value of the target type."""
        number = float(value)
        if self.precision == "float":
            number = _to_float32(number)
        if not math.isfinite(number):
            raise ValueError(f"a constant of the model ({float(value):.3g}) overflows {self.precision}; "
                             "check the model's magnitudes")
        text = _shortest_float32(number) if self.precision == "float" else repr(number)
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

    def print_expression(self, expr) -> CText:
        """doprint for a plain expression, without doprint's whole-tree preprocessing."""
        text = self._printed.get(expr)
        if text is None:
            text = self._printed[expr] = CText(self._print(expr))
        return text

    def _print_Symbol(self, expr):
        if isinstance(expr, ArrayElement):
            pointer = f"{expr.struct}->" if expr.struct else ""
            return pointer + expr.array + "".join(f"[{i}]" for i in expr.index)
        return super()._print_Symbol(expr)

    @singledispatchmethod
    def statement(self, node, prefix: str) -> CText:
        """The C lines of `node` in a function of the model `prefix`, indented for its body
        (the templates expand generator.emission.statements.SinCos and KernelCall themselves)."""
        raise TypeError(f"no C statement for {type(node).__name__}")

    def value(self, expr) -> str:
        """`expr` as the value of a variable of the real type (a statement's right-hand side);
        the vector printer (simd.py) broadcasts the ones that read no per-state input."""
        return self.print_expression(expr)

    def broadcast(self, text: str) -> str:
        """C `text` of the scalar real type, made a value of the printed type (here: itself)."""
        return text

    @statement.register
    def _(self, node: Temporary, prefix: str) -> CText:
        return CText(f"    const {prefix}_real {node.name} = {self.value(node.value)};")

    @statement.register
    def _(self, node: Store, prefix: str) -> CText:
        index = f"{node.index} + {node.column}" if node.column else str(node.index)
        return CText(f"    {node.array}[{index}] = {self.value(node.value)};")

    @statement.register
    def _(self, node: Return, prefix: str) -> CText:
        return CText(f"    return {self.print_expression(node.value)};")

    @statement.register
    def _(self, node: Guard, prefix: str) -> CText:
        return CText(f"    if (!({self.print_expression(node.pivot)} > {self.print_expression(node.threshold)})) {{\n"
                     f"        return {prefix.upper()}_ERR_NOT_POSITIVE_DEFINITE;\n"
                     "    }")

    @statement.register
    def _(self, node: BeginColumnLoop, prefix: str) -> CText:
        j, size, u = node.variable, node.size, node.seed
        return CText(f"    {{\n"
                     f"        int {j};\n"
                     f"        for ({j} = 0; {j} < {size}; ++{j}) {{\n"
                     f"            /* column {j}: the tangent along {u} = e_{j} */\n"
                     f"            {prefix}_real {u}[{size}];\n"
                     f"            int k;\n"
                     f"            for (k = 0; k < {size}; ++k) {{\n"
                     f"                {u}[k] = {self.broadcast(f'k == {j} ? {self.literal(1)} : {self.literal(0)}')};\n"
                     "            }")

    @statement.register
    def _(self, node: EndColumnLoop, prefix: str) -> CText:
        return CText("        }\n    }")

    def _print_Add(self, expr):
        out = []
        for k, term in enumerate(expr.args):
            text = self._print(term)
            if text.startswith("-"):
                out.append((" - " if k else "-") + text[1:])
            else:
                out.append((" + " if k else "") + text)
        return "".join(out)

    def _print_Mul(self, expr):
        args = expr.args
        coeff = args[0] if args[0].is_Number else sp.S.One
        factors = args[1:] if args[0].is_Number else args
        if any(f.is_Pow and f.exp.is_negative for f in factors):   # a quotient: sympy's way
            return super()._print_Mul(expr)
        body = "*".join(f"({self._print(f)})" if f.is_Add else self._print(f) for f in factors)
        if coeff == 1:
            return body
        if coeff == -1:
            return "-" + body
        sign = "-" if coeff < 0 else ""
        return f"{sign}{self._print(abs(coeff))}*{body}"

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


def operation_counts(expr) -> Counter:
    """Floating-point operations as the printed C performs them, by kind: "add" (also
    subtractions), "mul", "div" and "call" (numbers are free)."""
    counts = Counter()
    stack = [expr]
    while stack:
        e = stack.pop()
        if e.is_Atom:
            continue
        args = e.args
        stack.extend(args)
        if e.is_Add:
            counts["add"] += len(args) - 1
        elif e.is_Mul:
            # a -1 factor is a subtraction in the enclosing sum, not a multiply
            counts["mul"] += len(args) - 1 - (1 if args[0] == -1 else 0)
        elif e.is_Pow:
            exp = args[1]
            if exp.is_Integer and exp > 1:
                counts["mul"] += int(exp) - 1
            else:
                counts["div" if exp == -1 else "call"] += 1
        else:
            counts["call"] += 1
    return counts


def count_operations(expr) -> int:
    """Floating-point operations as the printed C performs them (numbers are free)."""
    return sum(operation_counts(expr).values())
