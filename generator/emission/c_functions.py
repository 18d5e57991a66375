"""From derivation to C function bodies: the API's functions as statement lists.

This is the code-generation layer's middle: it asks the derivation for each output on one
shared tape, keeps the assignments each function needs (named t0, t1, ... by the tape) and
counts their operations, as typed statements (generator/emission/statements.py). The C printer
prints them and the templates place them into files (render.py).
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from functools import cached_property

import sympy as sp

from .api import REGRESSOR_MAX_DOF, STATE_INPUTS, Body, Build, functions_for, input_length
from ..derivation.ir import Derived
from ..derivation.recipes import RECIPES, Context
from ..derivation.base_parameters import base_parameters
from .c_abi import Argument
from .c_printer import count_operations, operation_counts
from ..derivation.arrays import ArrayElement, parameter_field
from ..derivation.dynamics import derivations, input_symbols
from ..model.planar_loader import as_chain
from ..derivation.tape import Tape
from .options import GenerationOptions
from .schedule import latency_order
from ..model.chain import is_serial_chain
from ..model.faces import SPATIAL
from ..model.standard_parameters import standard_parameters
from .statements import (BeginColumnLoop, EndColumnLoop, Guard, KernelCall, Return, SinCos, Store,
                         Temporary)
from .. import progress


PARAMS_ARGUMENT = Argument("p", 0, True, is_params=True)


@dataclass(frozen=True)
class CFunction:
    name: str          # without the model prefix
    returns: str       # "void", "int" (a status) or "real" (a scalar result)
    args: tuple[Argument, ...]
    summary: str
    statements: tuple       # generator/emission/statements.py nodes
    unused: tuple[str, ...]    # arguments the body never reads, cast to (void)
    operations: int
    trig_calls: int
    local_arrays: tuple[tuple[str, int], ...] = ()   # (name, length), filled by the statements
    operation_kinds: dict = field(default_factory=dict)   # {"add": .., "mul": .., ...}: operations
                               # by kind (kernels' loops, counted in `operations`, are not split)


# Up to this size H and C are unrolled straight-line code. Beyond it their O(n^2) entries
# come from a loop over O(n) per-link vectors: the same recurrences and arithmetic, but
# gcc -O2 needs seconds instead of minutes (n = 100 unrolled: 350 s and 3 GB) for them.
UNROLLED_MATRIX_MAX_LINKS = 20

# The functions whose statements are latency-scheduled (schedule.py) on a fixed-base serial
# spatial chain: the single-call dynamics, measured on the Panda and the UR5. A planar arm's
# output stays in tape order (byte for byte its long-standing code), as do trees' and the
# derivatives' (not measured under this order yet); of forward dynamics only the shapes of
# recipes.SCHEDULED_SHAPES (Derived.scheduled).
LATENCY_SCHEDULED = frozenset({"mass_matrix", "coriolis_matrix", "coriolis", "gravity", "inverse_dynamics",
                               "forward_dynamics", "dynamics"})


def latency_scheduled(model, name: str) -> bool:
    return name in LATENCY_SCHEDULED and model.face is SPATIAL and is_serial_chain(model)


def _tail_operations(n: int) -> int:
    """templates/kernels.j2 forward_dynamics_tail: two n x n substitutions, L^-1, H^-1."""
    solves = 2 * (2 * n * n * (n - 1) + n * n)
    inverse = sum(2 * (i - j - 1) for j in range(n) for i in range(j + 1, n))
    hinv = n * (n - 1) // 2 + sum(2 * (n - j - 1) for i in range(n) for j in range(i, n))
    return solves + inverse + hinv


def _tree_tail_operations(n: int, parents, ends, blocks) -> int:
    """templates/kernels.j2 forward_dynamics_tree_tail: the two substitutions along the parent
    array (4 operations per column of its block, body and ancestor, each way, and the 2 of
    -D^-1), L^-1 on L's pattern, H^-1 as the sum of m_c m_c^T / D_c (2 operations per entry
    of the upper triangle of c .. end[c] - 1, and the 1 of its scale)."""
    depth = []                          # ancestors of each body (parents[i] < i)
    for p in parents:
        depth.append(0 if p < 0 else depth[p] + 1)
    width = [last - first for first, last in blocks for _ in range(first, last)]
    solves = sum(8 * depth[k] * width[k] + 2 * width[k] for k in range(n))
    inverse = sum(a * (a - 1) for a in depth)     # 2 per (c, j) with c between j and i
    hinv = sum((ends[c] - c) * (ends[c] - c + 1) + ends[c] - c for c in range(n))
    return solves + inverse + hinv


# (n, the kernel's arguments) -> operations
KERNEL_OPERATIONS = {
    "mass_matrix": lambda n: 2 * n * (n - 1),           # H_ij = H_{i+1,j} + r_i . h_j
    "coriolis_matrix": lambda n: 9 * n * (n - 1) // 2,  # + r_i . hdot_j above, + w_j (r_j x h_i) below
    "forward_dynamics_tail": _tail_operations,
    "forward_dynamics_tree_tail": _tree_tail_operations,
    # per pair: 3 forces turned and levered (8 ops each) and u turned (6), 7 + 5 for the entries
    "derivative_pairs": lambda n, *_: 14 * n + 42 * n * (n - 1) // 2,
    # 3n columns, each down (17 operations a link; identity column j from the pair holding it
    # down: links j | 1 (n - 1 at most) to 0) and up (18)
    "articulated_solves": lambda n: (2 * n * n + 17 * (2 * n * n + sum(min(j | 1, n - 1) + 1 for j in range(n)))
                                     + 18 * 3 * n * n),
}


def _trig_calls(expr) -> int:
    return sum(1 for f in expr.atoms(sp.Function) if isinstance(f, (sp.sin, sp.cos)))


def _sin_cos_pairs(program):
    """{target: (index of the first, its SinCos)} for every sin(x) / cos(x) in the program;
    a lone one gets a scratch partner (<name>_sin or <name>_cos, never read), so each angle
    costs one reduction."""
    by_arg: dict = {}
    for k, a in enumerate(program):
        if isinstance(a.value, (sp.sin, sp.cos)):
            entry = by_arg.setdefault(a.value.args[0], {"first": k})
            entry["sin" if isinstance(a.value, sp.sin) else "cos"] = a.target
    pairs = {}
    for angle, entry in by_arg.items():
        s, c = entry.get("sin"), entry.get("cos")
        node = SinCos(s.name if s else f"{c.name}_sin", c.name if c else f"{s.name}_cos", angle,
                      reads_sine=s is not None, reads_cosine=c is not None)
        for target in (s, c):
            if target is not None:
                pairs[target] = (entry["first"], node)
    return pairs


class _CountedTape:
    """Each assignment counted once, however many functions need it (the C printer prints
    each once too: temporaries keep their tape names, so the text is the same everywhere)."""

    def __init__(self, tape: Tape, inline_trig: bool):
        self.tape, self.inline_trig = tape, inline_trig
        self._cache: dict = {}
        self.latencies: dict = {}      # schedule.latency_order's, by target

    def assignment(self, a):
        """(operations, trig calls, free symbols, operations by kind) of assignment `a`."""
        entry = self._cache.get(a.target)
        if entry is None:
            kinds = operation_counts(a.value)
            entry = self._cache[a.target] = (sum(kinds.values()), _trig_calls(a.value),
                                             a.value.free_symbols, kinds)
        return entry


def _split_by_seeds(program, seeds):
    """(what does not depend on the seeds, what does), each in program order."""
    dependent, before, inside = set(seeds), [], []
    for a in program:
        if a.value.free_symbols & dependent:
            dependent.add(a.target)
            inside.append(a)
        else:
            before.append(a)
    return before, inside


def _function(counted: _CountedTape, name: str, returns: str, args, summary, phases, n: int,
              guards=(), local_arrays=(), columns=None, scheduled=False, callees=None) -> CFunction:
    """The statements of `phases` [(stores [((array, index), or None to return it, expr)],
    kernel (name, *arguments) or None)]:
    per phase the assignments its stores need that no earlier phase computed, the stores, then
    its templates/kernels.j2 loop (which may fill arrays a later phase's expressions read).
    `guards` are (pivot, threshold) pairs of the first phase, each checked as soon as its pivot
    is computed; `columns` (a derivation.ir.ColumnLoop) adds a loop over the columns of one n x n
    output to the last phase, before its stores. `scheduled`: each phase's assignments in
    schedule.latency_order, not tape order. The kernel call_function calls a function of
    `callees` (those built so far, by name), whose operations and sin/cos it counts."""
    emitted, blocks = set(), []
    for index, (stores, kernel) in enumerate(phases):
        looped = columns is not None and index == len(phases) - 1
        wanted = ([e for _, e in stores] + ([t for _, t in guards] if index == 0 else [])
                  + (list(columns.column) if looped else []))
        program = [a for a in counted.tape.program_for(wanted) if a.target not in emitted]
        body = []
        if looped:
            program, body = _split_by_seeds(program, columns.seeds)
        if scheduled:
            program = latency_order(program, counted.assignment, counted.latencies)
        emitted.update(a.target for a in program + body)
        blocks.append((program, body if looped else None, stores, kernel))
    whole = [a for program, _, _, _ in blocks for a in program]
    # a guard goes right after the later of its pivot and threshold (both are needed,
    # and everything that divides by the pivot comes after both)
    position = {a.target: k for k, a in enumerate(whole)}

    def defined_at(expr):      # an articulated-body pivot may be an expression (-t4) of temporaries
        return max((position.get(s, -1) for s in sp.sympify(expr).free_symbols), default=-1)

    guards_after: dict[int, list] = {}
    for pivot, threshold in guards:
        at = max(defined_at(pivot), defined_at(threshold))
        guards_after.setdefault(at, []).append(Guard(sp.sympify(pivot), sp.sympify(threshold)))
    statements, ops, trig, used = list(guards_after.get(-1, [])), 0, 0, set()
    kinds = Counter()
    trig_pairs = _sin_cos_pairs(whole) if counted.inline_trig else {}
    k = 0
    for program, body, stores, kernel in blocks:
        for a in program:
            a_ops, a_trig, a_symbols, a_kinds = counted.assignment(a)
            kinds += a_kinds
            pair = trig_pairs.get(a.target)
            if pair is None:
                statements.append(Temporary(a.target.name, a.value))
            elif pair[0] == k:      # the first of sin(x), cos(x): one <prefix>_sincos for both
                statements.append(pair[1])
            ops += a_ops
            trig += a_trig
            used |= a_symbols
            statements.extend(guards_after.get(k, []))
            k += 1
        if body is not None:
            size = len(columns.seeds)
            statements.append(BeginColumnLoop("j", size, columns.seeds[0].array))
            loop_ops, loop_kinds = 0, Counter()
            for a in body:
                a_ops, _, a_symbols, a_kinds = counted.assignment(a)
                loop_kinds += a_kinds
                statements.append(Temporary(a.target.name, a.value))
                loop_ops += a_ops
                used |= a_symbols
            for i, expr in enumerate(columns.column):
                statements.append(Store(columns.output, i * size, sp.sympify(expr), column="j"))
            statements.append(EndColumnLoop())
            ops += size * loop_ops
            kinds.update({kind: size * v for kind, v in loop_kinds.items()})
            used -= set(columns.seeds)
        for target, expr in stores:
            expr = sp.sympify(expr)
            statements.append(Return(expr) if target is None else Store(*target, expr))
            kinds += operation_counts(expr)
            ops += count_operations(expr)
            used |= expr.free_symbols
        if kernel is not None:
            kernel, *kernel_args = kernel
            statements.append(KernelCall(kernel, tuple(kernel_args)))
            if kernel == "call_function":
                ops += callees[kernel_args[0]].operations
                trig += callees[kernel_args[0]].trig_calls
            else:
                ops += KERNEL_OPERATIONS[kernel](n, *kernel_args)
    read = {s.struct or s.array for s in used if isinstance(s, ArrayElement)}
    unused = tuple(a.name for a in args if a.const and a.name not in read)
    return CFunction(name, returns, tuple(args), summary, tuple(statements), unused, ops, trig,
                     tuple(local_arrays), dict(kinds))


def _parameters(model, options: GenerationOptions):
    """The primary derivation's parameters: "baked", "runtime", or with --params base the
    standard sequence with the base parameters at their kept slots and 0 elsewhere (the same
    torques as any theta with K theta = theta_b)."""
    if options.params != "base":
        return options.params
    if model.n > REGRESSOR_MAX_DOF:
        raise ValueError(f"--params base supports up to {REGRESSOR_MAX_DOF} joints, the model has {model.n}")
    basis = base_parameters(model)
    return basis.star([parameter_field("base", j) for j in range(basis.b)])


def _merged(parts: list) -> Derived:
    """One variant computing what each part's chosen variant computes (its phases in order)."""
    if any(d.columns or d.guards for d in parts):
        raise ValueError("an entry point can merge no column loop or guard")
    values = {k: v for d in parts for k, v in d.values.items()}
    return Derived(values, phases=tuple(phase for d in parts for phase in d.phases))


class Sizes:
    """What the registry's output shapes and summaries (api.Output) and the base regressor's
    recipe read of the primary dynamics' chain: n (bodies) and the parents (its topology), nq
    (the length of q) and nv (of qd, qdd, tau: the size of H), the contact frames, the kinematics' layout, the
    standard and the base parameters (the latter a numerical factorisation, made only when a
    function asks)."""

    def __init__(self, dynamics):
        self.layout, self.model = dynamics.layout, dynamics.model
        self.n, self.nq, self.nv = dynamics.model.n, dynamics.model.nq, dynamics.model.nv
        self.parents = dynamics.model.parents
        # the whole-body frames' names (ChainModel.selected_frames; a planar arm has none)
        self.selected_frames = getattr(dynamics.model, "selected_frames", ())
        self.contacts = dynamics.model.contacts

    @cached_property
    def standard(self):
        return standard_parameters(self.model)

    @cached_property
    def base(self):
        return base_parameters(self.model)


def build_functions(model, options: GenerationOptions = GenerationOptions()) -> list[CFunction]:
    """The tape-derived functions of the API (generator/emission/api.py's registry, each by its recipe in
    derivation/recipes.py) for `model`. With runtime or base parameters every function that
    reads them takes `const <prefix>_params *p` first."""
    model = as_chain(model)
    n = model.n
    build = Build(options.params)
    q, qd, qdd, tau = (input_symbols(s, input_length(s, model)) for s in STATE_INPUTS)
    tape = Tape()
    progress.phase(f"deriving the dynamics of {model.name} ({n} joints)")
    dynamics, *alternatives = derivations(model, tape, _parameters(model, options), q, qd, qdd,
                                          unrolled_max_dof=UNROLLED_MATRIX_MAX_LINKS)
    sizes = Sizes(dynamics)
    counted = _CountedTape(tape, inline_trig=options.trig == "inline")
    ctx = Context(tau=tau, precision=options.precision, forward_dynamics=options.forward_dynamics,
                  unrolled_max_dof=UNROLLED_MATRIX_MAX_LINKS, sizes=sizes,
                  potential_relative_to_zero=build is Build.BASE)
    functions, chosen = [], {}
    apis = [(api, RECIPES[api.name]) for api in functions_for(model, build, Body.TAPE)
            if RECIPES[api.name].offered_by(dynamics)]
    bar = progress.Task("deriving and printing the C functions", len(apis))
    for api, recipe in apis:
        outputs = api.shapes(sizes)
        args = [Argument(name, input_length(name, sizes), True) for name in api.inputs]
        args += [Argument(name, math.prod(shape), False, shape=shape)
                 for name, shape in outputs if name != "return"]
        if api.takes_parameters(build):
            args.insert(0, PARAMS_ARGUMENT)
        if recipe.parts:
            variants = [_merged([chosen[part] for part in recipe.parts])]
        else:
            sources = [dynamics] + [alt for alt in alternatives if recipe.form_free and
                                    (alt.offers is None or api.name in alt.offers)]
            variants = [v for source in sources for v in recipe.derive(source, ctx)]
        candidates = []
        for derived in variants:
            summary = api.summary_for(sizes, build)
            if derived.note:
                summary = f"{summary}, {derived.note}."
            outputs_ = {name for name, _ in outputs}
            phases = [([((array, i), v) for array, values in phase.stores
                        for i, v in enumerate(values) if v is not None],
                       phase.kernel and (phase.kernel, *phase.kernel_args)) for phase in derived.phases]
            arrays = [(array, len(values)) for phase in derived.phases for array, values in phase.stores
                      if array not in outputs_]
            phases.append(([(None if name == "return" else (name, i), v)
                            for name, _ in outputs for i, v in enumerate(derived.values.get(name, ()))], None))
            candidates.append((derived, _function(counted, api.name, api.returns.value, args, summary, phases, sizes.nv,
                                                  guards=derived.guards, local_arrays=arrays,
                                                  columns=derived.columns,
                                                  scheduled=derived.scheduled and latency_scheduled(model, api.name),
                                                  callees={f.name: f for f in functions})))
        if not candidates:
            raise ValueError(f"--forward-dynamics {options.forward_dynamics} is not available for "
                             f"this model; use auto or ldlt")
        derived, function = min(candidates, key=lambda c: c[1].operations * c[0].speed)
        chosen[api.name] = derived
        functions.append(function)
        bar.update(len(functions), f"{api.name}, {function.operations} ops")
    return functions
