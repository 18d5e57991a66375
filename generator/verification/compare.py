"""Compare the generated C with the reference engines (``robot-codegen compare``, ``make compare``).

For N seeded random states (q, qd, qdd, tau) the generated C (loaded through ctypes) and
each reference engine (Pinocchio, MuJoCo) evaluate

    H(q), C(q, qd) qd (the Newton-Euler ``coriolis`` and the Christoffel matrix times qd),
    G(q), inverse dynamics tau(q, qd, qdd), forward dynamics qdd(q, qd, tau),

and the paper's case is run three ways: the generated harness binary (``<name>_sim``), Pinocchio's
ABA driving a classical RK4 of the same scheme, and MuJoCo's own RK4 integrator (torque set at
every stage). The result is a table quantity x engine -> max absolute and max relative error,
printed, written as JSON, and a pass/fail verdict against tolerances.

Error definitions (stated in the table header too)
--------------------------------------------------
Absolute error of one state: max_i |x_i - ref_i| (max over vector or matrix entries).
Relative error of one state:

    max_i |x_i - ref_i| / max(max_i |ref_i|, s)

where s is the quantity's natural scale at that state -- the size of the terms it is a sum of,
so that an entry or a whole vector that happens to be near zero (G of a link pointing along
gravity, C qd of a one-link arm, which is identically 0) is judged against the magnitude its
rounding errors are made of rather than against itself:

    H:      s = 0 (H is positive definite, never near zero)
    C qd:   s = |H|inf |qd|inf^2
    G:      s = |g_xy| sum_j m_j (sum_{i on j's path} a_i + |com_j|)   (bounds |G_1| over all q)
    ID:     s = |H|inf |qdd|inf + s_Cqd + s_G
    FD:     s = (|tau|inf + s_Cqd + s_G) / |H|inf
    dtau/dqd:  s = |H|inf |qd|inf   (ID's terms that depend on qd: C qd), dqdd/dqd: s = |qd|inf
    dtau/dq, dqdd/dq, H^-1, dFD's qdd:  s = 0   (see magnitudes.py)

with |.|inf the infinity (max row sum) norm and H the reference engine's own H. For FD the
scale never exceeds |qdd| unless tau - C qd - G nearly cancels (|b| <= |H| |qdd| for b = H qdd),
so it does not hide the conditioning of H: that is what the cond(H)-scaled tolerance is for.
The reported numbers are maxima over all states.

Tolerances
----------
Per-state quantities: ``rtol`` (default 1e-12 in double, 1e-5 in float). Forward dynamics
solves with H, so its rounding error grows with cond(H) for ANY correct solver (the engines
too); its tolerance at a state is max(rtol, fd_cond_factor * eps * cond_2(H(q))) with eps the
precision's machine epsilon and fd_cond_factor = 10 by default. Measured with 300 states per
model, n = 1, 2, 3, 5, 7, 10, 15, 20, uniform and random arms: the C's forward dynamics differs
from Pinocchio by at most 0.13 eps cond(H) and from MuJoCo by at most 0.5 eps cond(H) (MuJoCo
passes 1e-12 up to n = 10 and reaches 5e-12 at n = 20, cond(H) ~ 4e5), so the factor 10 leaves
a margin of ~20 over the worst engine while still failing a solver that loses precision
faster than the conditioning explains. The contact functions (contact_dynamics, contact_impulse)
solve with H and then with the active contacts' Lambda = Jc H^-1 Jc^T (Pinocchio's Delassus
matrix), so cond_2(H) cond_2(Lambda) takes cond_2(H)'s place. Measured on a fixed-base Solo12
with its four feet, 8 seeds x 64 states, each state with its own mask (cond(Lambda) up to 4e11
near a straight knee): the C differs from Pinocchio by at most 0.28 eps cond(H) cond(Lambda)
(contact_dynamics; 0.14 contact_impulse), so the factor 10 leaves a margin of 35.

Trajectory: max over all samples and joints of |q_C(t) - q_ref(t)| <= ``traj_tol`` and
|qd_C(t) - qd_ref(t)| <= ``traj_qd_tol``. The torque is a function of time evaluated at
every RK4 stage time t, t+h/2, t+h/2, t+h (holding it over a step changes q(1 s) by ~1e-2
rad, far above the tolerance, so the scheme is part of what is compared). The case is
default_case(model) unless amplitude, frequency, duration or step are given: the paper's
(20 N m, 1 Hz, 1 s, h = 1 ms) for a planar arm, released brakes (no torque) for a chain.

How far a trajectory may drift depends on the arm: rounding errors grow with the motion's
sensitivity, which a light arm spun by the paper's 20 N m has far more of than the paper's
arm (a 3-link arm of 2, 1.5, 1 kg drifts 2e-3 rad in float, the paper's 5e-6). So the
default tolerances are derived from the arm's measured sensitivity:

    traj_tol    = max(floor_q,  N * D_q),    traj_qd_tol = max(floor_qd, N * D_qd)

where N is the number of RK4 steps and D_q, D_qd the largest deviation of the reference
engine's trajectory when its initial state is perturbed by eps of the precision (q0 = eps u,
qd0 = eps v, u and v fixed random vectors in [-1, 1]^n): each step's rounding is a
perturbation of that size, and none grows faster than one made at t = 0, so N of them
stay within N * D. The floors are 1e-10 rad and 1e-9 rad/s in double, 1e-4 rad and 1e-3
rad/s in float. Measured on n = 1, 2, 3, 5, 7, 10, 15 uniform arms, random arms and the
light arm above, the float error stays at most 87 D (the light arm; 35 D for the paper's),
so N = 1000 steps leaves a margin above 10, while a wrong scheme or model (1e-2 rad) still
fails. In double the floors decide for every arm measured.
"""
from __future__ import annotations

