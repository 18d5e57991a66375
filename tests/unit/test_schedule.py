"""The latency schedule of straight-line statements (generator/emission/schedule.py): a
dependency-respecting permutation of the tape's program whose values are bitwise those of
tape order, which starts a long chain (an LDL^T's dependent divisions) ahead of independent
work the tape put first; and what it changes in the generated code (serial spatial chains
only)."""
from __future__ import annotations

import numpy as np
import sympy as sp

from generator.derivation.ldlt import ldlt_solve
from generator.derivation.tape import Tape
from generator.emission.c_functions import LATENCY_SCHEDULED
from generator.emission.c_printer import count_operations
from generator.emission.options import GenerationOptions
from generator.emission.render import generate
from generator.emission.schedule import expression_latency, latency_order
from generator.emission.statements import Temporary
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.model.robots import erd_path

from test_ldlt import numeric, random_spd, symmetric_symbols


def facts(a):
    return count_operations(a.value), 0, a.value.free_symbols


def run(program, values):
    env = dict(values)
    for a in program:
        env[a.target] = float(a.value.xreplace(env))
    return env


def test_an_ldlt_solve_behind_independent_work_starts_first_and_gives_the_same_bits():
    n = 5
    tape = Tape()
    # independent work first in tape order (as the bias forces before forward dynamics' LDL^T)
    u = sp.symbols("u0:40", real=True)
    work = [tape.define(u[k] * u[(k + 1) % 40] + u[(k + 2) % 40]) for k in range(40)]
    work = [tape.define(w * work[k - 1] - u[k]) for k, w in enumerate(work)]
    Hs, h = symmetric_symbols(n)
    b = sp.symbols(f"b0:{n}", real=True)
    x, pivots = ldlt_solve(tape, Hs, list(b))
    outputs = [*x, *work]
    program = tape.program_for(outputs)
    order = latency_order(program, facts, {})

    assert sorted(a.target.name for a in order) == sorted(a.target.name for a in program)
    defined = set()
    for a in order:
        assert not (a.value.free_symbols & {p.target for p in program}) - defined, a
        defined.add(a.target)

    def first_division(p):
        return next(k for k, a in enumerate(p) if any(e.exp == -1 for e in a.value.atoms(sp.Pow)))
    last_work = max(k for k, a in enumerate(order) if a.target in set(work))
    assert first_division(program) > len(work) and first_division(order) < last_work

    H = random_spd(n, 4)
    rng = np.random.default_rng(5)
    values = {**numeric(H, h, n), **dict(zip(b, rng.standard_normal(n))), **dict(zip(u, rng.uniform(0.5, 1.5, 40)))}
    tape_values, scheduled_values = run(program, values), run(order, values)
    assert all(tape_values[a.target] == scheduled_values[a.target] for a in program)   # bitwise
    np.testing.assert_allclose([scheduled_values[s] for s in x], np.linalg.solve(H, values_of(b, values)),
                               rtol=1e-12)


def values_of(symbols, values):
    return np.array([values[s] for s in symbols])


def test_latency_is_the_printed_evaluation_depth():
    a, b, c, d = sp.symbols("a b c d", real=True)
    assert expression_latency(a * b + c) == 6          # a multiply, then an add
    assert expression_latency(a * b * c * d) == 9      # three dependent multiplies
    assert expression_latency(1 / a) == 13
    assert expression_latency(sp.sin(a) * b) == 43


def in_tape_order(f) -> bool:
    """Every temporary t<k> after t<k-1>, as the tape numbers them."""
    numbers = [int(s.name[1:]) for s in f.statements if isinstance(s, Temporary) and s.name[1:].isdigit()]
    return numbers == sorted(numbers)


def test_serial_spatial_chains_are_scheduled_and_the_planar_arm_is_not():
    """The scheduled functions of a URDF chain leave tape order, but for the articulated-body
    forward dynamics (recipes.SCHEDULED_SHAPES); the planar arm's (--links N, whose code is
    kept byte for byte) do not."""
    model = load_any_model(erd_path("ur_description/urdf/ur5_robot.urdf"), name="ur5", tip="tool0")
    ur5 = {f.name: f for f in generate(model).functions}
    assert not any(in_tape_order(ur5[name]) for name in ("mass_matrix", "inverse_dynamics", "forward_dynamics"))
    aba = {f.name: f for f in generate(model, GenerationOptions(forward_dynamics="aba")).functions}
    assert in_tape_order(aba["forward_dynamics"]) and "articulated-body" in aba["forward_dynamics"].summary
    planar = {f.name: f for f in generate(uniform_model(3)).functions}
    assert all(in_tape_order(planar[name]) for name in LATENCY_SCHEDULED if name in planar)
