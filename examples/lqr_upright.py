#!/usr/bin/env python3
"""LQR stabilisation of the 3-link planar arm standing upright, from the generated C.

    python examples/lqr_upright.py [--out build/examples] [--duration 5] [--step 0.01]

1. Generates and compiles the paper's uniform 3-link arm (1 m, 2 kg rods, gravity along -y).
2. Linearises one RK4 step (tau held over the step, as a discrete controller applies it) at the
   upright equilibrium q = (pi/2, 0, 0), qd = 0, tau = G(q), with <prefix>_rk4_step_linearized:
   x+ = x* + A (x - x*) + B (tau - tau*), x = (q, qd).
3. Computes the LQR gain K from scipy's discrete Riccati solver, and again from A, B taken by
   central finite differences of <prefix>_rk4_step: the two gains agree to the differences' error.
4. Simulates the closed loop tau = tau* - K (x - x*) from a perturbed start with the generated
   RK4 and plots the joint angles converging to upright (<out>/lqr_upright.png).

run(...) does all of it and returns the numbers (tests/system/test_lqr_example.py calls it).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from generator.runtime.library import compile_model  # noqa: E402
from generator.model.planar import uniform_model  # noqa: E402

UPRIGHT = np.array([math.pi / 2, 0.0, 0.0])          # link 1 along +y, the others in line
PERTURBATION = np.array([0.15, -0.2, 0.25])          # rad, the start's offset from upright
Q_WEIGHTS = np.concatenate([np.full(3, 10.0), np.full(3, 1.0)])     # angles, velocities
R_WEIGHT = 0.1                                       # per joint torque


@dataclass
class Result:
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray                  # LQR gain from the generated linearisation
    K_fd: np.ndarray               # ... and from finite differences of rk4_step
    gain_difference: float         # max |K - K_fd| / max |K|
    t: np.ndarray
    q: np.ndarray                  # closed-loop joint angles, one row per step
    qd: np.ndarray
    tau: np.ndarray
    spectral_radius: float         # of the closed-loop A - B K (< 1: stable)
    open_loop_radius: float        # of A (> 1: upright is unstable without control)
    plot: Path | None


def lqr_gain(A, B, Q, R):
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def rk4_step(arm, h, q, qd, tau):
    """The generated <prefix>_rk4_step from (q, qd) with tau held constant: (q+, qd+)."""
    _, qs, qds = arm.simulate(h, h, lambda t, q_, qd_: tau, q, qd)
    return qs[1], qds[1]


def finite_difference_linearisation(arm, h, q, qd, tau, step=1e-5):
    n = arm.n
    x = np.concatenate([q, qd])

    def f(x, u):
        return np.concatenate(rk4_step(arm, h, x[:n], x[n:], u))

    A = np.column_stack([(f(x + step * e, tau) - f(x - step * e, tau)) / (2 * step) for e in np.eye(2 * n)])
    B = np.column_stack([(f(x, tau + step * e) - f(x, tau - step * e)) / (2 * step) for e in np.eye(n)])
    return A, B


def run(out_dir, duration: float = 5.0, step: float = 0.01, plot: bool = True) -> Result:
    out_dir = Path(out_dir)
    model = uniform_model(3)
    arm = compile_model(model, out_dir / "c")
    n, zero = model.n, np.zeros(model.n)
    tau_eq = arm.gravity(UPRIGHT)                    # holds the arm up: qdd = 0 there
    q_next, qd_next, A, B = arm.rk4_step_linearized(0.0, step, UPRIGHT, zero, tau_eq)
    assert np.allclose(q_next, UPRIGHT) and np.allclose(qd_next, 0.0), "not an equilibrium"
    Q, R = np.diag(Q_WEIGHTS), R_WEIGHT * np.eye(n)
    K = lqr_gain(A, B, Q, R)
    K_fd = lqr_gain(*finite_difference_linearisation(arm, step, UPRIGHT, zero, tau_eq), Q, R)

    steps = int(round(duration / step))
    q, qd = UPRIGHT + PERTURBATION, zero.copy()
    qs, qds, taus = [q], [qd], []
    for _ in range(steps):
        tau = tau_eq - K @ np.concatenate([q - UPRIGHT, qd])
        q, qd = rk4_step(arm, step, q, qd, tau)
        qs.append(q)
        qds.append(qd)
        taus.append(tau)
    t = np.arange(steps + 1) * step
    result = Result(A, B, K, K_fd, float(np.max(np.abs(K - K_fd)) / np.max(np.abs(K))), t,
                    np.array(qs), np.array(qds), np.array(taus),
                    float(np.max(np.abs(np.linalg.eigvals(A - B @ K)))),
                    float(np.max(np.abs(np.linalg.eigvals(A)))), None)
    if plot:
        result.plot = plot_angles(result, out_dir / "lqr_upright.png")
    return result


def plot_angles(result: Result, path: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in range(result.q.shape[1]):
        ax.plot(result.t, result.q[:, i] - UPRIGHT[i], label=f"q{i + 1} - q{i + 1}*")
    ax.axhline(0.0, color="black", linewidth=0.5)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("joint angle from upright (rad)")
    ax.set_title("3-link arm upright, LQR on the generated RK4 linearisation")
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "build" / "examples"), help="build and plot directory")
    p.add_argument("--duration", type=float, default=5.0, help="closed-loop simulation, s")
    p.add_argument("--step", type=float, default=0.01, help="control period and RK4 step, s")
    args = p.parse_args(argv)
    r = run(args.out, args.duration, args.step)
    np.set_printoptions(precision=3, suppress=True, linewidth=120)
    print(f"LQR gain K (3 x 6) from rk4_step_linearized:\n{r.K}")
    print(f"same from finite differences of rk4_step: max |K - K_fd| / max |K| = {r.gain_difference:.1e}")
    print(f"spectral radius open loop {r.open_loop_radius:.4f}, closed loop {r.spectral_radius:.4f}; |q - q*| from {np.max(np.abs(r.q[0] - UPRIGHT)):.3f} "
          f"to {np.max(np.abs(r.q[-1] - UPRIGHT)):.1e} rad in {r.t[-1]:g} s")
    print(f"plot: {r.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
