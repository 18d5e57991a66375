"""Regenerate the stored reference data in tests/data from the reference ENGINES only.

    make reference-data                                   # the one command
    robot-codegen reference-data --out tests/data         # the same
    robot-codegen reference-data --check                  # recompute, compare, write nothing

What is written (every value comes from Pinocchio or MuJoCo, never from the generated code or
the project's own derivation; this module imports neither):

* ``states_<kind>_n<N>.npz`` for N = 1, 2, 3, 7 and kind ``uniform`` (the paper's arm: 1 m,
  2 kg rods, g = (0, -9.81, 0)) and ``nonuniform`` (lengths, masses, CoMs, inertias and an
  in-plane plus out-of-plane gravity drawn from a fixed seed). Each file holds the model
  (``length``, ``mass``, ``com``, ``inertia``, ``gravity``), ``STATES`` fixed states
  (``q``, ``qd``, ``qdd``, ``tau``) and Pinocchio's ``H`` (CRBA), ``Cqd`` (RNEA, zero gravity,
  zero qdd), ``G``, ``ID`` (RNEA) and ``FD`` (ABA) at them, plus ``meta`` (JSON text: engine
  versions, seed, how it was made). Before writing, MuJoCo must agree with Pinocchio on every
  value (norm-wise 1e-9), so one broken engine cannot write bad data.
* ``paper_case_pinocchio.csv`` and ``paper_case_mujoco.csv``: the paper's case (n = 7 uniform,
  tau_i = 20 sin(2 pi t) N m on every joint, q(0) = qd(0) = 0, classical RK4, h = 1 ms, torque
  evaluated at every stage time, 1 s), sampled every 10 ms (101 rows, columns t, q1..q7,
  qd1..qd7, the harness's layout), by Pinocchio's ABA under RK4 and by MuJoCo's own RK4. The
  two must agree to 1e-10 rad before anything is written.

The .npz files are written deterministically (fixed zip timestamps), so regenerating with the
same engine versions reproduces them byte for byte.
"""
from __future__ import annotations

import io
import json
import math
import sys
import zipfile
from pathlib import Path

import numpy as np

from ..errors import UsageError
from ..extras import install_advice
from ..model.planar import Link, RobotModel, uniform_model, validate
from .numerics import relative_error
from .paper_case import PAPER, read_trajectory_csv
from ..paths import CHECKOUT

DATA_DIR = CHECKOUT / "tests" / "data"
SIZES = (1, 2, 3, 7)
KINDS = ("uniform", "nonuniform")
STATES = 25
SEED = 20210415                  # the paper's issue date, as good a seed as any
QUANTITIES = ("H", "Cqd", "G", "ID", "FD")
ENGINE_AGREEMENT = 1e-9          # norm-wise, relative to max(1, |ref|)
TRAJ_AGREEMENT = 1e-10           # rad
CHECK_TOL = 1e-11                # --check: stored vs recomputed, relative to max(1, |stored|)

SAMPLE_EVERY = 10                # 10 ms


def state_file(kind: str, n: int) -> str:
    return f"states_{kind}_n{n}.npz"


TRAJ_FILES = {"pinocchio": "paper_case_pinocchio.csv", "mujoco": "paper_case_mujoco.csv"}


def reference_model(kind: str, n: int) -> RobotModel:
    """The arm behind states_<kind>_n<n>.npz (also stored in the file itself)."""
    if kind == "uniform":
        return uniform_model(n, name=f"ref_uniform{n}")
    if kind != "nonuniform":
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    rng = np.random.default_rng(SEED + n)
    links = []
    for _ in range(n):
        length = float(rng.uniform(0.3, 1.8))
        links.append(Link(length=length, mass=float(rng.uniform(0.2, 4.0)),
                          com=float(rng.uniform(-0.2, 1.2) * length),
                          inertia=float(rng.uniform(0.005, 0.4))))
    angle = float(rng.uniform(-math.pi, math.pi))
    gravity = (9.81 * math.cos(angle), 9.81 * math.sin(angle), float(rng.uniform(-2, 2)))
    return validate(RobotModel(name=f"ref_nonuniform{n}", links=tuple(links), gravity=gravity))


def model_from_arrays(data, name: str) -> RobotModel:
    """The RobotModel stored in a states file (``np.load`` result or dict)."""
    links = tuple(Link(length=float(a), mass=float(m), com=float(c), inertia=float(i))
                  for a, m, c, i in zip(data["length"], data["mass"], data["com"], data["inertia"]))
    return validate(RobotModel(name=name, links=links,
                               gravity=tuple(float(g) for g in data["gravity"])))


