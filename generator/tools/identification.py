"""Calibrating a real arm: exciting trajectories and least-squares identification of the base
parameters (``robot-codegen excite`` and ``robot-codegen identify``).

excite: a periodic Fourier-series trajectory (Swevers, Ganseman, Bilgin Tukel, De Schutter and
Van Brussel, 1997), per joint

    q_i(t) = q0_i + sum_l a_il / (w l) sin(w l t) - b_il / (w l) cos(w l t),   w = 2 pi / period

so that q, qd and qdd are periodic and smooth and the data of several periods can be averaged.
Any coefficients are made feasible by scaling each joint's (a, b) until its position range,
velocity and acceleration fit the limits (with LIMIT_MARGIN to spare, checked on a grid of
LIMIT_GRID samples per period) and centring its range in the position limits; the optimiser
(scipy's L-BFGS-B) then minimises log cond(Yb) of the base regressor stacked over the period.

The periodic trajectory does not start at rest (qd(0) != 0), so the CSV blends it in from
rest and out to rest again: over a ramp of R seconds at each end,

    q(t) = q0 + e(t) (q_F(t) - q0),   e = 10 s^3 - 15 s^4 + 6 s^5,  s = t / R (at the end (T - t) / R)

with q_F the periodic trajectory and q0 its mean position, so the arm starts and ends at rest
(qd = qdd = 0) at q0, joins q_F with q, qd and qdd continuous at t = R, runs `periods` whole
periods and leaves it at T - R (T = 2 R + periods period). Each q(t) lies between q0 and
q_F(t), so inside the position limits; R is the shortest multiple of RAMP_STEP over which the
velocity and acceleration stay within (1 - LIMIT_MARGIN / 2) of their limits (or given).

identify: reads a log (CSV below), estimates qd and qdd where absent by zero-phase filtered
differentiation (a 4th-order Butterworth low-pass run forwards and backwards, scipy.signal
filtfilt, then second-order central differences), drops the ends the filter cannot see past,
stacks Yb and the torques and solves weighted least squares as Gautier (1997) does: ordinary
least squares first, then every joint's rows weighted by 1 / (its residual RMS), which gives
the covariance s^2 (W^T W)^-1 of the estimate and so each parameter's standard deviation.

Log CSV: a header line naming the columns, then one row per sample (lines starting with '#'
are comments):

    t, q1 .. qn, tau1 .. taun                  (qd estimated from q)
    t, q1 .. qn, qd1 .. qdn, tau1 .. taun      (qd measured)

t in s, strictly increasing and uniformly sampled (to 5 %); q in rad (m for prismatic joints),
qd in rad/s, tau in N m (N). Without a header the column count decides which form it is.
"""
from __future__ import annotations

import contextlib
import math
import re
import tomllib
from dataclasses import dataclass

import numpy as np

from ..derivation.base_parameters import base_parameters, regressor_function
from .. import progress
from ..errors import ModelError
from ..model.joint_types import joint_types_of
from ..model.planar import MAX_MAGNITUDE, number_from_text, parse_decimal
from ..model.source_file import read_text
from ..model.standard_parameters import standard_values

LIMIT_MARGIN = 0.01          # the trajectory stays this fraction inside every limit
LIMIT_GRID = 1000            # samples per period on which the limits are checked
CONDITION_SAMPLES = 200      # samples per period stacked for cond(Yb)
DEFAULT_LIMITS = {           # per joint type: position (+-), velocity, acceleration
    "revolute": (math.pi / 2, 2.0, 10.0),
    "prismatic": (0.1, 0.2, 1.0),
}
RAMP_STEP = 0.5             # s: the automatic ramp is the shortest multiple of this that keeps the limits
MAX_RAMP = 120.0            # s: the longest automatic ramp searched
FILTER_ORDER = 4
MAX_CUTOFF = 20.0            # Hz: default cutoff min(MAX_CUTOFF, sample rate / 10)
TRIM_PERIODS = 9             # filter settling: its slowest transient decays by 1e-9 in 9 cutoff periods
POORLY_EXCITED = 10.0        # % relative standard deviation above which a parameter is flagged
RANK_TOLERANCE = 1e-10       # smallest / largest singular value of the scaled Yb for full rank
# Excitation, decided on the data as measured (not on normalised columns, which blow rounding
# noise up to full scale: a constant q filtered to 1e-16 makes sign(qd) a column of +-1 noise):
# every joint's qd and qdd must span at least these (rad/s, rad/s^2; m/s, m/s^2 if prismatic),
# far above any filter's rounding and below any real trajectory's, and cond(Yb) unscaled must not
# exceed MAX_CONDITION, beyond which the noise in tau is amplified a millionfold in theta_b.
MIN_VELOCITY_SPAN = 1e-3
MIN_ACCELERATION_SPAN = 1e-3
MAX_CONDITION = 1e6
SAMPLING_JITTER = 0.05


