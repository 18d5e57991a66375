"""From derivation to C function bodies: the API's functions as printed statement lists.

This is the code-generation layer's middle: it asks the derivation for each output on one
shared tape, keeps the assignments each function needs, names its temporaries t0, t1, ...
and prints them. Rendering into files is the templates' job (render.py).
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .c_printer import DynamicsCPrinter, count_operations
from .derivation.arm import PlanarArm
from .derivation.articulated_body import articulated_body_forward_dynamics
from .derivation.coriolis import coriolis_matrix, coriolis_vectors
from .derivation.energy import gravity, kinetic_energy, potential_energy
from .derivation.friction import friction as joint_friction
from .derivation.kinematics import joint_positions, tip_jacobian
from .derivation.ldlt import ldlt_solve
from .derivation.mass_matrix import mass_matrix, mass_matrix_diagonal
from .derivation.newton_euler import newton_euler
from .derivation.parameters import numeric_parameters, runtime_parameters
from .expression_graph import Tape
from .model import RobotModel


@dataclass(frozen=True)
class Argument:
    name: str
    length: int        # array length (0 for the params pointer)
    const: bool
    is_params: bool = False   # `const <prefix>_params *p` in runtime-parameter mode


PARAMS_ARGUMENT = Argument("p", 0, True, is_params=True)
PARAMETER_MODES = ("baked", "runtime")
# sin/cos of the joint angles: "inline" (templates/trig.j2: one shared range reduction per
# angle, no branch on the angle, and in double all of a function's angles as one vectorisable
# block; bench/run_bench.py measures it) or the C library's.
TRIG_MODES = ("inline", "libm")


@dataclass(frozen=True)
class Statement:
    kind: str          # "temp": const real target = value; "store": target = value;
                       # "return": return value; "sincos": target "s,c" = sin, cos of value;
                       # "guard": return not-positive-definite unless target > value
    target: str
    value: str


@dataclass(frozen=True)
class CFunction:
    name: str          # without the model prefix
    returns: str       # "void", "int" (a status) or "real" (a scalar result)
    args: tuple[Argument, ...]
    summary: str
    statements: tuple[Statement, ...]
    unused: tuple[str, ...]    # arguments the body never reads, cast to (void)
    operations: int
    trig_calls: int
    local_arrays: tuple[tuple[str, int], ...] = ()   # (name, length), filled by the statements
    kernel: str | None = None  # a loop from templates/kernels.j2 that finishes the outputs


# Up to this size H and C are unrolled straight-line code. Beyond it their O(n^2) entries
# come from a loop over O(n) per-link vectors: the same recurrences and arithmetic, but
# gcc -O2 needs seconds instead of minutes (n = 100 unrolled: 350 s and 3 GB) for them.
UNROLLED_MATRIX_MAX_LINKS = 20
KERNEL_OPERATIONS = {
    "mass_matrix": lambda n: 2 * n * (n - 1),           # H_ij = H_{i+1,j} + r_i . h_j
    "coriolis_matrix": lambda n: 9 * n * (n - 1) // 2,  # + r_i . hdot_j above, + w_j (r_j x h_i) below
}


# A pivot below this fraction of its bound (max_q H_ii) is reported as "not positive
# definite": H is then singular to working precision and qdd would be noise.
PIVOT_TOLERANCE = {"double": sp.Rational(1, 2**40), "float": sp.Rational(1, 2**20)}

# Return codes of <prefix>_forward_dynamics and <prefix>_rk4_step; part of the C API.
STATUS_OK = 0
STATUS_NOT_FINITE = 1
STATUS_NOT_POSITIVE_DEFINITE = 2


def input_symbols(name: str, n: int):
    return tuple(sp.Symbol(f"{name}[{i}]", real=True) for i in range(n))


def _trig_calls(expr) -> int:
    return sum(1 for f in expr.atoms(sp.Function) if isinstance(f, (sp.sin, sp.cos)))


def _sin_cos_pairs(program):
    """{target: (index of the first, sin name, cos name)} for every sin(x) / cos(x) in the
    program; a lone one gets a scratch partner, so each angle costs one reduction."""
    by_arg: dict = {}
    for k, a in enumerate(program):
        if isinstance(a.value, (sp.sin, sp.cos)):
            entry = by_arg.setdefault(a.value.args[0], {"first": k})
            entry["sin" if isinstance(a.value, sp.sin) else "cos"] = a.target
    pairs = {}
    for entry in by_arg.values():
        s, c = entry.get("sin"), entry.get("cos")
        names = ((s.name if s else f"{c.name}_sin"), (c.name if c else f"{s.name}_cos"))
        for target in (s, c):
            if target is not None:
                pairs[target] = (entry["first"], *names)
    return pairs


class _PrintedTape:
    """Each assignment printed and counted once, however many functions need it
    (temporaries keep their tape names, so the text is the same in every function)."""

    def __init__(self, tape: Tape, precision: str, inline_trig: bool):
        self.tape, self.printer = tape, DynamicsCPrinter(precision)
        self.inline_trig = inline_trig
        self._cache: dict = {}

    def doprint(self, expr) -> str:
        return self.printer.print_expression(sp.sympify(expr))

    def assignment(self, a):
        entry = self._cache.get(a.target)
        if entry is None:
            entry = self._cache[a.target] = (self.doprint(a.value), count_operations(a.value),
                                             _trig_calls(a.value), a.value.free_symbols)
        return entry


def _function(printed: _PrintedTape, name: str, returns: str, args, summary,
              outputs, guards=(), local_arrays=(), kernel=None) -> CFunction:
    """Print the program computing `outputs` [(C lvalue or None to return it, expr)]; `guards` are
    (pivot, threshold) pairs, each checked as soon as its pivot is computed."""
    program = printed.tape.program_for([e for _, e in outputs] + [t for _, t in guards])
    # a guard goes right after the later of its pivot and threshold (both are needed,
    # and everything that divides by the pivot comes after both)
    position = {a.target: k for k, a in enumerate(program)}
    guards_after: dict[int, list] = {}
    for pivot, threshold in guards:
        at = max(position.get(pivot, -1), position.get(threshold, -1))
        guards_after.setdefault(at, []).append(
            Statement("guard", printed.doprint(pivot), printed.doprint(threshold)))
    statements, ops, trig, used = list(guards_after.get(-1, [])), 0, 0, set()
    trig_pairs = _sin_cos_pairs(program) if printed.inline_trig else {}
    for k, a in enumerate(program):
        text, a_ops, a_trig, a_symbols = printed.assignment(a)
        pair = trig_pairs.get(a.target)
        if pair is None:
            statements.append(Statement("temp", a.target.name, text))
        elif pair[0] == k:      # the first of sin(x), cos(x): one <prefix>_sincos for both
            statements.append(Statement("sincos", f"{pair[1]},{pair[2]}",
                                        printed.doprint(a.value.args[0])))
        ops += a_ops
        trig += a_trig
        used |= a_symbols
        statements.extend(guards_after.get(k, []))
    for target, expr in outputs:
        expr = sp.sympify(expr)
        kind = "return" if target is None else "store"
        statements.append(Statement(kind, target or "", printed.doprint(expr)))
        ops += count_operations(expr)
        used |= expr.free_symbols
    read = {s.name.split("[")[0].split("->")[0] for s in used}
    unused = tuple(a.name for a in args if a.const and a.name not in read)
    if kernel is not None:
        ops += KERNEL_OPERATIONS[kernel](local_arrays[0][1])   # its vectors are n long
    return CFunction(name, returns, tuple(args), summary, tuple(statements), unused, ops, trig,
                     tuple(local_arrays), kernel)


def mass_matrix_vectors(arm: PlanarArm):
    """The per-link vectors templates/kernels.j2's mass_matrix loop combines into H."""
    h = arm.h()
    return [("r_x", [r[0] for r in arm.r]), ("r_y", [r[1] for r in arm.r]),
            ("h_x", [v[0] for v in h[:-1]]), ("h_y", [v[1] for v in h[:-1]]),
            ("Iz", arm.composite_inertias()), ("Hd", mass_matrix_diagonal(arm))]


