"""examples/lqr_upright.py: LQR on the generated RK4 linearisation holds the 3-link arm up."""
from __future__ import annotations

import sys

import numpy as np

from conftest import ROOT

sys.path.insert(0, str(ROOT / "examples"))

import lqr_upright  # noqa: E402


def test_lqr_stabilises_the_upright_arm(tmp_path):
    r = lqr_upright.run(tmp_path, duration=4.0)
    # upright is unstable by itself, and the gain from the generated A, B stabilises it
    assert r.open_loop_radius > 1.0 > r.spectral_radius
    error = np.max(np.abs(r.q - lqr_upright.UPRIGHT), axis=1)
    assert error[0] == np.max(np.abs(lqr_upright.PERTURBATION))
    assert error[-1] < 1e-3 * error[0] and np.max(np.abs(r.qd[-1])) < 1e-3
    # settles: from 1 s on the error only shrinks
    later = error[int(1.0 / 0.01):]
    assert np.all(np.diff(later) <= 1e-12)
    # the same gain from finite-difference A, B (the Riccati solution amplifies their ~1e-10 error)
    assert r.gain_difference < 1e-6
    assert r.plot is not None and r.plot.read_bytes().startswith(b"\x89PNG")


def test_linearisation_matches_finite_differences(tmp_path):
    r = lqr_upright.run(tmp_path, duration=0.0, plot=False)
    arm = lqr_upright.compile_model(lqr_upright.uniform_model(3), tmp_path / "c")
    A, B = lqr_upright.finite_difference_linearisation(arm, 0.01, lqr_upright.UPRIGHT, np.zeros(3),
                                                      arm.gravity(lqr_upright.UPRIGHT))
    assert np.max(np.abs(r.A - A)) < 1e-8 and np.max(np.abs(r.B - B)) < 1e-8