class IdentificationError(ValueError):
    """Input the user can fix (a bad log, limits, options): one sentence."""


# -- excitation -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Limits:
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def joint_types(model) -> list[str]:
    return [t.name for t in joint_types_of(model)]


def _per_joint(text, n: int, what: str):
    if text is None:
        return None
    try:           # the model files' number rule: within +-1e9, no subnormals
        values = [number_from_text(v, what) for v in str(text).replace(",", " ").split()]
    except ModelError:
        values = []
    if len(values) == 1:
        values *= n
    if len(values) != n or not all(v > 0 for v in values):
        raise IdentificationError(f"{what} needs one positive number or {n} comma-separated ones, each at "
                                  f"most {MAX_MAGNITUDE:g}, got {text!r}")
    return np.array(values)


def joint_limits(model, position=None, velocity=None, acceleration=None) -> Limits:
    """Limits from the command line (text: one value or one per joint; position +-), else the
    model's (a chain's URDF limits), else DEFAULT_LIMITS."""
    n, types, joints = model.n, joint_types(model), model.joints
    pos, vel, acc = (_per_joint(position, n, "--position-limit"), _per_joint(velocity, n, "--velocity-limit"),
                     _per_joint(acceleration, n, "--acceleration-limit"))
    lower, upper, v, a = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i, (kind, joint) in enumerate(zip(types, joints)):
        p_def, v_def, a_def = DEFAULT_LIMITS[kind]
        if pos is not None:
            lower[i], upper[i] = -pos[i], pos[i]
        elif joint.lower is not None and joint.upper is not None:
            lower[i], upper[i] = joint.lower, joint.upper
        else:
            lower[i], upper[i] = -p_def, p_def
        v[i] = vel[i] if vel is not None else (joint.velocity_limit or v_def)
        a[i] = acc[i] if acc is not None else a_def
        if not upper[i] > lower[i]:
            raise IdentificationError(f"joint {i + 1} has no room to move: position limits [{lower[i]}, {upper[i]}]")
    return Limits(lower, upper, v, a)