def fixed_states(n: int, kind: str):
    rng = np.random.default_rng([SEED, n, KINDS.index(kind)])
    q = rng.uniform(-math.pi, math.pi, (STATES, n))
    qd = rng.uniform(-3.0, 3.0, (STATES, n))
    qdd = rng.uniform(-10.0, 10.0, (STATES, n))
    tau = rng.uniform(-50.0, 50.0, (STATES, n))
    return q, qd, qdd, tau


def _versions() -> dict[str, str]:
    import mujoco
    import pinocchio
    return {"pinocchio": str(pinocchio.__version__), "mujoco": str(mujoco.__version__),
            "numpy": np.__version__}


def _close(a, b) -> float:
    """max|a - b| / max(1, max|b|)."""
    return relative_error(a, b, norm=math.inf)


def _evaluate(arm, q, qd, qdd, tau) -> dict[str, np.ndarray]:
    out = {k: [] for k in QUANTITIES}
    for s in range(q.shape[0]):
        out["H"].append(arm.mass_matrix(q[s]))
        out["Cqd"].append(arm.coriolis(q[s], qd[s]))
        out["G"].append(arm.gravity(q[s]))
        out["ID"].append(arm.inverse_dynamics(q[s], qd[s], qdd[s]))
        out["FD"].append(arm.forward_dynamics(q[s], qd[s], tau[s]))
    return {k: np.array(v, dtype=np.float64) for k, v in out.items()}


def compute_states(kind: str, n: int) -> dict[str, np.ndarray]:
    """Every array of states_<kind>_n<n>.npz, from Pinocchio, checked against MuJoCo."""
    from .engines import MujocoArm, PinocchioArm
    model = reference_model(kind, n)
    q, qd, qdd, tau = fixed_states(n, kind)
    pin_values = _evaluate(PinocchioArm(model), q, qd, qdd, tau)
    mj_values = _evaluate(MujocoArm(model), q, qd, qdd, tau)
    for key in QUANTITIES:
        for s in range(STATES):
            d = _close(mj_values[key][s], pin_values[key][s])
            if d > ENGINE_AGREEMENT:
                raise RuntimeError(f"{model.name}: MuJoCo and Pinocchio disagree on {key} at state "
                                   f"{s} by {d:.2e} (> {ENGINE_AGREEMENT:g}); refusing to write")
    meta = {
        "made_by": "python -m generator.verification.reference_data (make reference-data)",
        "values_from": "Pinocchio (CRBA, RNEA, ABA), each checked against MuJoCo to "
                       f"{ENGINE_AGREEMENT:g} norm-wise",
        "model": model.name, "kind": kind, "n": n, "seed": SEED, "states": STATES,
        "versions": _versions(),
        "state_ranges": "q U(-pi,pi), qd U(-3,3), qdd U(-10,10), tau U(-50,50)",
    }
    arrays = {
        "length": np.array([l.length for l in model.links]),
        "mass": np.array([l.mass for l in model.links]),
        "com": np.array([l.com for l in model.links]),
        "inertia": np.array([l.inertia for l in model.links]),
        "gravity": np.array(model.gravity, dtype=float),
        "q": q, "qd": qd, "qdd": qdd, "tau": tau,
    }
    arrays.update(pin_values)
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    return arrays


def compute_trajectories() -> dict[str, np.ndarray]:
    """engine -> (101, 15) array of t, q1..q7, qd1..qd7 every 10 ms of the paper case."""
    from .engines import MujocoArm, PinocchioArm
    model = uniform_model(PAPER.n)
    z = np.zeros(PAPER.n)
    out = {}
    for name, cls in (("pinocchio", PinocchioArm), ("mujoco", MujocoArm)):
        t, q, qd = cls(model).simulate(PAPER.duration, PAPER.step, PAPER.torque(), z, z)
        rows = np.arange(0, PAPER.steps + 1, SAMPLE_EVERY)
        # the sample times are k h exactly (as the harness prints them), not accumulated
        out[name] = np.column_stack([rows * PAPER.step, q[rows], qd[rows]])
    d = float(np.max(np.abs(out["pinocchio"][:, 1:PAPER.n + 1] - out["mujoco"][:, 1:PAPER.n + 1])))
    if d > TRAJ_AGREEMENT:
        raise RuntimeError(f"the engines' paper-case trajectories differ by {d:.2e} rad "
                           f"(> {TRAJ_AGREEMENT:g}); refusing to write")
    return out