import json
import math
import tempfile
import textwrap
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import progress
from ..emission.api import FUNCTIONS, Build, Returns
from ..derivation.base_parameters import base_parameters
from ..runtime.build import compile_harness, run_case
from ..model.standard_parameters import standard_values
from .numerics import relative_error
from .paper_case import PAPER, RELEASED_BRAKES, PaperCase, default_case, read_trajectory_csv
from ..runtime.compiled import CompiledArm
from .engines.references import REFERENCES, Conditioning, Regressed, layout_of, reference_outputs
from ..runtime.library import load_library
from .magnitudes import friction_scale, gravity_scale, natural_scales, reach_scale  # noqa: F401 (API)
from ..emission.options import GenerationOptions
from ..model.joint_types import joint_type, neutral_configuration
from ..model.loaders import is_mjcf
from ..model.planar_loader import as_chain
from ..emission.render import generate

ENGINE_NAMES = ("pinocchio", "mujoco")

# Every registry function evaluated on a random state, plus C(q, qd) qd from the matrix:
# (key, label) in table order.
# A regressor is compared through its product with the model's (standard or base) parameters,
# against the engines' inverse dynamics (MuJoCo has no regressor; tests check Y itself against
# Pinocchio's).
COMPARED = tuple((f, REFERENCES[f.name]) for f in FUNCTIONS if f.name in REFERENCES)
QUANTITIES = tuple((r.symbol, f"[{f.outputs[0].name}]*{r.regressed.value}" if r.regressed else f.name)
                   for f, r in COMPARED) \
    + (("Cmat_qd", "[C]*qd"),)

# float defaults measured on n = 7, 10, 20: worst ~1.5e-6 relative
DEFAULT_RTOL = {"double": 1e-12, "float": 1e-5}
# floors of the trajectory tolerances, which trajectory_tolerances() raises for sensitive arms
DEFAULT_TRAJ_TOL = {"double": 1e-10, "float": 1e-4}
DEFAULT_TRAJ_QD_TOL = {"double": 1e-9, "float": 1e-3}
SENSITIVITY_SEED = 1
DEFAULT_FD_COND_FACTOR = 10.0
EPS = {"double": float(np.finfo(np.float64).eps), "float": float(np.finfo(np.float32).eps)}

ERROR_DEFINITION = (
    "abs = max_i |x_i - ref_i|; rel = max_i |x_i - ref_i| / max(max_i |ref_i|, s), s the natural "
    "scale: H 0; C |H|inf |qd|inf; C*qd and T |H|inf |qd|inf^2; G and V |g| sum_j m_j r_j (r_j: reach "
    "of CoM j); F sum b|qd| + fc; ID |H|inf |qdd|inf + s_C + s_G + s_F; FD (|tau|inf + s_C + s_G + s_F)/|H|inf; "
    "FK and J the chain's reach; dtau/dqd |H|inf |qd|inf, dqdd/dqd |qd|inf, dtau/dq, dqdd/dq, dFD's qdd and "
    "H^-1 0 (each against its largest entry; dFD with FD's tolerance); max over states"
)