def coriolis_matrix_vectors(arm: PlanarArm, qd):
    """The per-link vectors templates/kernels.j2's coriolis_matrix loop combines into C."""
    h = arm.h()
    w, hdot, A = coriolis_vectors(arm, qd)
    return [("r_x", [r[0] for r in arm.r]), ("r_y", [r[1] for r in arm.r]),
            ("h_x", [v[0] for v in h[:-1]]), ("h_y", [v[1] for v in h[:-1]]),
            ("hd_x", [v[0] for v in hdot[:-1]]), ("hd_y", [v[1] for v in hdot[:-1]]),
            ("w", w), ("A", A)]


# How <prefix>_forward_dynamics solves for qdd: "auto" emits whichever takes fewer operations.
# Building the O(n^3) LDL^T program is itself slow at large n, where the O(n) algorithm always
# wins (measured: ABA has fewer operations from n = 7 on), so auto stops trying it above this.
FORWARD_DYNAMICS_METHODS = ("auto", "ldlt", "aba")
AUTO_LDLT_MAX_LINKS = 12
_FD_SUMMARY = {
    "ldlt": "by an unrolled LDL^T solve of H",
    "aba": "by the unrolled articulated-body algorithm, O(n)",
}


def build_functions(model: RobotModel, precision: str = "double", forward_dynamics: str = "auto",
                    params: str = "baked", progress=None, trig: str = "inline") -> list[CFunction]:
    """The API's functions. params="baked" folds the model's numbers into the code;
    "runtime" reads them from `const <prefix>_params *p`, the first argument of each.
    progress(message), if given, hears of each function as it is finished."""
    if forward_dynamics not in FORWARD_DYNAMICS_METHODS:
        raise ValueError(f"forward_dynamics must be one of {FORWARD_DYNAMICS_METHODS}, "
                         f"got {forward_dynamics!r}")
    if params not in PARAMETER_MODES:
        raise ValueError(f"params must be one of {PARAMETER_MODES}, got {params!r}")
    if trig not in TRIG_MODES:
        raise ValueError(f"trig must be one of {TRIG_MODES}, got {trig!r}")
    n = model.n
    q, qd, qdd, tau = (input_symbols(s, n) for s in ("q", "qd", "qdd", "tau"))
    tape = Tape()
    runtime = params == "runtime"
    parameters = runtime_parameters(n) if runtime else numeric_parameters(model)
    # Quantities invariant under a base rotation come cheaper in link 1's frame (measured at
    # n = 7: H 171 -> 143 ops, C 338 -> 284, C qd 184 -> 163, tau 261 -> 242, one sin/cos
    # pair fewer); G, V and the kinematics are cheaper, or only meaningful, in the base frame.
    arm = PlanarArm(tape, parameters, q)
    body = PlanarArm(tape, parameters, q, frame="link1")
    points, jac = joint_positions(arm), tip_jacobian(arm)
    zeros = [0] * n

    printed = _PrintedTape(tape, precision, inline_trig=trig == "inline")

    def fn(name, returns, args, *rest, **kw):
        args = [PARAMS_ARGUMENT, *args] if runtime else args
        function = _function(printed, name, returns, args, *rest, **kw)
        if progress is not None:
            progress(f"{n} links: {name} derived and printed, {function.operations} ops")
        return function

    def matrix_function(name, args, summary, out, unrolled, vectors):
        """An O(n^2) output: unrolled, or its per-link vectors plus the kernel's loop."""
        if n <= UNROLLED_MATRIX_MAX_LINKS:
            return fn(name, "void", args, summary, square(out, unrolled()))
        arrays = vectors()
        stores = [(f"{array}[{i}]", v) for array, values in arrays for i, v in enumerate(values)]
        return fn(name, "void", args, summary, stores,
                  local_arrays=[(array, n) for array, _ in arrays], kernel=name)

    vec = lambda name, const=True: Argument(name, n, const)
    mat = lambda name: Argument(name, n * n, False)
    square = lambda out, M: [(f"{out}[{i * n + j}]", M[i][j]) for i in range(n) for j in range(n)]
    column = lambda out, v: [(f"{out}[{i}]", v[i]) for i in range(n)]

    friction = joint_friction(arm, qd)
    rigid_body_tau = newton_euler(body, qd, qdd)
    functions = [
        matrix_function("mass_matrix", [vec("q"), mat("H")],
                        "Joint-space mass matrix H(q), symmetric positive definite, kg m^2 "
                        "(reflected rotor inertias included).", "H", lambda: mass_matrix(body),
                        lambda: mass_matrix_vectors(body)),
        matrix_function("coriolis_matrix", [vec("q"), vec("qd"), mat("C")],
                        "Christoffel-symbol Coriolis/centrifugal matrix C(q, qd): dH/dt - 2C is "
                        "skew-symmetric.", "C", lambda: coriolis_matrix(body, qd),
                        lambda: coriolis_matrix_vectors(body, qd)),
        fn("coriolis", "void", [vec("q"), vec("qd"), vec("c", False)],
           "Coriolis/centrifugal torques c = C(q, qd) qd, N m.",
           column("c", newton_euler(body, qd, zeros, gravity=False))),
        fn("gravity", "void", [vec("q"), vec("G", False)],
           "Gravity torques G(q) = dV/dq, N m.", column("G", gravity(arm))),
        fn("friction", "void", [vec("qd"), vec("F", False)],
           "Joint friction torques F(qd) = b qd + fc sign(qd) (tanh(qd/eps) where smoothed), N m.",
           column("F", friction)),
        fn("inverse_dynamics", "void", [vec("q"), vec("qd"), vec("qdd"), vec("tau", False)],
           "Joint torques tau = H(q) qdd + C(q, qd) qd + G(q) + F(qd), N m.",
           column("tau", [tape.define(rigid_body_tau[i] + friction[i]) for i in range(n)])),
        fn("kinetic_energy", "real", [vec("q"), vec("qd")],
           "Kinetic energy of links and rotors, J.", [(None, kinetic_energy(body, qd))]),
        fn("potential_energy", "real", [vec("q")],
           "Gravitational potential energy, J, zero with every centre of mass at the base.",
           [(None, potential_energy(arm))]),
        fn("forward_kinematics", "void", [vec("q"), Argument("joints", 2 * n, False),
                                         Argument("tip_pose", 3, False)],
           "Joint positions joints[2i], joints[2i+1] = (x, y) of joint i+1 (joint 1 is at the "
           "base origin), m; tip_pose = (x, y, angle of the last link), m and rad.",
           [(f"joints[{2 * i + k}]", o[k]) for i, o in enumerate(points[:n]) for k in (0, 1)]
           + [("tip_pose[0]", points[n][0]), ("tip_pose[1]", points[n][1]),
              ("tip_pose[2]", tape.define(sp.Add(*q)))]),
        fn("tip_jacobian", "void", [vec("q"), Argument("J", 3 * n, False)],
           "Tip Jacobian, 3 x n row-major, rows d(x, y, angle)/dq: tip velocity = J qd.",
           [(f"J[{row * n + i}]", jac[row][i]) for row in range(3) for i in range(n)]),
    ]
    bias = newton_euler(body, qd, zeros)
    drive = [tape.define(tau[i] - friction[i]) for i in range(n)]   # torque left after friction
    # parameter-only, so defined ahead of the pivots they are checked against
    thresholds = [tape.define(PIVOT_TOLERANCE[precision] * b) for b in arm.diagonal_bounds()]
    solvers = {
        "ldlt": lambda: ldlt_solve(tape, mass_matrix(body), [drive[i] - bias[i] for i in range(n)]),
        "aba": lambda: articulated_body_forward_dynamics(arm, qd, drive),
    }
    candidates = []
    if forward_dynamics != "auto":
        methods = [forward_dynamics]
    else:
        methods = ["ldlt", "aba"] if n <= AUTO_LDLT_MAX_LINKS else ["aba"]
    for method in methods:
        solution, pivots = solvers[method]()     # pivots[i] belongs to joint i for both
        for pivot, threshold in zip(pivots, thresholds):
            if pivot.is_Number and not pivot > threshold:
                raise ValueError(f"model {model.name!r} has a singular mass matrix for every q: "
                                 "give the last link a positive inertia or a non-zero com")
        candidates.append(fn(
            "forward_dynamics", "int", [vec("q"), vec("qd"), vec("tau"), vec("qdd", False)],
            "Joint accelerations qdd = H(q)^-1 (tau - C(q, qd) qd - G(q) - F(qd)), rad/s^2, "
            f"{_FD_SUMMARY[method]}.", column("qdd", solution),
            guards=[(p, t) for p, t in zip(pivots, thresholds) if not p.is_Number]))
    functions.append(min(candidates, key=lambda f: f.operations))
    return functions