def trajectory_csv(name: str, table: np.ndarray) -> str:
    versions = _versions()
    how = {"pinocchio": f"Pinocchio {versions['pinocchio']} ABA driving classical RK4 (MuJoCo's tableau)",
           "mujoco": f"MuJoCo {versions['mujoco']} mj_step with mjINT_RK4, torque set at every stage"}[name]
    lines = [
        f"# paper case, n = {PAPER.n} uniform rods (1 m, 2 kg), g = (0, -9.81, 0)",
        f"# tau_i(t) = {PAPER.amplitude:g} sin(2 pi {PAPER.frequency:g} t) N m on every joint, "
        "evaluated at each RK4 stage time; q(0) = qd(0) = 0",
        f"# RK4 step {PAPER.step:g} s for {PAPER.duration:g} s, sampled every "
        f"{SAMPLE_EVERY * PAPER.step:g} s; by {how}",
        "# made by: robot-codegen reference-data (make reference-data); never by the generated code",
        ",".join(["t"] + [f"q{i}" for i in range(1, PAPER.n + 1)] + [f"qd{i}" for i in range(1, PAPER.n + 1)]),
    ]
    for row in table:
        lines.append(",".join("%.17g" % v for v in row))
    return "\n".join(lines) + "\n"


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An .npz (np.load-compatible) with fixed timestamps and key order: reproducible bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for key in sorted(arrays):
            arr = np.asarray(arrays[key])
            if not arr.flags.c_contiguous:
                arr = arr.copy(order="C")
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            member = io.BytesIO()
            np.lib.format.write_array(member, arr, allow_pickle=False)
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def compute_all() -> dict[str, bytes]:
    """file name -> content of every reference file."""
    files = {}
    for kind in KINDS:
        for n in SIZES:
            files[state_file(kind, n)] = npz_bytes(compute_states(kind, n))
    for name, table in compute_trajectories().items():
        files[TRAJ_FILES[name]] = trajectory_csv(name, table).encode()
    return files


def write_all(out_dir: str | Path = DATA_DIR) -> list[Path]:
    from ..emission.output import write_files
    return write_files(compute_all(), out_dir)


def check(out_dir: str | Path = DATA_DIR) -> list[str]:
    """Recompute everything and compare with the stored files; returns the problems found."""
    out_dir = Path(out_dir)
    problems = []
    for kind in KINDS:
        for n in SIZES:
            path = out_dir / state_file(kind, n)
            if not path.exists():
                problems.append(f"{path} is missing")
                continue
            fresh = compute_states(kind, n)
            with np.load(path, allow_pickle=False) as stored:
                for key, value in fresh.items():
                    if key == "meta":
                        continue
                    if key not in stored or stored[key].shape != value.shape:
                        problems.append(f"{path.name}: {key} missing or of another shape")
                        continue
                    d = _close(stored[key], value) if value.size else 0.0
                    if d > CHECK_TOL:
                        problems.append(f"{path.name}: {key} differs from the engines by {d:.2e}")
    for name, table in compute_trajectories().items():
        path = out_dir / TRAJ_FILES[name]
        if not path.exists():
            problems.append(f"{path} is missing")
            continue
        stored = np.column_stack(read_trajectory_csv(path, PAPER.n))
        if stored.shape != table.shape:
            problems.append(f"{path.name}: shape {stored.shape}, expected {table.shape}")
        elif float(np.max(np.abs(stored - table))) > CHECK_TOL:
            problems.append(f"{path.name}: differs from {name} by {float(np.max(np.abs(stored - table))):.2e}")
    return problems


def run(out_dir: str | Path, check_only: bool) -> int:
    """robot-codegen reference-data [--check] [--out DIR] (generator/cli.py)."""
    try:
        if check_only:
            problems = check(out_dir)
            for line in problems:
                print(f"reference-data: {line}", file=sys.stderr)
            print("reference data " + ("MATCHES the engines" if not problems else "is STALE"))
            return 1 if problems else 0
        for path in write_all(out_dir):
            print(f"wrote {path} ({path.stat().st_size} bytes)")
        return 0
    except ImportError as exc:
        raise UsageError(f"reference-data needs the reference engines ({exc.name} is missing): "
                         f"{install_advice('reference', 'reference-data')}") from None