@dataclass(frozen=True)
class FourierTrajectory:
    """q_i(t) = q0_i + sum_l a_il/(w l) sin(w l t) - b_il/(w l) cos(w l t)."""
    period: float
    q0: np.ndarray          # (n,)
    a: np.ndarray           # (n, harmonics)
    b: np.ndarray

    def __call__(self, t):
        """(q, qd, qdd) at times t, each of shape (len(t), n)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = 2 * math.pi / self.period
        wl = w * np.arange(1, self.a.shape[1] + 1)
        s, c = np.sin(np.outer(t, wl)), np.cos(np.outer(t, wl))
        q = self.q0 + s @ (self.a / wl).T - c @ (self.b / wl).T
        qd = c @ self.a.T + s @ self.b.T
        qdd = -s @ (self.a * wl).T + c @ (self.b * wl).T
        return q, qd, qdd


def feasible(period: float, a, b, limits: Limits) -> FourierTrajectory:
    """The trajectory with each joint's coefficients scaled into its limits and its range
    centred in the position limits (module docstring)."""
    unit = FourierTrajectory(period, np.zeros(len(a)), a, b)
    q, qd, qdd = unit(np.arange(LIMIT_GRID) * period / LIMIT_GRID)
    room = 1 - LIMIT_MARGIN
    spread = q.max(axis=0) - q.min(axis=0)
    with np.errstate(divide="ignore"):
        scale = np.minimum.reduce([room * (limits.upper - limits.lower) / spread,
                                   room * limits.velocity / np.abs(qd).max(axis=0),
                                   room * limits.acceleration / np.abs(qdd).max(axis=0)])
    scale = np.where(np.isfinite(scale), scale, 0.0)
    middle = (q.max(axis=0) + q.min(axis=0)) / 2 * scale
    q0 = (limits.upper + limits.lower) / 2 - middle
    return FourierTrajectory(period, q0, a * scale[:, None], b * scale[:, None])


def stacked_base_regressor(model, q, qd, qdd) -> np.ndarray:
    """Yb at each sample, stacked: (samples n) x b."""
    basis = base_parameters(model)
    return regressor_function(model, basis.independent)(q, qd, qdd).reshape(-1, basis.b)


def condition(model, trajectory: FourierTrajectory, samples: int = CONDITION_SAMPLES) -> float:
    W = stacked_base_regressor(model, *trajectory(np.arange(samples) * trajectory.period / samples))
    s = np.linalg.svd(W, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


@dataclass(frozen=True)
class Excitation:
    trajectory: FourierTrajectory
    condition: float
    initial_condition: float
    limits: Limits


def excite(model, *, period: float = 10.0, harmonics: int = 5, limits: Limits | None = None,
           iterations: int = 40, seed: int = 0) -> Excitation:
    """An exciting periodic trajectory for `model` (module docstring)."""
    from scipy.optimize import minimize
    if not (math.isfinite(period) and period > 0):
        raise IdentificationError(f"--period must be a positive number of seconds, got {period!r}")
    if not 1 <= harmonics <= 50:
        raise IdentificationError(f"--harmonics must be between 1 and 50, got {harmonics}")
    if iterations < 0:
        raise IdentificationError(f"--iterations must be >= 0, got {iterations}")
    limits = limits or joint_limits(model)
    n = model.n
    shape = (n, harmonics)

    def trajectory(x):
        return feasible(period, x[:n * harmonics].reshape(shape), x[n * harmonics:].reshape(shape), limits)

    def objective(x):
        c = condition(model, trajectory(x))
        return math.log(c) if math.isfinite(c) else 1e3

    rng = np.random.default_rng(seed)
    # decaying harmonics: a smooth start that the limits scale rather than clip
    x0 = (rng.standard_normal((2, n, harmonics)) / np.arange(1, harmonics + 1)).reshape(-1)
    with single_threaded(), _numerics("excite", "these limits and period"):
        start = trajectory(x0)
        x = x0
        if iterations:
            bar = progress.Task("excite: minimising cond(Yb)", iterations)
            done = []

            def step(xk):
                done.append(1)
                bar.update(len(done), f"cond(Yb) = {condition(model, trajectory(xk)):.4g}")

            x = minimize(objective, x0, method="L-BFGS-B", options={"maxiter": iterations}, callback=step).x
            bar.finish("converged")
        best = trajectory(x)
        return Excitation(best, condition(model, best), condition(model, start), limits)


def single_threaded():
    """BLAS on one thread: these matrices are small (a few thousand rows, tens of columns), and
    a multi-threaded BLAS on a busy machine took 70 times longer for each (measured: an SVD of
    1400 x 34 in 130 ms against 2 ms)."""
    from threadpoolctl import threadpool_limits
    return threadpool_limits(limits=1)


@dataclass(frozen=True)
class RampedTrajectory:
    """The periodic trajectory blended in from rest and out to rest (module docstring)."""
    trajectory: FourierTrajectory
    ramp: float             # s, R (0: the periodic trajectory alone)
    periods: int

    @property
    def duration(self) -> float:
        return 2 * self.ramp + self.periods * self.trajectory.period

    def envelope(self, t):
        """(e, de/dt, d2e/dt2) at times t."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.ramp == 0:
            return np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
        end = t > self.duration / 2
        s = np.clip(np.where(end, self.duration - t, t) / self.ramp, 0.0, 1.0)
        sign = np.where(end, -1.0, 1.0)
        e = s ** 3 * (10 - 15 * s + 6 * s ** 2)
        de = 30 * s ** 2 * (1 - s) ** 2 / self.ramp * sign
        dde = 60 * s * (1 - s) * (1 - 2 * s) / self.ramp ** 2
        return e, de, dde

    def __call__(self, t):
        """(q, qd, qdd) at times t, each of shape (len(t), n)."""
        q, qd, qdd = self.trajectory(t)
        e, de, dde = (x[:, None] for x in self.envelope(t))
        offset = q - self.trajectory.q0
        return (self.trajectory.q0 + e * offset, de * offset + e * qd,
                dde * offset + 2 * de * qd + e * qdd)

    def excess(self, limits: Limits) -> float:
        """The largest |qd| / velocity limit or |qdd| / acceleration limit over both ramps."""
        if self.ramp == 0:
            return 0.0
        grid = np.linspace(0, self.ramp, LIMIT_GRID + 1)
        _, qd, qdd = self(np.concatenate([grid, self.duration - grid]))
        return float(max(np.max(np.abs(qd) / limits.velocity), np.max(np.abs(qdd) / limits.acceleration)))


