"""The paper's numerical case, defined once (shared/paper.md): n = 7 uniform rods of 1 m
and 2 kg from rest, tau_i(t) = 20 sin(2 pi 1 t) N m on every joint (the paper gives no
frequency: 1 Hz here), classical RK4 with h = 1 ms for 1 s, the torque evaluated at each
stage time. compare, selftest, reference_data, the command line's defaults, the harness
template (templates/sim.c.j2, through the render context), the benchmark and the tests all
take it from here."""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ModelError
from ..model.faces import PLANAR, SPATIAL
from ..model.joint_types import joint_type
from ..model.planar import parse_decimal
from ..model.source_file import read_text


@dataclass(frozen=True)
class PaperCase:
    amplitude: float = 20.0      # N m, on every joint
    frequency: float = 1.0       # Hz
    duration: float = 1.0        # s
    step: float = 1e-3           # s, the RK4 step
    n: int = 7                   # links of the paper's arm

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.step))

    def torque_at(self, t: float) -> float:
        """The torque law, tau_i(t) = A sin(2 pi f t), N m (the same on every joint)."""
        return self.amplitude * math.sin(2.0 * math.pi * self.frequency * t)

    def torque(self, n: int | None = None):
        """torque(t, q, qd) -> tau for n joints (default the case's n), the engines' callback."""
        joints = self.n if n is None else n
        return lambda t, q, qd: np.full(joints, self.torque_at(t))

    def describe(self) -> str:
        return (f"tau = {self.amplitude:g} sin(2 pi {self.frequency:g} t) N m, RK4 h = {self.step:g} s "
                f"for {self.duration:g} s ({self.steps} steps), from rest")


PAPER = PaperCase()
# A spatial chain's default run: released brakes, zero torque from rest under gravity.
RELEASED_BRAKES = dataclasses.replace(PAPER, amplitude=0.0)
DEFAULT_RUNS = {PLANAR: PAPER, SPATIAL: RELEASED_BRAKES}


def default_case(model) -> PaperCase:
    """The run `simulate`, `compare` and the harness's defaults use for `model`: the paper's
    case for a planar arm, released brakes for a spatial chain, with the RK4 step of
    stable_step (1 ms unless the joints' friction makes that unstable)."""
    case = DEFAULT_RUNS[model.face]
    step = stable_step(model)
    return case if step == case.step else dataclasses.replace(case, step=step)


def stable_step(model) -> float:
    """The case's 1 ms, or the largest 1-2-5 step (1 s divides into whole steps) with
    h lambda <= 2, lambda the fastest decay rate of the joints' friction, the largest eigenvalue
    of H(0)^-1 D (D_i = viscous_i + coulomb_i / eps_i where the Coulomb term is smoothed): RK4
    diverges beyond h lambda = 2.78, as the xArm7's light wrist with its URDF's 2 N m s/rad of
    damping (lambda = 1.5e4 /s) does at 1 ms; 2 leaves room for H changing along the motion."""
    rates = np.diag([j.viscous_friction + (j.coulomb_friction / j.coulomb_smoothing if j.coulomb_smoothing else 0.0)
                     for j in model.joints])
    if not rates.any():
        return PAPER.step
    fastest = float(np.max(np.linalg.eigvals(np.linalg.solve(_mass_matrix_at_zero(model), rates)).real))
    if PAPER.step * fastest <= 2:
        return PAPER.step
    exponent = math.floor(math.log10(2 / fastest))
    return next(step for step in (float(f"{m}e{exponent}") for m in (5, 2, 1)) if step * fastest <= 2)


def _mass_matrix_at_zero(chain) -> np.ndarray:
    """H(0) of a ChainModel, armature included: sum over bodies of m Jv^T Jv + Jw^T I Jw."""
    n = chain.n
    H = np.diag([float(j.armature) for j in chain.joints])
    rotation, origin, axes, points = np.eye(3), np.zeros(3), [], []
    for i, joint in enumerate(chain.joints):
        origin = rotation @ np.array(joint.origin.translation) + origin
        rotation = rotation @ np.array(joint.origin.matrix())
        axes.append(rotation @ np.array(joint.axis))
        points.append(origin)
        com = rotation @ np.array(joint.body.com) + origin
        inertia = rotation @ np.array(joint.body.inertia_matrix()) @ rotation.T
        jv, jw = np.zeros((3, n)), np.zeros((3, n))
        for k in range(i + 1):
            kind = joint_type(chain.joints[k])
            jw[:, k] = kind.turn * axes[k]
            jv[:, k] = np.cross(jw[:, k], com - points[k]) + kind.slide * axes[k]
        H += joint.body.mass * jv.T @ jv + jw.T @ inertia @ jw
    return H