# --------------------------------------------------------------------------------------------
# states and error metric
# --------------------------------------------------------------------------------------------

def random_states(n, count: int, seed: int):
    """``count`` states (q, qd, qdd, tau) as arrays of shape (count, n), reproducible from seed.

    q ~ U(-pi, pi) rad, qd ~ U(-3, 3) rad/s, qdd ~ U(-10, 10) rad/s^2, tau ~ U(-50, 50) N m.
    `n` may be a model with quaternions in q (nq > nv): q is then (count, nq), each quaternion
    a uniformly random unit one (a normalised Gaussian 4-vector) and a free joint's position
    U(-1, 1) m, drawn after the rest; qd, qdd and tau are (count, nv).
    """
    model = None if isinstance(n, int) else n
    nq, nv = (n, n) if model is None else (model.nq, model.nv)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, (count, nq))
    qd = rng.uniform(-3.0, 3.0, (count, nv))
    qdd = rng.uniform(-10.0, 10.0, (count, nv))
    tau = rng.uniform(-50.0, 50.0, (count, nv))
    if model is not None and nq != nv:
        for at, joint in zip(model.idx_q, model.joints):
            kind = joint_type(joint)
            if kind.nq != kind.nv:
                quaternion = rng.normal(size=(count, 4))
                q[:, at + kind.nq - 4:at + kind.nq] = quaternion / np.linalg.norm(quaternion, axis=1, keepdims=True)
                q[:, at:at + kind.nq - 4] = rng.uniform(-1.0, 1.0, (count, kind.nq - 4))
    return q, qd, qdd, tau


def errors(got, ref, scale: float = 0.0) -> tuple[float, float]:
    """(absolute, relative) error of one state: max |got - ref| and that over max(|ref|max, scale)."""
    rel = relative_error(got, ref, floor=scale, norm=math.inf)
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    if not np.all(np.isfinite(got)):
        return math.inf, rel
    return (float(np.max(np.abs(got - ref))) if got.size else 0.0), rel


def fd_tolerance(rtol: float, cond: float, precision: str = "double",
                 factor: float = DEFAULT_FD_COND_FACTOR) -> float:
    """Forward-dynamics tolerance at a state: max(rtol, factor * eps * cond_2(H))."""
    return max(float(rtol), float(factor) * EPS[precision] * float(cond))


# --------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------

@dataclass
class Row:
    quantity: str            # key, e.g. "H", "FD", "traj_q"
    label: str
    engine: str
    max_abs: float
    max_rel: float | None    # None for the trajectory (absolute tolerance)
    tol_min: float
    tol_max: float
    worst_ratio: float       # max over states of err / tol; the row passes iff <= 1
    unit: str = ""

    @property
    def ok(self) -> bool:
        return bool(self.worst_ratio <= 1.0)


