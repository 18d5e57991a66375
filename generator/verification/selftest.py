"""Optional on-target self-test: <prefix>_selftest.h / <prefix>_selftest.c.

``<prefix>_selftest()`` evaluates the generated functions at a few embedded reference states
and compares every output with reference values that the Pinocchio engine computed at
generation time, within a precision-dependent tolerance; it returns 0 when all checks pass,
else the 1-based number of the first failing check (the check list is printed in the
generated .c file). It is firmware code under the same contract as <prefix>.c: C99, no
libm calls of its own, no static mutable data (the tables are ``static const``), no malloc,
reentrant. It needs the reference engines (the ``test`` extra) only when it is generated.

Reference states (``reference_states``): rest (q = qd = 0; for the planar arm with the
paper's tau = 20 N m), the default simulation's state at t = 0.25 s (the paper's case for the
planar arm, released brakes for a spatial chain; RK4 at the default case's step, 1 ms unless
friction needs less, by Pinocchio), and random states from a fixed seed. A model with contacts
(--contacts) gives each state its mask, the input of contact_dynamics and contact_impulse: all
contacts held at rest, state i > 0 lets contact (i - 1) mod k go (a foot in swing), and any
contact that makes the set ill-posed (cond_2(Lambda) above 1e4: a fixed-base leg held straight
at rest) let go too. Pinocchio's model is
built from the loaded model, so a URDF's snapped right angles (docs/spatial.md) are its geometry too. Every input is first rounded to the target precision, so the reference is
computed for exactly the numbers the C code sees. The references come from the API
registry (generator/emission/api.py) and its engine references (generator/verification/engines/references.py), so
every registered function with a reference is checked, and the RK4 step entry (the one with a
torque callback) against the engine's own step.

Tolerance: each output is checked element-wise as |got - want| <= TOLERANCE[precision] * S,
where S is the larger of the reference's own magnitude and the state's natural magnitude of
the function's kind (generator/verification/magnitudes.py: |H| |qd|^2 for velocity terms, the largest
gravity torque, the chain's reach, |H| |qd| for dtau/dqd, ...), independent of cancellation; for
qdd it is ||H^-1||_2 times the torques that enter it, for dqdd/dqd ||H^-1||_2 times dtau/dqd's
(see ``_Reference``); what is solved with H otherwise carries cond_2(H) too (the forward
dynamics derivatives against their own size), and a contact solve cond_2(H) cond_2(Lambda), Lambda = Jc H^-1 Jc^T of the active contacts (compare's rule). Measured errors stay far
below the bound in both precisions (tests/system/test_firmware.py).

Runtime parameters (--params runtime): the params argument of every call (and of the RK4
step) is ``&params``, a local ``<prefix>_params`` filled by ``<prefix>_default_params`` with
the model's values, so the same references apply; no static data is added. Other extra
arguments can be given as ``extra_arguments`` (argument name -> C expression) with
``extra_definitions`` (C text placed before the test function).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..emission.api import STATE_INPUTS, Body, Build, Returns, functions_for, input_length
from ..emission.c_printer import CText, DynamicsCPrinter
from .engines.references import REFERENCES, Conditioning, layout_of, reference_outputs
from .magnitudes import natural_scales
from ..emission.options import PARAMETER_MODES, GenerationOptions
from .paper_case import PAPER, default_case
from ..model.planar_loader import as_chain
from ..emission.output import write_files
from ..emission.render import configuration_context, environment, generate, stamp_context
from ..model.joint_types import joint_type, neutral_configuration

# |got - want| <= TOLERANCE * S (S: the computation's natural scale, see _scales).
TOLERANCE = {"float": 1e-5, "double": 1e-12}
# The RK4 step checked on target: long enough that the increment is far above rounding.
RK4_STEP = 0.01
DEFAULT_RANDOM_STATES = 2
DEFAULT_SEED = 2021
PAPER_STATE_TIME = 0.25           # s: a quarter period, where the paper's torque peaks
_SCALE_FLOOR = 1e-12
# The contact sets checked are well posed: cond_2(Lambda) at most this (reference_states).
CONTACT_CONDITION_LIMIT = 1e4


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
    active: np.ndarray | None = None      # the contact mask, for a model with contacts

    def inputs(self) -> dict:
        return {"q": self.q, "qd": self.qd, "qdd": self.qdd, "tau": self.tau,
                **({} if self.active is None else {"active": self.active})}


def state_inputs(model) -> tuple[str, ...]:
    """The inputs a state gives: q, qd, qdd, tau, and a model with contacts its mask."""
    return STATE_INPUTS + (("active",) if getattr(model, "contacts", ()) else ())


def _random_configuration(model, rng, precision: str) -> np.ndarray:
    """q uniform in [-pi, pi], each quaternion (a model with them) a random unit one drawn after
    the rest (a normalised Gaussian 4-vector, rounded: within the 1e-6 the C accepts in float)."""
    q = rng.uniform(-np.pi, np.pi, model.nq)
    for at, joint in zip(model.idx_q, model.joints):
        kind = joint_type(joint)
        if kind.nq != kind.nv:
            quaternion = rng.normal(size=4)
            q[at + kind.nq - 4:at + kind.nq] = quaternion / np.linalg.norm(quaternion)
    return _round(q, precision)


def reference_states(model, precision: str, engine, random_states: int =
                     DEFAULT_RANDOM_STATES, seed: int = DEFAULT_SEED) -> list[State]:
    """Rest (q = qd = 0: the zero placement, identity quaternions), the default simulation's
    state at PAPER_STATE_TIME, random states."""
    n = model.nv
    case = default_case(model)
    paper = case is PAPER
    tau0 = case.torque_at(PAPER_STATE_TIME)
    rng = np.random.default_rng(seed)
    rest = np.array(neutral_configuration(model), dtype=float)
    stage_tau = np.full(n, tau0) if paper else rng.uniform(-20, 20, n)
    states = [State(f"paper initial state q = qd = 0, tau = {tau0:g} N m" if paper else "rest q = qd = 0",
                    rest, np.zeros(n), _round(rng.uniform(-5, 5, n), precision),
                    _round(stage_tau, precision))]
    _, qs, qds = engine.simulate(PAPER_STATE_TIME, case.step, case.torque(n), rest, np.zeros(n))
    label = "paper trajectory" if paper else "released brakes"
    states.append(State(f"{label} at t = {PAPER_STATE_TIME} s (RK4, {case.step * 1e3:g} ms)",
                        _round(qs[-1], precision), _round(qds[-1], precision),
                        _round(rng.uniform(-5, 5, n), precision), _round(stage_tau, precision)))
    for k in range(random_states):
        states.append(State(f"random state {k + 1} (seed {seed})",
                            _random_configuration(model, rng, precision),
                            _round(rng.uniform(-2, 2, n), precision),
                            _round(rng.uniform(-5, 5, n), precision),
                            _round(rng.uniform(-20, 20, n), precision)))
    contacts = len(getattr(model, "contacts", ()))
    if contacts:     # every contact held at rest; state i > 0 lets contact (i - 1) mod k go (a foot in swing)
        states = [replace(s, active=_well_posed(engine, s.q, np.array(
            [float(i == 0 or c != (i - 1) % contacts) for c in range(contacts)]))) for i, s in enumerate(states)]
    return states


def _well_posed(engine, q, active) -> np.ndarray:
    """`active` less the contacts that make it ill-posed at q: while cond_2(Lambda) of the active
    set exceeds CONTACT_CONDITION_LIMIT (a leg held straight: Lambda singular), the contact whose
    release lowers it most is let go."""
    active = active.copy()
    while engine.contact_conditioning(q, active) > CONTACT_CONDITION_LIMIT:
        released = []
        for c in np.flatnonzero(active):
            trial = active.copy()
            trial[c] = 0.0
            released.append((engine.contact_conditioning(q, trial), c))
        active[min(released)[1]] = 0.0
    return active


# -- reference values -------------------------------------------------------------------

class _Reference:
    """Reference outputs of each registry function from the engine (its reference adapter),
    with the natural scale of each: the largest of the reference's own magnitude and the
    state's magnitude of the function's kind (generator/verification/magnitudes.py); for forward dynamics
    and its derivatives ||H^-1||_2 times the torques (their derivatives) that enter it, so that
    conditioning does not fail the test."""

    def __init__(self, model, engine, build: Build = Build.BAKED):
        self.model, self.engine, self.n, self.build = model, engine, model.n, build
        self.layout = layout_of(model)

    def scales(self, s: State) -> dict:
        H = self.engine.mass_matrix(s.q)
        out = natural_scales(self.model, H, s.qd, s.qdd, s.tau, s.q)
        qdd = self.engine.forward_dynamics(s.q, s.qd, s.tau)
        bias = (float(np.max(np.abs(s.tau))) + out["velocity"] + out["gravity"] + out["friction"]
                + float(np.abs(H).sum(axis=1).max()) * float(np.max(np.abs(qdd))))
        smallest = float(np.linalg.eigvalsh(H)[0])      # 1 / ||H^-1||_2
        out["forward"] = bias / smallest + float(np.max(np.abs(qdd)))
        # dqdd/dqd = -H^-1 dtau/dqd: ||H^-1||_2 times dtau/dqd's scale
        out["forward_velocity_derivative"] = out["coriolis_matrix"] / smallest
        return out

    def outputs(self, api, s: State) -> dict:
        """{output name: (values, scale)} for one registry function at state s."""
        reference = REFERENCES[api.name]
        values = reference_outputs(api, self.engine, self.layout, *(s.inputs()[k] for k in api.inputs),
                                   build=self.build)
        natural = self.scales(s)
        # what comes through H^-1 carries rounding amplified by its conditioning, a contact
        # solve's by that of Lambda = Jc H^-1 Jc^T too
        grow = (float(np.linalg.cond(self.engine.mass_matrix(s.q)))
                if reference.conditioning in (Conditioning.GROWS, Conditioning.CONSTRAINED) else 1.0)
        if reference.conditioning is Conditioning.CONSTRAINED:
            grow *= self.engine.contact_conditioning(s.q, s.active)
        return {name: (np.asarray(v, dtype=float),
                       max(natural[reference.magnitude_of(name)],
                           grow * float(np.max(np.abs(v))) if np.size(v) else 0.0))
                for name, v in values.items()}

    def rk4_step(self, s, h):
        _, qs, qds = self.engine.simulate(h, h, lambda t, q, qd: s.tau, s.q, s.qd)
        fd = self.scales(s)["forward"]
        return {"q": (qs[1], float(np.max(np.abs(s.q))) + h * float(np.max(np.abs(s.qd))) + h * h * fd),
                "qd": (qds[1], float(np.max(np.abs(s.qd))) + h * fd)}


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
        return write_files(self.files, out_dir)


def generate_selftest(model, options: GenerationOptions = GenerationOptions(),
                      functions=None, *, random_states: int = DEFAULT_RANDOM_STATES, seed: int = DEFAULT_SEED,
                      extra_arguments: dict | None = None, extra_definitions: str = "",
                      rk4_arguments: list | None = None, engine=None) -> SelftestFiles:
    """Render <prefix>_selftest.h/.c for `model`.

    functions: ``generate(model, options).functions`` (generated here if None).
    """

    model = as_chain(model)
    precision = options.precision
    if functions is None:
        functions = generate(model, options).functions
    runtime = any(getattr(a, "is_params", False) for f in functions for a in f.args)
    if runtime != options.runtime_params:
        raise ValueError(f"params={options.params!r} does not match the functions given")
    if engine is None:
        from .engines import PinocchioArm
        engine = PinocchioArm(model)
    literal = DynamicsCPrinter(precision).literal
    tol = TOLERANCE[precision]
    extra_arguments = dict(extra_arguments or {})
    for f in functions:
        for a in f.args:
            if getattr(a, "is_params", False):
                extra_arguments.setdefault(a.name, "&params")
    build = Build(options.params)
    ref = _Reference(model, engine, build)
    states = reference_states(model, precision, engine, random_states, seed)

    generated = {f.name: f for f in functions}
    checks, buffer_sizes, rk4 = [], [], None
    given = state_inputs(model)
    skipped = [f.name for f in functions if f.name not in REFERENCES
               or not all(a.name in given or a.name in extra_arguments for a in f.args if a.const)]
    for api in functions_for(model, build):
        if api.body is Body.TEMPLATE:
            if api.torque_callback and rk4_arguments is not False:
                rk4 = _step_check(api, model, ref, states, literal, tol, len(checks) + 1,
                                  rk4_arguments or _step_arguments(api, build, literal))
            continue
        f = generated.get(api.name)
        if f is None or f.name in skipped:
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
        if api.returns is Returns.REAL:
            outputs.append(Output("return", 1, f"out{slot}", f"want_{f.name}_return",
                                  f"bound_{f.name}_return"))
            slot += 1
        per_state = [ref.outputs(api, s) for s in states]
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

    prefix = model.name
    names = {"header": f"{prefix}_selftest.h", "source": f"{prefix}_selftest.c"}
    env = environment(options)
    context = dict(
        model=model, **configuration_context(model), prefix=prefix, PREFIX=prefix.upper(),
        **stamp_context(model, options),
        precision=precision, real=precision, checks=checks, rk4=rk4,
        states=states, skipped=skipped, buffer_sizes=buffer_sizes, tolerance=tol,
        tolerance_text=f"{tol:g}", rk4_h=RK4_STEP, header_name=names["header"],
        inputs=[(name, input_length(name, model), [[literal(x) for x in s.inputs()[name]] for s in states])
                for name in given],
        extra_definitions=CText(extra_definitions), literal=literal, runtime_params=runtime,
        checks_per_state=len(checks) + (1 if rk4 else 0),
    )
    files = {
        names["header"]: env.get_template("selftest.h.j2").render(
            context, filename=names["header"], what="on-target self-test API (optional firmware file)"),
        names["source"]: env.get_template("selftest.c.j2").render(
            context, filename=names["source"], what="on-target self-test with reference data (optional firmware file)"),
    }
    return SelftestFiles(files, context["checks_per_state"], len(states), tuple(skipped))


# The step check's scalars: from t = 0, one step of RK4_STEP; the template's callback holds
# step_tau, the state's torque, over it.
STEP_SCALARS = {"t": 0, "h": RK4_STEP}


def _step_arguments(api, build: Build, literal) -> list:
    """The C arguments of the step check's call of `api` (an entry with a torque callback)."""
    return ((["&params"] if api.takes_parameters(build) else []) + [literal(STEP_SCALARS[x]) for x in api.scalars]
            + [f"step_{name}" for name in api.updates] + ["constant_torque", "step_tau"])


def _step_check(api, model, ref, states, literal, tol, number: int, args) -> Check:
    """The check of the RK4 step `api`: each state advanced in place, against the engine's step."""
    outputs = [Output(name, input_length(name, model), f"step_{name}", f"want_{api.name}_{name}",
                      f"bound_{api.name}_{name}") for name in api.updates]
    for s in states:
        r = ref.rk4_step(s, RK4_STEP)
        for out in outputs:
            v, scale = r[out.name]
            out.values.append([literal(x) for x in v])
            out.bounds.append(literal(tol * max(scale, _SCALE_FLOOR)))
    return Check(number, api.name, api.returns.value, args, outputs)
