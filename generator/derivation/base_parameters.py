"""The base parameters: the combinations of the standard parameters that the torques determine.

tau = Y theta, but some columns of Y are combinations of others for every (q, qd, qdd) (a
link's mass acts only through its parent's first moment and inertia, the first link's
armature only with its inertia, ...), so only theta_b = K theta is identifiable, with
tau = Y_b theta_b and Y_b the independent columns of Y.

Method (once at generation time, numerically): Y is evaluated on random states from the
derivation's own program (generator.derivation.numeric_tape; a joint's quaternion drawn in a
box and scaled to unit length), stacked into W (rows = states x velocity coordinates),
and its columns, scaled to unit norm, are taken one by one in a fixed order of preference,
each kept if it is not in the span of those kept before (modified Gram-Schmidt, residual
above INDEPENDENCE_TOLERANCE). That is a QR factorisation of W with the column order chosen
instead of pivoted, so that the kept set is Khalil and Gautier's: for each link its mass, its
first moment along the joint axis and one inertia entry normal to the axis (YY for a z axis)
are taken last, being the parts that ride on the parent link, and joint parameters come after
the rigid-body ones. With S the kept columns and D the others, W_D = W_S beta (from the same
factorisation: R beta = Q^T W_D), so theta_b = theta_S + beta theta_D: K = [I | beta] in
theta's order. W and the factorisation are in long double, so that beta is exact to the
double it is stored in.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from .dynamics import dynamics_for, input_symbols
from .regressor import regressor_columns
from ..model.standard_parameters import StandardParameter, standard_parameters, standard_values
from .tape import Tape
from ..model.joint_types import joint_type
from .numeric_tape import numpy_function
from .. import progress

# A column whose scaled residual against the kept ones is below this is a combination of them.
# Exact dependencies leave ~1e-15; geometry a real robot has gives residuals far above 1e-9.
INDEPENDENCE_TOLERANCE = 1e-9
# A column this much smaller than the largest is zero but for rounding (e.g. the Panda's MZ2,
# 2.5e-15 against 40: the first moment along an axis normal to gravity's), not a parameter.
ZERO_COLUMN = 1e-12
# |beta| (scaled columns) below this is rounding, not a dependency.
BETA_ZERO = 1e-10
SEED = 20240611
STATE_RANGES = {"q": math.pi, "qd": 3.0, "qdd": 10.0}


@dataclass(frozen=True)
class BaseParameters:
    standard: tuple[StandardParameter, ...]
    independent: tuple[int, ...]       # theta index of each base parameter
    names: tuple[str, ...]
    K: np.ndarray                      # b x p: theta_b = K theta
    samples: int                       # random states stacked

    @property
    def b(self) -> int:
        return len(self.independent)

    @property
    def p(self) -> int:
        return len(self.standard)

    def values(self, theta) -> np.ndarray:
        return self.K @ np.asarray(theta, dtype=float)

    def star(self, base_values) -> list:
        """The standard sequence with the base parameters at their kept slots and 0 elsewhere:
        the same torques as any theta with K theta = base_values."""
        out = [sp.S.Zero] * self.p
        for k, v in zip(self.independent, base_values):
            out[k] = v
        return out

    def expression(self, j: int) -> str:
        """theta_b[j] as a sum of standard parameters with numeric coefficients."""
        terms = []
        for k in np.flatnonzero(self.K[j]):
            c, name = float(self.K[j, k]), self.standard[k].name
            if abs(c - 1) <= 1e-12:
                terms.append(("+", name))
            elif abs(c + 1) <= 1e-12:
                terms.append(("-", name))
            else:
                terms.append(("-" if c < 0 else "+", f"{abs(c):.12g} {name}"))
        text = " ".join(f"{s} {t}" for s, t in terms)
        return text[2:] if text.startswith("+ ") else "-" + text[1:]

    def markdown(self, model) -> str:
        theta = standard_values(model)
        lines = [f"# Parameters of {model.name}", "",
                 f"Standard parameters theta ({self.p}; regressor Y is n x {self.p}, tau = Y theta):", "",
                 "| k | name | link | meaning | unit | model value |", "| ---: | --- | ---: | --- | --- | ---: |"]
        lines += [f"| {k} | {s.name} | {s.link + 1} | {s.meaning} | {s.unit} | {theta[k]:.12g} |"
                  for k, s in enumerate(self.standard)]
        lines += ["", f"Base parameters theta_b = K theta ({self.b}; base regressor Y_b is n x {self.b}, "
                  "tau = Y_b theta_b):", "", "| j | name | = | model value |", "| ---: | --- | --- | ---: |"]
        values = self.values(theta)
        lines += [f"| {j} | {name} | {self.expression(j)} | {values[j]:.12g} |"
                  for j, name in enumerate(self.names)]
        return "\n".join(lines) + "\n"

    def csv(self, model) -> str:
        """One row per base parameter: index, name, model value, expression, then K's row."""
        values = self.values(standard_values(model))
        head = ["index", "name", "value", "expression"] + [s.name for s in self.standard]
        rows = [",".join(head)]
        for j, name in enumerate(self.names):
            rows.append(",".join([str(j), name, repr(float(values[j])), f'"{self.expression(j)}"']
                                 + [repr(float(x)) for x in self.K[j]]))
        return "\n".join(rows) + "\n"