@dataclass
class Report:
    model: str
    n: int
    digest: str
    precision: str
    states: int
    seed: int
    rtol: float
    traj_tol: float
    traj_qd_tol: float
    fd_cond_factor: float
    engines: list[str]
    params: str = "baked"
    rows: list[Row] = field(default_factory=list)
    max_cond_H: float = 0.0
    engine_agreement: dict[str, float] = field(default_factory=dict)   # informational
    seconds: float = 0.0
    versions: dict[str, str] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.rows)

    def failures(self) -> list[Row]:
        return [r for r in self.rows if not r.ok]

    def row(self, quantity: str, engine: str) -> Row:
        for r in self.rows:
            if r.quantity == quantity and r.engine == engine:
                return r
        raise KeyError((quantity, engine))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["rows"] = [dict(asdict(r), ok=r.ok) for r in self.rows]
        d["ok"] = self.ok
        d["error_definition"] = ERROR_DEFINITION
        d["fd_tolerance"] = "max(rtol, fd_cond_factor * eps * cond_2(H(q))) per state"
        return _finite_json(d)

    def write_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
        return path

    def table(self) -> str:
        head = (f"compare {self.model} (n = {self.n}, {self.precision}, {self.params} parameters): generated C vs "
                f"{', '.join(self.engines)}; {self.states} random states, seed {self.seed}")
        tolerance = (f"rel {self.rtol:.0e} per state; forward dynamics max(rtol, "
                     f"{self.fd_cond_factor:g} eps cond(H)) (max cond(H) = {self.max_cond_H:.2e}); "
                     f"trajectory abs {self.traj_tol:.2g} rad (q), {self.traj_qd_tol:.2g} rad/s (qd), "
                     "from the arm's sensitivity (compare.py)")
        lines = [head,
                 textwrap.fill(ERROR_DEFINITION, 100, initial_indent="  error per state: ",
                               subsequent_indent="    ", break_long_words=False),
                 textwrap.fill(tolerance, 100, initial_indent="  tolerance: ",
                               subsequent_indent="    ", break_long_words=False),
                 ""]
        # the text columns as wide as their longest entry (derivative names are long)
        wq = max([len("quantity"), *(len(r.label) for r in self.rows)]) + 2
        we = max([len("engine"), *(len(r.engine) for r in self.rows)]) + 2
        cols = f"{'quantity':<{wq}}{'engine':<{we}}{'max abs err':>13}{'max rel err':>13}" \
               f"{'tolerance':>22}{'err/tol':>10}  ok"
        lines += [cols, "-" * len(cols)]
        for r in self.rows:
            rel = "-" if r.max_rel is None else f"{r.max_rel:.2e}"
            if r.tol_min == r.tol_max:
                tol = f"{r.tol_max:.1e}"
            else:
                tol = f"{r.tol_min:.1e}..{r.tol_max:.1e}"
            if r.max_rel is None:
                tol += f" {r.unit}"
            lines.append(f"{r.label:<{wq}}{r.engine:<{we}}{r.max_abs:>13.2e}{rel:>13}{tol:>22}"
                         f"{r.worst_ratio:>10.2e}  {'yes' if r.ok else 'NO'}")
        if self.engine_agreement:
            lines.append("")
            lines.append("  engines with each other (informational): " + ", ".join(
                f"{k} {v:.1e}" for k, v in self.engine_agreement.items()))
        verdict = "every error within tolerance" if self.ok else \
            f"{len(self.failures())} row(s) OVER TOLERANCE"
        lines.append(f"  {verdict} ({self.seconds:.1f} s)")
        return "\n".join(lines)


def _finite_json(x):
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {k: _finite_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_json(v) for v in x]
    return x


# --------------------------------------------------------------------------------------------
# building the code under test
# --------------------------------------------------------------------------------------------

@dataclass
class Built:
    arm: CompiledArm
    harness: Path


def build(model, build_dir: str | Path, options: GenerationOptions = GenerationOptions(),
          source_dir: str | Path | None = None, extra_flags=()) -> Built:
    """Generate the C once (into source_dir, default <build_dir>/src), compile it as a shared
    library (ctypes) and as the harness."""
    build_dir = Path(build_dir)
    generated = generate(model, options)
    paths = generated.write(source_dir or build_dir / "src")
    progress.phase(f"compiling {model.name}'s library and harness")
    return Built(load_library(generated, paths, build_dir, extra_flags),
                 compile_harness(paths, build_dir, model.name, extra_flags))


def build_harness(model, build_dir: str | Path,
                  options: GenerationOptions = GenerationOptions(), extra_flags=()) -> Path:
    """Generate the C and compile only the harness binary <build_dir>/<name>_sim."""
    build_dir = Path(build_dir)
    paths = generate(model, options).write(build_dir / "src")
    return compile_harness(paths, build_dir, model.name, extra_flags)


def run_harness(harness: str | Path, csv: str | Path, n: int, case: PaperCase = PAPER, nq: int | None = None):
    """Run the generated harness binary on `case`; returns (t, q, qd) read back from its CSV
    (q of nq entries where given: a model with quaternions)."""
    run_case(harness, csv, case)
    return read_trajectory_csv(csv, n, nq=nq)


