"""The tape (generator/derivation/tape.py): define names each new expression once, keeps
atoms inline, and program_for gives exactly the assignments an output needs, in order."""
from __future__ import annotations

import sympy as sp

from generator.derivation.tape import Tape

x, y, z = sp.symbols("x y z", real=True)


def test_atoms_and_negated_atoms_stay_inline():
    tape = Tape()
    for atom in (x, -x, sp.Integer(3), sp.Rational(1, 2), sp.Float(2.5)):
        assert tape.define(atom) == atom
    assert len(tape) == 0


def test_the_same_expression_gets_the_same_symbol():
    tape = Tape("s")
    a = tape.define(x * y)
    assert a.name == "s0" and a.is_real
    assert tape.define(y * x) is a              # sympy's canonical order: one key
    b = tape.define(a + z)
    assert b.name == "s1" and tape.define(z + a) is b
    assert tape.define(x * z) not in (a, b)
    assert len(tape) == 3


def test_program_for_is_the_needed_assignments_in_definition_order():
    tape = Tape()
    a = tape.define(x * y)
    dead = tape.define(sp.sin(x))
    b = tape.define(a + z)
    c = tape.define(b * a)
    program = tape.program_for([c])
    assert [s.target for s in program] == [a, b, c]
    assert dead not in {s.target for s in program}
    # every symbol an assignment reads is an input or was assigned before it
    seen = set()
    for s in program:
        assert all(f in seen or f in (x, y, z) for f in s.value.free_symbols)
        seen.add(s.target)
    assert tape.program_for([x + 1]) == []
    assert [s.target for s in tape.program_for([dead, a])] == [a, dead]


def test_expand_substitutes_every_intermediate():
    tape = Tape()
    a = tape.define(x * y)
    b = tape.define(sp.cos(a) + z)
    c = tape.define(b ** 2 - a)
    assert sp.expand(tape.expand(c) - ((sp.cos(x * y) + z) ** 2 - x * y)) == 0
    assert tape.expand(x) == x