def ramp_from_rest(excitation: Excitation, periods: int, ramp: float | None = None) -> RampedTrajectory:
    """The excitation blended in from rest over `ramp` s (None: the shortest multiple of
    RAMP_STEP keeping the limits); IdentificationError for a ramp too short for the limits."""
    room = 1 - LIMIT_MARGIN / 2
    if ramp is not None:
        if not (math.isfinite(ramp) and ramp >= 0):
            raise IdentificationError(f"--ramp must be auto or a number of seconds >= 0, got {ramp!r}")
        ramped = RampedTrajectory(excitation.trajectory, float(ramp), periods)
        if ramped.excess(excitation.limits) > room:
            shortest = ramp_from_rest(excitation, periods).ramp
            raise IdentificationError(f"a ramp of {ramp:g} s from rest exceeds a velocity or acceleration "
                                      f"limit; {shortest:g} s keeps them (--ramp auto)")
        return ramped
    for k in range(1, int(MAX_RAMP / RAMP_STEP) + 1):
        ramped = RampedTrajectory(excitation.trajectory, k * RAMP_STEP, periods)
        if ramped.excess(excitation.limits) <= room:
            return ramped
    raise IdentificationError(f"no ramp up to {MAX_RAMP:g} s from rest keeps the velocity and acceleration "
                              "limits; give --ramp 0 to write the periodic trajectory alone")