def trajectory_tolerances(engine, n: int, precision: str, case: PaperCase = PAPER) -> tuple[float, float]:
    """(traj_tol, traj_qd_tol) for ``case``: the floors, raised to N * D (module docstring).
    With quaternions in q (engine.nq > n) the start is the zero placement, perturbed along the
    tangent space (engine.integrate)."""
    eps = EPS[precision]
    rng = np.random.default_rng(SENSITIVITY_SEED)
    u, v = rng.uniform(-1.0, 1.0, n), rng.uniform(-1.0, 1.0, n)
    torque, z = case.torque(n), np.zeros(n)
    q0 = np.array(neutral_configuration(engine.robot), dtype=float)
    _, q, qd = engine.simulate(case.duration, case.step, torque, q0, z)
    q0_p = eps * u if len(q0) == n else engine.integrate(q0, eps * u)
    _, q_p, qd_p = engine.simulate(case.duration, case.step, torque, q0_p, eps * v)
    steps = max(1, case.steps)
    return (max(DEFAULT_TRAJ_TOL[precision], steps * float(np.max(np.abs(q_p - q)))),
            max(DEFAULT_TRAJ_QD_TOL[precision], steps * float(np.max(np.abs(qd_p - qd)))))


def _engines(model, names):
    """The reference engines; Pinocchio parses a URDF-sourced chain's file itself (model.source,
    locking what the loader locked at the same values, model.locked), so that this project's
    URDF reading is checked too (an MJCF file's model is built joint by joint): a chain changed
    in Python after loading must drop its source."""
    from .engines import get_engine
    out = {}
    for name in names:
        engine = get_engine(name)
        if name == "pinocchio" and Path(model.source).suffix.lower() in (".urdf", ".xml") \
                and not is_mjcf(model.source):
            out[name] = engine.from_urdf(model.source, model)
        else:
            out[name] = engine(model)
    return out


def _versions(names) -> dict[str, str]:
    out = {"numpy": np.__version__}
    for name in names:
        try:
            mod = __import__({"pinocchio": "pinocchio", "mujoco": "mujoco"}[name])
            out[name] = str(getattr(mod, "__version__", "?"))
        except ImportError:
            out[name] = "missing"
    return out


# --------------------------------------------------------------------------------------------
# the comparison
# --------------------------------------------------------------------------------------------

def compare(model, *, states: int = 1000, seed: int = 0,
            options: GenerationOptions = GenerationOptions(),
            build_dir: str | Path | None = None, source_dir: str | Path | None = None,
            arm: CompiledArm | None = None, harness: str | Path | None = None,
            trajectory: bool = True, case: PaperCase | None = None,
            engines=ENGINE_NAMES, rtol: float | None = None, traj_tol: float | None = None,
            traj_qd_tol: float | None = None,
            fd_cond_factor: float = DEFAULT_FD_COND_FACTOR, extra_flags=()) -> Report:
    """Compare the generated C for ``model`` with the engines; see the module docstring.

    ``arm`` / ``harness`` may be given pre-built (tests share one build per session);
    otherwise the C is generated with ``options`` (into ``source_dir``, default
    <build_dir>/src) and compiled into ``build_dir`` (a temporary directory when None), with
    ``extra_flags`` after the default -O2. ``trajectory=False`` skips the trajectory; ``case``
    is its torque and time span (default default_case(model)).
    """
    start = time.perf_counter()
    model = as_chain(model)
    case = default_case(model) if case is None else case
    precision = options.precision
    engines = list(engines)
    rtol = DEFAULT_RTOL[precision] if rtol is None else float(rtol)
    progress.phase(f"loading the reference engines: {', '.join(engines)}")
    refs = _engines(model, engines)
    if trajectory and (traj_tol is None or traj_qd_tol is None):
        derived = trajectory_tolerances(next(iter(refs.values())), model.nv, precision, case)
        traj_tol = derived[0] if traj_tol is None else traj_tol
        traj_qd_tol = derived[1] if traj_qd_tol is None else traj_qd_tol
    traj_tol = DEFAULT_TRAJ_TOL[precision] if traj_tol is None else float(traj_tol)
    traj_qd_tol = DEFAULT_TRAJ_QD_TOL[precision] if traj_qd_tol is None else float(traj_qd_tol)
    report = Report(model=model.name, n=model.n, digest=model.digest(), precision=precision,
                    states=int(states), seed=int(seed), rtol=rtol, traj_tol=traj_tol,
                    traj_qd_tol=traj_qd_tol, fd_cond_factor=float(fd_cond_factor),
                    engines=engines, versions=_versions(engines))
    tmp = None
    if build_dir is None:
        tmp = tempfile.TemporaryDirectory(prefix=f"compare_{model.name}_")
        build_dir = tmp.name
    if arm is None:
        built = build(model, build_dir, options, source_dir, extra_flags)
        arm, harness = built.arm, harness or built.harness
    elif trajectory and harness is None:
        harness = (compile_harness(arm.sources, build_dir, model.name, extra_flags) if arm.sources
                   else build_harness(model, build_dir, options, extra_flags))
    report.params = arm.options.params
    if arm.precision != precision:
        raise ValueError(f"the compiled arm is {arm.precision}, the comparison {precision}")
    try:
        _compare_states(report, model, arm, refs, states, seed, precision, rtol, fd_cond_factor)
        if trajectory:
            progress.phase(f"the trajectory: the harness and the engines over {case.steps} RK4 steps")
            _compare_trajectory(report, model, harness, refs,
                                Path(build_dir) / f"{model.name}_compare_case.csv",
                                traj_tol, traj_qd_tol, case)
    finally:
        if tmp is not None:
            tmp.cleanup()
    report.seconds = time.perf_counter() - start
    return report


