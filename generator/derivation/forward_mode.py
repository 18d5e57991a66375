"""Forward-mode differentiation of the tape's straight-line program.

The tangent of every named intermediate along a direction is itself named on the tape, in
program order, so derivatives share subexpressions like everything else and cost a small
multiple of the program they differentiate; an intermediate that does not depend on the
direction's inputs gets the exact tangent 0 and costs nothing. Directions are given by
seeds, the tangents of input symbols (e.g. {q[j]: 1} for d/dq_j, or {q[k]: qd[k]} for d/dt).

sign(x) is taken to have derivative 0 (its derivative away from x = 0; at x = 0 the exact
Coulomb law has none).
"""
from __future__ import annotations

import sympy as sp

from .tape import Tape


class ForwardMode:
    def __init__(self, tape: Tape):
        self.tape = tape
        self._tangents: dict = {}       # direction key -> {symbol: tangent}
        self._moving: dict = {}         # direction key -> symbols whose tangent is not 0
        self._programs: dict = {}       # outputs -> [(assignment, its free symbols)]

    def tangents(self, outputs, seeds: dict, key) -> list:
        """d(outputs) along the direction `seeds` (input symbol -> tangent); `key` names the
        direction, so asking again (for more outputs) reuses what is known. An assignment none
        of whose symbols moves gets the tangent 0 without any sympy work, so many directions
        through one program (a regressor's) cost what they differentiate, not the program."""
        known = self._tangents.setdefault(key, {})
        moving = self._moving.setdefault(key, {s for s, t in seeds.items() if t != 0})
        for a, symbols in self._program(outputs):
            if a.target in known:
                continue
            if symbols.isdisjoint(moving):
                known[a.target] = sp.S.Zero
                continue
            known[a.target] = t = self._define(self._local(a.value, known, seeds))
            if t != 0:
                moving.add(a.target)
        return [self._define(self._local(sp.sympify(e), known, seeds)) for e in outputs]

    def _program(self, outputs):
        key = tuple(outputs)
        if key not in self._programs:
            self._programs[key] = [(a, a.value.free_symbols) for a in self.tape.program_for(outputs)]
        return self._programs[key]

    def _define(self, expr):
        return expr if expr == 0 else self.tape.define(expr)

    def _local(self, e, known, seeds):
        """The tangent of one small expression from its arguments' tangents."""
        if e.is_Number:
            return sp.S.Zero
        if e.is_Symbol:
            if e in known:
                return known[e]
            return sp.sympify(seeds.get(e, 0))
        if e.is_Add:
            terms = [t for t in (self._local(a, known, seeds) for a in e.args) if t != 0]
            return sp.Add(*terms) if len(terms) > 1 else terms[0] if terms else sp.S.Zero
        if e.is_Mul:
            args, terms = e.args, []
            for k, a in enumerate(args):
                t = self._local(a, known, seeds)
                if t != 0:
                    terms.append(sp.Mul(*args[:k], t, *args[k + 1:]))
            return sp.Add(*terms)
        if e.is_Pow:
            base, exp = e.args
            if not exp.is_Number:
                raise NotImplementedError(f"tangent of {e}")
            t = self._local(base, known, seeds)
            return sp.S.Zero if t == 0 else exp * base ** (exp - 1) * t
        if isinstance(e, (sp.sin, sp.cos, sp.tanh, sp.Abs, sp.sign)):
            x = e.args[0]
            t = self._local(x, known, seeds)
            if t == 0:
                return sp.S.Zero
            d = self.tape.define
            if isinstance(e, sp.sin):
                return d(sp.cos(x)) * t
            if isinstance(e, sp.cos):
                return -d(sp.sin(x)) * t
            if isinstance(e, sp.tanh):
                return (1 - d(sp.tanh(x)) ** 2) * t
            if isinstance(e, sp.Abs):
                return sp.sign(x) * t
            return sp.S.Zero
        if isinstance(e, sp.Piecewise):
            return sp.Piecewise(*((self._local(v, known, seeds), c) for v, c in e.args))
        raise NotImplementedError(f"tangent of {type(e).__name__}: {e}")
