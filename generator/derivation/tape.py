"""A straight-line program of small sympy expressions, with value numbering.

The derivation never builds big expression trees: every intermediate it names is a
Symbol bound to a small expression of earlier symbols (ROBOTRAN/SYMORO style). Two
requests for the same expression get the same symbol, which is common-subexpression
elimination by construction and costs a dict look-up instead of a global sympy.cse.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class Assignment:
    target: sp.Symbol
    value: sp.Expr


class Tape:
    def __init__(self, prefix: str = "t"):
        self._prefix = prefix
        self._assignments: list[Assignment] = []
        self._value_of: dict[sp.Symbol, sp.Expr] = {}
        self._symbol_for: dict[sp.Expr, sp.Symbol] = {}

    def define(self, expr) -> sp.Expr:
        """Name `expr` (or return its existing name); atoms and negated atoms stay inline."""
        expr = sp.sympify(expr)
        if expr.is_Atom or (expr.is_Mul and len(expr.args) == 2
                            and expr.args[0] == -1 and expr.args[1].is_Atom):
            return expr
        sym = self._symbol_for.get(expr)
        if sym is None:
            sym = sp.Symbol(f"{self._prefix}{len(self._assignments)}", real=True)
            self._assignments.append(Assignment(sym, expr))
            self._value_of[sym] = expr
            self._symbol_for[expr] = sym
        return sym

    def __len__(self) -> int:
        return len(self._assignments)

    def program_for(self, outputs) -> list[Assignment]:
        """The assignments `outputs` depend on, in dependency order (dead code dropped)."""
        needed: set[sp.Symbol] = set()
        stack = [s for e in outputs for s in sp.sympify(e).free_symbols if s in self._value_of]
        while stack:
            sym = stack.pop()
            if sym in needed:
                continue
            needed.add(sym)
            stack.extend(s for s in self._value_of[sym].free_symbols
                         if s in self._value_of and s not in needed)
        return [a for a in self._assignments if a.target in needed]

    def expand(self, expr) -> sp.Expr:
        """`expr` with every named intermediate substituted away (for symbolic checks)."""
        expr = sp.sympify(expr)
        for a in reversed(self.program_for([expr])):
            expr = expr.xreplace({a.target: a.value})
        return expr