def excitation_csv(model, excitation: Excitation, rate: float, periods: int,
                   ramp: RampedTrajectory | None = None) -> str:
    """t, q, qd, qdd sampled at `rate` Hz over `periods` periods (and the ramps of `ramp`; the
    samples then end exactly at its end, at rest), with the coefficients as comments."""
    tr = excitation.trajectory
    ramp = ramp or RampedTrajectory(tr, 0.0, periods)
    count = int(round(ramp.duration * rate))
    t = np.arange(count + 1) * (ramp.duration / count)
    q, qd, qdd = ramp(t)
    n = model.n
    lines = [f"# robot-codegen excite: Fourier trajectory for model {model.name!r}, period {tr.period!r} s, "
             f"{tr.a.shape[1]} harmonics, cond(Yb) = {excitation.condition:.6g}",
             "# q_i(t) = q0_i + sum_l a_il/(w l) sin(w l t) - b_il/(w l) cos(w l t), w = 2 pi / period"]
    if ramp.ramp:
        lines += [f"# from rest at q0 and back to rest: ramps of R = {ramp.ramp!r} s at both ends, "
                  f"{periods} period(s) between them (T = {ramp.duration!r} s):",
                  "# q(t) = q0 + e (q_F(t) - q0), e = 10 s^3 - 15 s^4 + 6 s^5, s = t / R, "
                  "(T - t) / R at the end, 1 between"]
    lines += ["# q0 = " + " ".join(repr(float(v)) for v in tr.q0)]
    lines += [f"# a{i + 1} = " + " ".join(repr(float(v)) for v in tr.a[i]) for i in range(n)]
    lines += [f"# b{i + 1} = " + " ".join(repr(float(v)) for v in tr.b[i]) for i in range(n)]
    lines.append(",".join(["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"qd{i}" for i in range(1, n + 1)]
                          + [f"qdd{i}" for i in range(1, n + 1)]))
    for k in range(len(t)):
        lines.append(",".join(repr(float(v)) for v in (t[k], *q[k], *qd[k], *qdd[k])))
    return "\n".join(lines) + "\n"


# -- identification ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Log:
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    tau: np.ndarray


def _data_lines(path, what: str, max_bytes: int) -> list[tuple[int, str]]:
    """(line number, text) of a CSV's rows that are neither blank nor # comments, read safely."""
    try:
        text = read_text(path, what=what, kind="CSV", max_bytes=max_bytes)
    except ModelError as exc:
        raise IdentificationError(str(exc)) from None
    return [(k + 1, l) for k, l in enumerate(text.splitlines()) if l.strip() and not l.lstrip().startswith("#")]


def read_log(path, model, max_bytes: int = 256 << 20) -> Log:
    """The log CSV at `path` (module docstring); IdentificationError for a bad one."""
    n, name = model.n, str(path)
    lines = _data_lines(path, "log file", max_bytes)
    if not lines:
        raise IdentificationError(f"log file {name!r} has no data rows")
    with_qd = ["t"] + [f"q{i}" for i in range(1, n + 1)] + [f"qd{i}" for i in range(1, n + 1)] \
        + [f"tau{i}" for i in range(1, n + 1)]
    without = with_qd[:n + 1] + with_qd[2 * n + 1:]
    first = [c.strip() for c in lines[0][1].split(",")]
    if not _numbers(first):
        if first not in (with_qd, without):
            raise IdentificationError(
                f"log file {name!r} has columns {','.join(first)}; expected {','.join(without)} "
                f"or {','.join(with_qd)} for this {n}-joint model")
        width, lines = len(first), lines[1:]
    else:
        width = len(first)
        if width not in (len(with_qd), len(without)):
            raise IdentificationError(f"log file {name!r} has {width} columns; a {n}-joint model needs "
                                      f"{len(without)} (t, q, tau) or {len(with_qd)} (t, q, qd, tau)")
    data = _table(lines, width, f"log file {name!r}")
    big = np.flatnonzero(np.abs(data[:, 1:]).max(axis=1) > MAX_MAGNITUDE) if len(data) else []
    if len(big):          # (their squares in the least squares would overflow)
        raise IdentificationError(f"log file {name!r} row {big[0] + 1} has a q, qd or tau beyond "
                                  f"+-{MAX_MAGNITUDE:g} (SI units)")
    qd = data[:, n + 1:2 * n + 1] if width == len(with_qd) else None
    return Log(data[:, 0], data[:, 1:n + 1], qd, data[:, -n:])


def _table(lines, width: int, what: str) -> np.ndarray:
    """The numbered data lines as a (rows, width) array of finite numbers whose first column,
    the time, increases uniformly."""
    rows = []
    for number, line in lines:
        cells = line.split(",")
        if len(cells) != width:
            raise IdentificationError(f"{what} line {number} has {len(cells)} columns, the others {width}")
        values = _numbers(cells)
        if values is None:
            raise IdentificationError(f"{what} line {number} has a value that is not a number")
        if not all(math.isfinite(v) for v in values):
            raise IdentificationError(f"{what} line {number} has a NaN or infinite value")
        rows.append(values)
    data = np.array(rows, dtype=float).reshape(len(rows), width)
    t = data[:, 0]
    if len(t) > 1:
        steps = np.diff(t)
        if not np.all(steps > 0):
            k = int(np.argmax(steps <= 0))
            raise IdentificationError(f"{what}: time does not increase at sample {k + 2} "
                                      f"(t = {t[k]!r} then {t[k + 1]!r})")
        if np.max(np.abs(steps - np.median(steps))) > SAMPLING_JITTER * np.median(steps):
            raise IdentificationError(f"{what} is not uniformly sampled (steps from "
                                      f"{steps.min():.3g} to {steps.max():.3g} s); resample it first")
    return data


def read_excitation(path, model, max_bytes: int = 256 << 20):
    """(t, q, qd, qdd) from an excite CSV (t, q1..qn, qd1..qdn, qdd1..qddn with that header)."""
    n, name = model.n, str(path)
    lines = _data_lines(path, "trajectory file", max_bytes)
    expected = ["t"] + [f"{v}{i}" for v in ("q", "qd", "qdd") for i in range(1, n + 1)]
    first = [c.strip() for c in lines[0][1].split(",")] if lines else []
    if first != expected:
        raise IdentificationError(f"trajectory file {name!r} has columns {','.join(first) or 'none'}; "
                                  f"expected {','.join(expected)} (robot-codegen excite's CSV for this "
                                  f"{n}-joint model)")
    data = _table(lines[1:], len(expected), f"trajectory file {name!r}")
    if len(data) < 2:
        raise IdentificationError(f"trajectory file {name!r} needs at least two rows of numbers")
    return data[:, 0], data[:, 1:n + 1], data[:, n + 1:2 * n + 1], data[:, 2 * n + 1:]


def log_csv(model, t, q, qd, tau, comments=()) -> str:
    """A log as identify reads it: t, q1..qn, qd1..qdn, tau1..taun, after '#' comment lines."""
    n = model.n
    head = ["t"] + [f"{v}{i}" for v in ("q", "qd", "tau") for i in range(1, n + 1)]
    lines = [f"# {c}" for c in comments] + [",".join(head)]
    lines += [",".join(repr(float(v)) for v in row) for row in np.column_stack([t, q, qd, tau])]
    return "\n".join(lines) + "\n"


def _numbers(cells):
    try:           # ASCII decimals, as every loader reads them
        return [parse_decimal(c) for c in cells]
    except ValueError:
        return None


def differentiate(log: Log, cutoff: float | None = None):
    """(t, q, qd, qdd, tau) on the samples the filter settles on (module docstring)."""
    from scipy.signal import butter, filtfilt
    if len(log.t) < 2:
        raise IdentificationError(f"the log has {len(log.t)} sample{'s' * (len(log.t) != 1)}: identification "
                                  "needs a trajectory logged over time")
    dt = float(np.median(np.diff(log.t)))
    rate = 1 / dt
    cutoff = min(MAX_CUTOFF, rate / 10) if cutoff is None else cutoff
    if not (math.isfinite(cutoff) and 0 < cutoff < rate / 2):
        raise IdentificationError(f"--cutoff must lie between 0 and half the sample rate ({rate / 2:.6g} Hz), "
                                  f"got {cutoff!r}")
    trim = int(math.ceil(TRIM_PERIODS * rate / cutoff))
    b, a = butter(FILTER_ORDER, cutoff / (rate / 2))
    pad = 3 * max(len(a), len(b))
    if len(log.t) <= 2 * trim + pad:
        raise IdentificationError(f"the log has {len(log.t)} samples; filtering at {cutoff:.3g} Hz needs "
                                  f"more than {2 * trim + pad} (or a higher --cutoff)")
    smooth = lambda x: filtfilt(b, a, x, axis=0)
    if log.qd is None:
        qd = np.gradient(smooth(log.q), log.t, axis=0, edge_order=2)
    else:
        qd = smooth(log.qd)
    qdd = np.gradient(qd, log.t, axis=0, edge_order=2)
    keep = slice(trim, len(log.t) - trim)
    return log.t[keep], smooth(log.q)[keep], qd[keep], qdd[keep], log.tau[keep]


@dataclass
class Identified:
    names: tuple[str, ...]
    values: np.ndarray
    covariance: np.ndarray          # of the estimate, b x b
    residual_rms: np.ndarray        # per joint, N m
    condition: float                # cond(Yb) stacked over the samples used
    samples: int

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.diag(self.covariance))

    @property
    def relative_std(self) -> np.ndarray:
        """% of |value| (inf for a value of 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.values != 0, 100 * self.std / np.abs(self.values), np.inf)

    def poorly_excited(self) -> list[str]:
        return [n for n, r in zip(self.names, self.relative_std) if r > POORLY_EXCITED]


def least_squares(model, q, qd, qdd, tau) -> Identified:
    """Weighted least squares of tau = Yb theta_b over the samples (module docstring)."""
    basis = base_parameters(model)
    n, b, N = model.n, basis.b, len(q)
    if N * n <= b:
        raise IdentificationError(f"{N} samples of {n} joints give {N * n} equations, too few for "
                                  f"{b} base parameters: log a longer trajectory")
    _check_motion(qd, qdd)
    W = stacked_base_regressor(model, q, qd, qdd)
    y = np.asarray(tau, dtype=float).reshape(-1)
    norms = np.linalg.norm(W, axis=0)
    _, s, vt = np.linalg.svd(W / np.where(norms > 0, norms, 1.0), full_matrices=False)
    sv = np.linalg.svd(W, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if norms.min() == 0 or s[-1] < RANK_TOLERANCE * s[0] or not cond <= MAX_CONDITION:
        weakest = basis.names[int(np.argmax(np.abs(vt[-1])))]
        raise IdentificationError(
            f"the trajectory does not excite every base parameter (Yb stacked over {N} samples has "
            f"cond {cond:.3g}, more than {MAX_CONDITION:g}; {weakest} is the least determined): move "
            "every joint, e.g. along a trajectory from robot-codegen excite")
    theta = np.linalg.lstsq(W, y, rcond=None)[0]
    joint = (y - W @ theta).reshape(N, n)
    sigma = np.sqrt(np.mean(joint ** 2, axis=0))
    # an exact fit (tau = 0 throughout, or noise-free torques) has nothing to weight by
    sigma = np.maximum(sigma, 1e-12 * float(sigma.max())) if sigma.max() > 0 else np.ones(n)
    weights = np.tile(1 / sigma, N)
    Ww, yw = W * weights[:, None], y * weights
    theta = np.linalg.lstsq(Ww, yw, rcond=None)[0]
    residual = yw - Ww @ theta
    s2 = float(residual @ residual) / (N * n - b)
    covariance = s2 * np.linalg.inv(Ww.T @ Ww)
    rms = np.sqrt(np.mean((y - W @ theta).reshape(N, n) ** 2, axis=0))
    return Identified(basis.names, theta, covariance, rms, cond, N)


def _check_motion(qd, qdd):
    """Refuse a joint whose measured velocity or acceleration barely changes (see MIN_VELOCITY_SPAN)."""
    for what, x, least in (("velocity", qd, MIN_VELOCITY_SPAN), ("acceleration", qdd, MIN_ACCELERATION_SPAN)):
        span = np.ptp(np.asarray(x, dtype=float), axis=0)
        if span.size and not span.min() >= least:
            k = int(np.argmin(span))
            raise IdentificationError(
                f"the trajectory does not excite every base parameter: joint {k + 1}'s {what} spans "
                f"{span[k]:.3g}, less than {least:g} (SI units): move every joint, e.g. along a "
                "trajectory from robot-codegen excite")


def identify(model, log: Log, cutoff: float | None = None) -> Identified:
    with single_threaded(), _numerics("identify", "the log"):
        progress.phase(f"identify: filtering and differentiating {len(log.t)} samples")
        samples = differentiate(log, cutoff)[1:]
        progress.phase(f"identify: weighted least squares over {len(samples[0])} samples")
        result = least_squares(model, *samples)
    if not (np.all(np.isfinite(result.values)) and np.all(np.isfinite(result.covariance))):
        raise IdentificationError("identify: the least squares gave values that are not finite: check "
                                  "the log's units and magnitudes")
    return result


@contextlib.contextmanager
def _numerics(command: str, what: str):
    """A numeric failure inside (an SVD that does not converge, a float conversion of inf) as
    one IdentificationError, not a traceback."""
    try:
        yield
    except (np.linalg.LinAlgError, FloatingPointError, OverflowError, ValueError) as exc:
        if isinstance(exc, IdentificationError):
            raise
        raise IdentificationError(f"{command}: the numerics failed on {what} ({exc}): check its magnitudes "
                                  "(SI units)") from None


def identified_toml(model, result: Identified, source: str) -> str:
    """The base parameters as `generate --params base --base-params` reads them, with a C
    initializer for <prefix>_params."""
    c_values = ", ".join(repr(float(v)) for v in result.values)
    lines = [f"# robot-codegen identify: base parameters of model {model.name!r} from {_toml_string(str(source))}",
             f"# ({result.samples} samples, cond(Yb) = {result.condition:.6g}; residual RMS per joint "
             + ", ".join(f"{r:.4g}" for r in result.residual_rms) + ")",
             f"# robot-codegen generate --params base --base-params <this file> bakes them in as defaults",
             "# (for this model only: model_sha256 is checked);",
             f"# at run time: {model.name}_params p = {{ {{ {c_values} }} }};",
             f"model = {_toml_string(model.name)}",
             f"model_sha256 = {_toml_string(model.digest())}",
             "names = [" + ", ".join(_toml_string(n) for n in result.names) + "]",
             "base = [" + ", ".join(repr(float(v)) for v in result.values) + "]",
             "std = [" + ", ".join(repr(float(v)) for v in result.std) + "]",
             "residual_rms = [" + ", ".join(repr(float(v)) for v in result.residual_rms) + "]"]
    return "\n".join(lines) + "\n"


def _toml_string(text: str) -> str:
    """A TOML basic string: control characters (a newline in a log's path) as \\uXXXX, which TOML
    allows nowhere else, and a lone surrogate (an undecodable file name) as U+FFFD."""
    def escape(match):
        c = match.group()
        return "\\" + c if c in '\\"' else f"\\u{0xFFFD if 0xD800 <= ord(c) <= 0xDFFF else ord(c):04X}"
    return '"' + re.sub(r'[\\"\x00-\x1f\x7f\ud800-\udfff]', escape, text) + '"'


def read_base_parameters(path, model) -> tuple[float, ...]:
    """The `base` values of an identify output file, checked against `model`'s base parameters."""
    try:
        data = tomllib.loads(read_text(path, what="base parameter file"))
    except ModelError as exc:
        raise IdentificationError(str(exc)) from None
    except tomllib.TOMLDecodeError as exc:
        raise IdentificationError(f"base parameter file {str(path)!r} is not valid TOML: {exc}") from None
    except ValueError as exc:        # an integer beyond Python's 4300 digits for int()
        raise IdentificationError(f"base parameter file {str(path)!r} cannot be read as TOML: {exc}") from None
    names = base_parameters(model).names
    if not isinstance(data.get("names", []), list) or list(data.get("names", [])) != list(names):
        raise IdentificationError(f"base parameter file {str(path)!r} names other base parameters than "
                                  f"this model's ({', '.join(names[:3])}, ...): identify with this model")
    identified_for = data.get("model_sha256")
    if identified_for is None:      # written before the digest was: the name must match at least
        if data.get("model") != model.name:
            raise IdentificationError(f"base parameter file {str(path)!r} was identified for model "
                                      f"{data.get('model')!r}, not {model.name!r}: identify with this model")
    elif identified_for != model.digest():
        raise IdentificationError(f"base parameter file {str(path)!r} was identified for another model "
                                  f"({data.get('model')!r}, sha256 {str(identified_for)[:12]}...) than "
                                  f"{model.name!r} (sha256 {model.digest()[:12]}...): identify with this model")
    values = data.get("base")
    if not isinstance(values, list) or len(values) != len(names) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
        raise IdentificationError(f"base parameter file {str(path)!r} needs `base`, {len(names)} finite numbers")
    return tuple(float(v) for v in values)


def nominal_values(model) -> np.ndarray:
    """The model file's base parameters, K theta of its standard parameters."""
    return base_parameters(model).values(standard_values(model))


def report(result: Identified, nominal=None) -> str:
    """Each base parameter with its standard deviation, the flags, the residuals; with
    `nominal` (nominal_values) also the model's value and (identified - nominal) / std dev."""
    lines = [f"{'parameter':<10}{'value':>16}{'std dev':>14}{'rel %':>10}"
             + (f"{'nominal':>16}{'diff/sigma':>12}" if nominal is not None else "")]
    nominal = [None] * len(result.names) if nominal is None else nominal
    for name, v, s, r, v0 in zip(result.names, result.values, result.std, result.relative_std, nominal):
        flag = "  poorly excited" if r > POORLY_EXCITED else ""
        rel = f"{r:.3g}" if math.isfinite(r) else "inf"
        beside = "" if v0 is None else f"{v0:>16.8g}{(v - v0) / s if s > 0 else math.inf:>12.3g}"
        lines.append(f"{name:<10}{v:>16.8g}{s:>14.3g}{rel:>10}{beside}{flag}")
    lines.append(f"{result.samples} samples, cond(Yb) = {result.condition:.4g}; residual RMS per joint: "
                 + ", ".join(f"{r:.4g}" for r in result.residual_rms))
    poor = result.poorly_excited()
    if poor:
        lines.append(f"{len(poor)} parameter(s) above {POORLY_EXCITED:g} % relative deviation: "
                     f"{', '.join(poor)} (excite them more, or their true value is near 0)")
    if nominal[0] is not None:
        lines.append("nominal: the model file's base parameters (K theta); diff/sigma beyond about 3 "
                     "says the robot differs from its model there (or the log is off)")
    return "\n".join(lines)