class TrajectoryFileError(ValueError):
    """A trajectory CSV that cannot be read; the message names the file and the problem."""


# A trajectory CSV larger than this is refused unless the caller raises it: the harness's CSV
# is bounded by --max-csv-mb (1000 MB by default) before it is written, so is its reader.
MAX_CSV_BYTES = 1000 * 10**6


# The first line of the harness's CSV (build.csv_stamp), which gives the rows that follow it.
_HARNESS_STAMP = re.compile(r"# \w+ generation 0x[0-9a-f]+, amplitude \S+, frequency \S+, "
                            r"duration (?P<duration>[0-9.e+-]+), step (?P<step>[0-9.e+-]+)\n")


def read_trajectory_csv(path, n: int | None = None, *, nq: int | None = None, max_bytes: int = MAX_CSV_BYTES,
                        limit_hint: str = "raise the limit (max_bytes=..., --max-csv-mb on the command line)"):
    """(t, q, qd) from a trajectory CSV: the harness's output (templates/sim.c.j2) and the
    stored engine runs (tests/data), columns t, q1..qn, qd1..qdn, '#' lines comments. With n
    the header must be that of an n-link arm (with nq too, q1..q<nq>, qd1..qdn: a model with
    quaternions in q); at least two rows of numbers are required. The
    file is read by generator.model.source_file (a regular file of at most `max_bytes`, UTF-8)."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise TrajectoryFileError(f"CSV {str(path)!r} does not exist; run the harness first "
                                  "(the simulate command)")
    try:
        text = read_text(path, what="CSV", kind="CSV", max_bytes=max_bytes, limit_hint=limit_hint)
    except ModelError as exc:
        raise TrajectoryFileError(str(exc)) from None
    lines = [l for l in text.splitlines() if l.strip() and not l.startswith("#")]
    stamp = _HARNESS_STAMP.match(text)
    header = lines[0].strip().split(",") if lines else []
    if n is None:
        n = (len(header) - 1) // 2
    nq = n if nq is None else nq
    expected = ["t"] + [f"q{i}" for i in range(1, nq + 1)] + [f"qd{i}" for i in range(1, n + 1)]
    if header != expected:
        raise TrajectoryFileError(f"{path}: columns {','.join(header)} do not match a {n}-link arm "
                                  f"(expected {','.join(expected)})")
    try:
        data = np.array([[parse_decimal(x) for x in l.split(",")] for l in lines[1:]], dtype=float)
    except ValueError:
        raise TrajectoryFileError(f"{path}: every row must be {len(expected)} numbers") from None
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != len(expected):
        raise TrajectoryFileError(f"{path}: needs at least two rows of {len(expected)} numbers")
    if stamp is not None:        # the harness's CSV: all of its rows, or the output of a failed run
        steps = float(stamp["duration"]) / float(stamp["step"])
        rows = math.floor(steps + 0.5) + 1 if steps < 1e15 else math.inf        # the harness's lround
        if data.shape[0] != rows:
            raise TrajectoryFileError(f"{path}: {data.shape[0]} rows of the {rows:.0f} its first line announces "
                                      f"(duration {stamp['duration']} s, step {stamp['step']} s): the "
                                      "output of a failed or interrupted run; simulate again")
    bad = np.flatnonzero(~np.isfinite(data).all(axis=1))
    if bad.size:
        raise TrajectoryFileError(f"{path}: row {bad[0] + 1} of {data.shape[0]} has a value that is not "
                                  "finite (NaN or infinite): the simulation diverged")
    return data[:, 0], data[:, 1:nq + 1], data[:, nq + 1:]
