"""Optional on-target self-test: <prefix>_selftest.h / <prefix>_selftest.c.

``<prefix>_selftest()`` evaluates the generated functions at a few embedded reference states
and compares every output with reference values that the Pinocchio engine computed at
generation time, within a precision-dependent tolerance; it returns 0 when all checks pass,
else the 1-based number of the first failing check (the check list is printed in the
generated .c file). It is firmware code under the same contract as <prefix>.c: C99, no
libm calls of its own, no static mutable data (the tables are ``static const``), no malloc,
reentrant. It needs the reference engines (the ``test`` extra) only when it is generated.

Reference states (``reference_states``): the paper's initial state (q = qd = 0, tau = 20 N m),
the paper's trajectory at t = 0.25 s (tau = 20 sin(2 pi t) = 20 N m, RK4 at 1 ms by
Pinocchio), and random states from a fixed seed. Every input is first rounded to the
target precision, so the reference is computed for exactly the numbers the C code sees.

Tolerance: each output is checked element-wise as |got - want| <= TOLERANCE[precision] * S,
where S is a natural magnitude of that computation, independent of cancellation (see
``_Reference``): for H the largest possible H_11 = sum m_i r_i^2 + I_i + N_i^2 I_mi (r_i the
reach of com i from the base), for torques that scale times the velocity/acceleration
norms plus the largest possible gravity torque, for qdd ||H^-1||_2 times the torque scale.
Measured errors stay below 3 % of the bound in both precisions (tests/test_firmware.py).

Runtime parameters (--params runtime): the params argument of every call (and of the RK4
step) is ``&params``, a local ``<prefix>_params`` filled by ``<prefix>_default_params`` with
the model's values, so the same references apply; no static data is added. Other extra
arguments can be given as ``extra_arguments`` (argument name -> C expression) with
``extra_definitions`` (C text placed before the test function).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .model import RobotModel
from .options import GenerationOptions

# |got - want| <= TOLERANCE * S (S: the computation's natural scale, see _scales).
TOLERANCE = {"float": 1e-5, "double": 1e-12}
# The RK4 step checked on target: long enough that the increment is far above rounding.
RK4_STEP = 0.01
DEFAULT_RANDOM_STATES = 2
DEFAULT_SEED = 2021
PAPER_AMPLITUDE = 20.0            # N m, the paper's torque amplitude
PAPER_FREQUENCY = 1.0             # Hz, this project's default
PAPER_STATE_TIME = 0.25           # s: tau = 20 sin(2 pi 0.25) = 20 N m there
INPUTS = ("q", "qd", "qdd", "tau")
_SCALE_FLOOR = 1e-12


def _round(x, precision: str) -> np.ndarray:
    dtype = np.float32 if precision == "float" else np.float64
    return np.asarray(x, dtype=np.float64).astype(dtype).astype(np.float64)


@dataclass(frozen=True)
class State:
    label: str
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray

    def inputs(self) -> dict:
        return {"q": self.q, "qd": self.qd, "qdd": self.qdd, "tau": self.tau}


def reference_states(model: RobotModel, precision: str, engine, random_states: int =
                     DEFAULT_RANDOM_STATES, seed: int = DEFAULT_SEED) -> list[State]:
    n = model.n
    states = []
    paper_tau = np.full(n, PAPER_AMPLITUDE * np.sin(2 * np.pi * PAPER_FREQUENCY * PAPER_STATE_TIME))
    rng = np.random.default_rng(seed)
    qdd0 = rng.uniform(-5, 5, n)
    states.append(State("paper initial state q = qd = 0, tau = 20 N m",
                        np.zeros(n), np.zeros(n), _round(qdd0, precision), _round(paper_tau, precision)))
    h = 1e-3
    torque = lambda t, q, qd: np.full(n, PAPER_AMPLITUDE * np.sin(2 * np.pi * PAPER_FREQUENCY * t))
    _, qs, qds = engine.simulate(PAPER_STATE_TIME, h, torque, np.zeros(n), np.zeros(n))
    states.append(State(f"paper trajectory at t = {PAPER_STATE_TIME} s (RK4, 1 ms)",
                        _round(qs[-1], precision), _round(qds[-1], precision),
                        _round(rng.uniform(-5, 5, n), precision), _round(paper_tau, precision)))
    for k in range(random_states):
        states.append(State(f"random state {k + 1} (seed {seed})",
                            _round(rng.uniform(-np.pi, np.pi, n), precision),
                            _round(rng.uniform(-2, 2, n), precision),
                            _round(rng.uniform(-5, 5, n), precision),
                            _round(rng.uniform(-20, 20, n), precision)))
    return states


# -- reference values -------------------------------------------------------------------

class _Reference:
    """Reference outputs and natural scales of each generated function, from Pinocchio."""

    def __init__(self, model: RobotModel, engine):
        self.model, self.engine, self.n = model, engine, model.n
        reach, start = [], 0.0
        for link in model.links:
            reach.append(start + abs(link.com))
            start += link.length
        self.length = start               # the arm's full reach, m
        g = float(np.linalg.norm(model.gravity))
        armature = [float(getattr(l, "armature", 0.0)) for l in model.links]
        self.H_scale = sum(l.mass * r * r + l.inertia + a
                           for l, r, a in zip(model.links, reach, armature))
        self.G_scale = g * sum(l.mass * r for l, r in zip(model.links, reach))

    def friction(self, qd):
        from . import engines
        fn = getattr(engines, "friction_torque", None)
        return np.zeros(self.n) if fn is None else np.asarray(fn(self.model, qd), dtype=float)

    def friction_scale(self, qd):
        return max((float(getattr(l, "viscous_friction", 0.0)) * abs(v)
                    + float(getattr(l, "coulomb_friction", 0.0))
                    for l, v in zip(self.model.links, qd)), default=0.0)

    def velocity_scale(self, qd):
        return self.H_scale * float(np.sum(np.abs(qd))) ** 2

    def torque_scale(self, s: State):
        return (self.H_scale * float(np.sum(np.abs(s.qdd))) + self.velocity_scale(s.qd)
                + self.G_scale + self.friction_scale(s.qd))

    def forward_scale(self, s: State, qdd):
        H = self.engine.mass_matrix(s.q)
        inv_norm = 1.0 / float(np.linalg.eigvalsh(H)[0])
        bias = (float(np.max(np.abs(s.tau))) + self.velocity_scale(s.qd) + self.G_scale
                + self.friction_scale(s.qd) + self.H_scale * float(np.sum(np.abs(qdd))))
        return inv_norm * bias + float(np.max(np.abs(qdd)))

    def kinematics(self, q):
        import pinocchio as pin
        m, d = self.engine.model, self.engine.data
        pin.forwardKinematics(m, d, np.asarray(q, dtype=float))
        joints = np.array([d.oMi[j].translation[:2] for j in range(1, self.n + 1)])
        tip = d.oMi[self.n].act(np.array([float(self.model.links[-1].length), 0.0, 0.0]))[:2]
        return joints, tip

    # Each returns {argument name or "return": (values, scale)}.
    def mass_matrix(self, s):
        return {"H": (self.engine.mass_matrix(s.q), self.H_scale)}

    def coriolis_matrix(self, s):
        import pinocchio as pin
        C = pin.computeCoriolisMatrix(self.engine.model, self.engine.data, s.q, s.qd).copy()
        return {"C": (C, self.H_scale * float(np.sum(np.abs(s.qd))))}

    def coriolis(self, s):
        return {"c": (self.engine.coriolis(s.q, s.qd), self.velocity_scale(s.qd))}

    def gravity(self, s):
        return {"G": (self.engine.gravity(s.q), self.G_scale)}

    def friction_(self, s):
        return {"F": (self.friction(s.qd), self.friction_scale(s.qd))}

    def inverse_dynamics(self, s):
        return {"tau": (self.engine.inverse_dynamics(s.q, s.qd, s.qdd), self.torque_scale(s))}

    def forward_dynamics(self, s):
        qdd = self.engine.forward_dynamics(s.q, s.qd, s.tau)
        return {"qdd": (qdd, self.forward_scale(s, qdd))}

    def kinetic_energy(self, s):
        H = self.engine.mass_matrix(s.q)
        return {"return": (np.array([0.5 * s.qd @ H @ s.qd]), 0.5 * self.velocity_scale(s.qd))}

    def potential_energy(self, s):
        import pinocchio as pin
        V = pin.computePotentialEnergy(self.engine.model, self.engine.data, s.q)
        return {"return": (np.array([V]), self.G_scale)}

    def forward_kinematics(self, s):
        joints, tip = self.kinematics(s.q)
        scale = self.length + float(np.sum(np.abs(s.q)))
        return {"joints": (joints.reshape(-1), self.length),
                "tip_pose": (np.array([tip[0], tip[1], float(np.sum(s.q))]), scale)}

    def tip_jacobian(self, s):
        joints, tip = self.kinematics(s.q)
        J = np.empty((3, self.n))
        J[0] = -(tip[1] - joints[:, 1])
        J[1] = tip[0] - joints[:, 0]
        J[2] = 1.0
        return {"J": (J, self.length)}

    def rk4_step(self, s, h):
        _, qs, qds = self.engine.simulate(h, h, lambda t, q, qd: s.tau, s.q, s.qd)
        qdd = self.engine.forward_dynamics(s.q, s.qd, s.tau)
        fd = self.forward_scale(s, qdd)
        return {"q": (qs[1], float(np.max(np.abs(s.q))) + h * float(np.max(np.abs(s.qd))) + h * h * fd),
                "qd": (qds[1], float(np.max(np.abs(s.qd))) + h * fd)}

    def get(self, name):
        return getattr(self, "friction_" if name == "friction" else name, None)


# -- the checks the template prints ---------------------------------------------------------

@dataclass
class Output:
    name: str                 # argument name, or "return"
    length: int
    buffer: str               # C buffer it is written to
    want: str                 # C name of the [states][length] reference table
    bound: str                # C name of the [states] bound table
    values: list = field(default_factory=list)    # per state: list of literals
    bounds: list = field(default_factory=list)    # per state: literal


@dataclass
class Check:
    number: int               # 1-based position within a state
    function: str             # without prefix
    returns: str
    call_args: list           # C expressions (inputs indexed by the loop variable k)
    outputs: list


@dataclass(frozen=True)
class SelftestFiles:
    files: dict               # file name -> text
    checks_per_state: int
    states: int
    skipped: tuple            # functions with no reference (not checked)

    def write(self, out_dir: str | Path) -> list[Path]:
        from .output import write_files
        return write_files(self.files, out_dir)


def generate_selftest(model: RobotModel, options: GenerationOptions = GenerationOptions(),
                      functions=None, *, random_states: int = DEFAULT_RANDOM_STATES, seed: int = DEFAULT_SEED,
                      extra_arguments: dict | None = None, extra_definitions: str = "",
                      rk4_arguments: list | None = None, engine=None) -> SelftestFiles:
    """Render <prefix>_selftest.h/.c for `model`.

    functions: ``generate(model, options).functions`` (generated here if None).
    """
    from .render import environment, generate, stamp_context

    precision = options.precision
    if functions is None:
        functions = generate(model, options).functions
    runtime = any(getattr(a, "is_params", False) for f in functions for a in f.args)
    if runtime != options.runtime_params:
        raise ValueError(f"params={options.params!r} does not match the functions given")
    if engine is None:
        from .engines import PinocchioArm
        engine = PinocchioArm(model)
    from .c_printer import DynamicsCPrinter
    literal = DynamicsCPrinter(precision).literal
    tol = TOLERANCE[precision]
    extra_arguments = dict(extra_arguments or {})
    for f in functions:
        for a in f.args:
            if getattr(a, "is_params", False):
                extra_arguments.setdefault(a.name, "&params")
    ref = _Reference(model, engine)
    states = reference_states(model, precision, engine, random_states, seed)

    checks, skipped, buffer_sizes = [], [], []
    for f in functions:
        reference = ref.get(f.name)
        inputs_ok = all(a.name in INPUTS or a.name in extra_arguments for a in f.args if a.const)
        if reference is None or not inputs_ok or f.returns not in ("void", "int", "real"):
            skipped.append(f.name)
            continue
        call_args, outputs = [], []
        slot = 0
        for a in f.args:
            if a.name in extra_arguments:
                call_args.append(extra_arguments[a.name])
            elif a.const:
                call_args.append(f"in_{a.name}[k]")
            else:
                outputs.append(Output(a.name, a.length, f"out{slot}", f"want_{f.name}_{a.name}",
                                      f"bound_{f.name}_{a.name}"))
                call_args.append(f"out{slot}")
                slot += 1
        if f.returns == "real":
            outputs.append(Output("return", 1, f"out{slot}", f"want_{f.name}_return",
                                  f"bound_{f.name}_return"))
            slot += 1
        per_state = [reference(s) for s in states]
        for out in outputs:
            for values in per_state:
                v, scale = values[out.name]
                v = np.asarray(v, dtype=float).reshape(-1)
                if v.shape != (out.length,):
                    raise ValueError(f"reference for {f.name}.{out.name} has {v.size} values, "
                                     f"the C argument {out.length}")
                out.values.append([literal(x) for x in v])
                out.bounds.append(literal(tol * max(scale, _SCALE_FLOOR)))
        for i, out in enumerate(outputs):
            if len(buffer_sizes) <= i:
                buffer_sizes.append(0)
            buffer_sizes[i] = max(buffer_sizes[i], out.length)
        checks.append(Check(len(checks) + 1, f.name, f.returns, call_args, outputs))

    rk4 = None
    if rk4_arguments is not False:
        outputs = [Output("q", model.n, "step_q", "want_rk4_step_q", "bound_rk4_step_q"),
                   Output("qd", model.n, "step_qd", "want_rk4_step_qd", "bound_rk4_step_qd")]
        for s in states:
            r = ref.rk4_step(s, RK4_STEP)
            for out in outputs:
                v, scale = r[out.name]
                out.values.append([literal(x) for x in v])
                out.bounds.append(literal(tol * max(scale, _SCALE_FLOOR)))
        args = rk4_arguments or (["&params"] if runtime else []) + [literal(0), literal(RK4_STEP), "step_q", "step_qd",
                                 "constant_torque", "step_tau"]
        rk4 = Check(len(checks) + 1, "rk4_step", "int", args, outputs)

    prefix = model.name
    names = {"header": f"{prefix}_selftest.h", "source": f"{prefix}_selftest.c"}
    env = environment(options)
    context = dict(
        model=model, n=model.n, prefix=prefix, PREFIX=prefix.upper(), **stamp_context(model, options),
        precision=precision, real=precision, checks=checks, rk4=rk4,
        states=states, skipped=skipped, buffer_sizes=buffer_sizes, tolerance=tol,
        tolerance_text=f"{tol:g}", rk4_h=RK4_STEP, header_name=names["header"],
        inputs=[(name, [[literal(x) for x in s.inputs()[name]] for s in states]) for name in INPUTS],
        extra_definitions=extra_definitions, literal=literal, runtime_params=runtime,
        checks_per_state=len(checks) + (1 if rk4 else 0),
    )
    files = {
        names["header"]: env.get_template("selftest.h.j2").render(
            context, filename=names["header"], what="on-target self-test API (optional firmware file)"),
        names["source"]: env.get_template("selftest.c.j2").render(
            context, filename=names["source"], what="on-target self-test with reference data (optional firmware file)"),
    }
    return SelftestFiles(files, context["checks_per_state"], len(states), tuple(skipped))


def main(argv=None) -> int:
    """python -m generator.selftest ...: the same as robot-codegen selftest ..."""
    from .cli import main as cli_main
    return cli_main(["selftest", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