def geometry(model):
    """Everything of `model` the base parameters depend on besides its inertial parameters: two
    models with equal geometry share K (and a base-parameter build)."""
    return (model.face, tuple((j.type, j.origin, j.axis, j.coulomb_smoothing) for j in model.joints),
            model.tip, model.gravity)


def _clean(x: float) -> float:
    """x, or the 12-digit decimal within 4 ulps of it: a coefficient that is a product of
    decimal geometry (0.425^2 = 0.18062499999999998 in doubles) is written as that decimal,
    the same in the tables on every machine."""
    short = float(f"{x:.12g}")
    return short if abs(short - x) <= 4 * np.finfo(float).eps * abs(x) else float(x)


def standard_csv(model) -> str:
    """The standard parameters: index, name, link, meaning, unit, the model's value."""
    rows = ["index,name,link,meaning,unit,value"]
    for k, (s, v) in enumerate(zip(standard_parameters(model), standard_values(model))):
        rows.append(f'{k},{s.name},{s.link + 1},"{s.meaning}",{s.unit},{float(v)!r}')
    return "\n".join(rows) + "\n"


def _preference(model) -> list[int]:
    """theta's indices in the order the basis takes them (the module docstring)."""
    standard = standard_parameters(model)
    last = set()
    for k, s in enumerate(standard):
        joint = model.joints[s.link]
        moved = set(joint_type(joint).rides_on_parent[int(np.argmax(np.abs(joint.axis)))])
        if s.kind in moved:
            last.add(k)
    joint_kinds = {"IA", "FV", "FC"}
    rigid = [k for k, s in enumerate(standard) if k not in last and s.kind not in joint_kinds]
    joints = [k for k, s in enumerate(standard) if s.kind in joint_kinds]
    return rigid + joints + sorted(last)


@lru_cache(maxsize=16)
def regressor_function(model, columns: tuple[int, ...] | None = None, dtype=np.float64):
    """Y(q, qd, qdd) of `model` (only the given columns, e.g. the base ones) as a numpy
    function in `dtype`: arrays of shape (samples, nq), (samples, nv) in, (samples, nv,
    columns) out."""
    n = model.nv
    q, qd, qdd = input_symbols("q", model.nq), input_symbols("qd", n), input_symbols("qdd", n)
    tape = Tape()
    progress.phase(f"deriving the regressor of {model.name} ({model.n} joints"
                   + (f", its {len(columns)} base columns)" if columns is not None else ")"))
    every = regressor_columns(lambda th: dynamics_for(model, tape, th, q, qd, qdd), model, tape, q, qd, qdd)
    chosen = list(range(len(every))) if columns is None else list(columns)
    program = numpy_function(tape, ("q", "qd", "qdd"), [every[k][i] for i in range(n) for k in chosen], dtype)

    def Y(q, qd, qdd):
        out = program(*(np.atleast_2d(np.asarray(x, dtype=dtype)).T for x in (q, qd, qdd)))
        return np.transpose(out.reshape(n, len(chosen), -1), (2, 0, 1))
    return Y