def _products(model, kinds) -> dict:
    """The vector each of these kinds of regressor (Regressed) is multiplied by."""
    theta = standard_values(model)
    vectors = {Regressed.STANDARD: lambda: theta, Regressed.BASE: lambda: base_parameters(model).values(theta)}
    return {kind: vectors[kind]() for kind in kinds}


def _ours(arm, f, reference, inputs, products) -> dict:
    """The generated function's outputs by name (NaN for a failed status); a regressor's
    product with its parameter vector."""
    args = [inputs[k] for k in f.inputs]
    if reference.regressed:
        return {"tau": getattr(arm, f.name)(*args) @ products[reference.regressed]}
    if f.returns is Returns.STATUS:
        *outs, status = getattr(arm, f"{f.name}_status")(*args)
        if status != 0:
            outs = [np.full(o.shape, np.nan) for o in outs]
    else:
        outs = getattr(arm, f.name)(*args)
        outs = [outs] if not isinstance(outs, tuple) else list(outs)
    return {o.name: np.asarray(value, dtype=float) for o, value in zip(f.outputs_for(arm.model), outs)}


def _theirs(f, reference, engine, layout, inputs, build) -> dict:
    args = [inputs[k] for k in f.inputs]
    if reference.regressed:
        return {"tau": np.asarray(engine.inverse_dynamics(*args), dtype=float)}
    outputs = reference_outputs(f, engine, layout, *args, build=build)
    if outputs is None:
        return None
    return {k: np.asarray(v, dtype=float) for k, v in outputs.items()}


def _compare_states(report, model, arm, refs, count, seed, precision, rtol, fd_factor):
    n = model.n
    layout = layout_of(model)
    build = Build(arm.options.params)
    compared = [(f, r) for f, r in COMPARED if f.available(arm.model, build)]     # what the build has
    products = _products(model, {r.regressed for _, r in compared if r.regressed})
    Q, QD, QDD, TAU = random_states(model if model.nq != model.nv else n, count, seed)
    # per (quantity, engine): [max abs, max rel, max ratio, tol min, tol max]
    acc = {(k, e): [0.0, 0.0, 0.0, math.inf, 0.0] for k, _ in QUANTITIES for e in refs}
    agree = {}
    max_cond = 0.0
    present = set()            # (quantity, engine) pairs the engine has a reference for

    def record(key, engine, got, want, scale_of, tol):
        a, r = 0.0, 0.0
        for name in want:
            ea, er = errors(got[name], want[name], scale_of(name))
            a, r = max(a, ea), max(r, er)
        slot = acc[(key, engine)]
        slot[0], slot[1], slot[2] = max(slot[0], a), max(slot[1], r), max(slot[2], r / tol)
        slot[3], slot[4] = min(slot[3], tol), max(slot[4], tol)
        return r

    bar = progress.Task(f"comparing every function on {count} random states", count)
    for s in range(count):
        bar.update(s)
        # the contact mask (contact_dynamics'): every subset in turn, all contacts first
        inputs = {"q": Q[s], "qd": QD[s], "qdd": QDD[s], "tau": TAU[s],
                  "active": np.array([1.0 - (s >> c) % 2 for c in range(len(model.contacts))])}
        ours = {r.symbol: _ours(arm, f, r, inputs, products) for f, r in compared}
        ours["Cmat_qd"] = {"c": ours["C"]["C"] @ inputs["qd"]}
        theirs_all = {}
        for name, eng in refs.items():
            theirs = {}
            for f, r in compared:
                outputs = _theirs(f, r, eng, layout, inputs, build)
                if outputs is not None:      # an engine without f (MuJoCo's derivatives)
                    theirs[r.symbol] = outputs
                    present.add((r.symbol, name))
            theirs["Cmat_qd"] = theirs["Cqd"]
            theirs_all[name] = theirs
            H = theirs["H"]["H"]
            scales = natural_scales(model, H, inputs["qd"], inputs["qdd"], inputs["tau"], inputs["q"])
            cond = float(np.linalg.cond(H))
            max_cond = max(max_cond, cond)
            for f, r in compared:
                if r.symbol not in theirs:
                    continue
                # what goes through H^-1 loses precision with cond(H) in any solver
                solved = r.conditioning is not Conditioning.NONE
                # the contact solves go through Lambda = Jc H^-1 Jc^T too: its conditioning multiplies
                amplified = (cond * eng.contact_conditioning(inputs["q"], inputs["active"])
                             if r.conditioning is Conditioning.CONSTRAINED else cond)
                tol = fd_tolerance(rtol, amplified, precision, fd_factor) if solved else rtol
                record(r.symbol, name, ours[r.symbol], theirs[r.symbol],
                       lambda output, r=r: scales[r.magnitude_of(output)], tol)
            record("Cmat_qd", name, ours["Cmat_qd"], theirs["Cmat_qd"], lambda output: scales["velocity"], rtol)
        names = list(theirs_all)
        for i in range(len(names)):
            for j in range(i + 1, len(names)):
                A, B = theirs_all[names[i]], theirs_all[names[j]]
                scales = natural_scales(model, B["H"]["H"], inputs["qd"], inputs["qdd"], inputs["tau"],
                                        inputs["q"])
                for _, r in compared:
                    if r.symbol not in A or r.symbol not in B:
                        continue
                    label = f"{r.symbol} {names[i]}-{names[j]}"
                    worst = max(errors(A[r.symbol][k], B[r.symbol][k], scales[r.magnitude_of(k)])[1]
                                for k in A[r.symbol])
                    agree[label] = max(agree.get(label, 0.0), worst)
    bar.update(count)
    report.max_cond_H = max_cond
    for key, label in QUANTITIES:
        for name in refs:
            if (key, name) not in present and key != "Cmat_qd":
                continue
            a, r, ratio, tmin, tmax = acc[(key, name)]
            if count == 0:
                tmin = tmax = rtol
            report.rows.append(Row(key, label, name, a, r, tmin, tmax, ratio))
    report.engine_agreement.update({k: v for k, v in agree.items()})


def _compare_trajectory(report, model, harness, refs, csv_path, tol_q, tol_qd, case):
    n = model.nv
    t_c, q_c, qd_c = run_harness(harness, csv_path, n, case, nq=model.nq)
    torque = case.torque(n)
    z, q0 = np.zeros(n), np.array(neutral_configuration(model), dtype=float)     # (the harness's start)
    sims = {}
    for name, eng in refs.items():
        t, q, qd = eng.simulate(case.duration, case.step, torque, q0, z)
        if t.shape != t_c.shape or np.max(np.abs(t - t_c)) > 1e-9:
            raise RuntimeError(f"{name} sampled times differ from the harness's")
        sims[name] = (q, qd)
        dq = float(np.max(np.abs(q_c - q)))
        dv = float(np.max(np.abs(qd_c - qd)))
        label = ("paper case" if case == PAPER else
                 "released brakes" if case == RELEASED_BRAKES else "simulation")
        report.rows.append(Row("traj_q", f"{label} q", name, dq, None, tol_q, tol_q, dq / tol_q, "rad"))
        report.rows.append(Row("traj_qd", f"{label} qd", name, dv, None, tol_qd, tol_qd, dv / tol_qd,
                               "rad/s"))
    names = list(sims)
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            report.engine_agreement[f"traj q {names[i]}-{names[j]} (rad)"] = float(
                np.max(np.abs(sims[names[i]][0] - sims[names[j]][0])))