def random_states(model, count: int, rng) -> list:
    """(q, qd, qdd), `count` rows each, uniform in STATE_RANGES; each quaternion (the last four
    entries of a joint with nq = nv + 1) scaled to unit length."""
    q, qd, qdd = (rng.uniform(-r, r, (count, size)) for r, size in
                  zip(STATE_RANGES.values(), (model.nq, model.nv, model.nv)))
    for j, at in zip(model.joints, model.idx_q):
        kind = joint_type(j)
        if kind.nq > kind.nv:
            block = q[:, at + kind.nq - 4:at + kind.nq]
            block /= np.linalg.norm(block, axis=1, keepdims=True)
    return [q, qd, qdd]


def regressor_samples(model, count: int, seed: int = SEED, dtype=np.float64):
    """W: Y stacked over `count` random states, rows state-major, (count nv) x p."""
    states = random_states(model, count, np.random.default_rng(seed))
    return regressor_function(model, None, dtype)(*states).reshape(count * model.nv, -1)


@lru_cache(maxsize=64)
def base_parameters(model) -> BaseParameters:
    """The base parameters of `model` (cached per model). W and its factorisation are in long
    double where the platform has it, so that K is exact to the double it is written in (in
    double, the coefficients of a random 7-link arm came out 9e-14 off)."""
    standard = tuple(standard_parameters(model))
    p = len(standard)
    samples = 20 + math.ceil(4 * p / model.nv)
    progress.phase(f"finding the base parameters of {model.name} ({p} standard ones, {samples} random states)")
    W = regressor_samples(model, samples, dtype=np.longdouble)
    norms = np.sqrt(np.sum(W * W, axis=0))
    scale = np.where(norms > 0, norms, 1)
    Ws = W / scale
    kept, basis, R, coefficients = [], [], [], {}
    for k in _preference(model):
        if norms[k] <= ZERO_COLUMN * norms.max():
            continue
        r, c = Ws[:, k].copy(), np.zeros(len(basis), dtype=W.dtype)
        for _ in range(2):                    # twice: Gram-Schmidt keeps its orthogonality then
            for j, e in enumerate(basis):
                d = e @ r
                c[j] += d
                r -= d * e
        size = np.sqrt(r @ r)
        if size > INDEPENDENCE_TOLERANCE:
            kept.append(k)
            basis.append(r / size)
            R.append(np.append(c, size))
        else:
            coefficients[k] = c
    # column k of Ws = basis . coefficients[k] = (Ws of the kept ones) . beta: R beta = c
    Rm = np.zeros((len(kept), len(kept)), dtype=W.dtype)
    for j, column in enumerate(R):
        Rm[:len(column), j] = column
    K = np.zeros((len(kept), p))
    order = sorted(range(len(kept)), key=lambda j: kept[j])      # theta's order
    for j in range(len(kept)):
        K[order.index(j), kept[j]] = 1.0
    for k, c in coefficients.items():
        beta = _back_substitute(Rm, np.append(c, np.zeros(len(kept) - len(c), dtype=W.dtype)))
        for j, x in enumerate(beta):
            if abs(x) > BETA_ZERO:
                K[order.index(j), k] = _clean(float(x * scale[k] / scale[kept[j]]))
    kept = sorted(kept)
    names = []
    for j, k in enumerate(kept):
        s = standard[k]
        regrouped = np.count_nonzero(K[j]) > 1
        names.append(f"{s.kind}R{s.link + 1}" if regrouped else s.name)
    K.setflags(write=False)
    return BaseParameters(standard, tuple(kept), tuple(names), K, samples)


def _back_substitute(R, c):
    """x with R x = c, R upper triangular (numpy's solvers stop at double)."""
    x = np.zeros(len(c), dtype=R.dtype)
    for i in reversed(range(len(c))):
        x[i] = (c[i] - R[i, i + 1:] @ x[i + 1:]) / R[i, i]
    return x
