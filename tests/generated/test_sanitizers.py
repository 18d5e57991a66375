"""The generated C built with -fsanitize=address,undefined: the paper case and a reference
comparison run without a single sanitizer report (any report aborts the program)."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

from conftest import C_DRIVERS, random_model, random_states, rel_err, with_joint_models
from generator.runtime.build import compile_c
from generator.verification.engines import PinocchioArm
from generator.model.planar import uniform_model
from generator.verification.paper_case import PAPER
from generator.emission.render import generate

pytestmark = pytest.mark.slow

SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g")
DRIVER = C_DRIVERS / "reference_driver.c"


def test_paper_case_under_sanitizers(tmp_path):
    paths = generate(uniform_model(7)).write(tmp_path)
    exe = compile_c([p for p in paths if p.suffix == ".c"], tmp_path / "sim", optimise="-O1",
                    extra_flags=SANITIZE)
    run = subprocess.run([str(exe), "--csv", str(tmp_path / "case.csv")], capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    csv = np.loadtxt(tmp_path / "case.csv", delimiter=",", skiprows=2)   # stamp, header
    _, q, _ = PinocchioArm(uniform_model(7)).simulate(PAPER.duration, PAPER.step, PAPER.torque(),
                                                      np.zeros(7), np.zeros(7))
    assert np.abs(csv[:, 1:8] - q).max() < 1e-10


@pytest.mark.parametrize("model", [uniform_model(7), with_joint_models(random_model(4, seed=8), 3, True)],
                         ids=lambda m: m.name)
def test_reference_comparison_under_sanitizers(tmp_path, model):
    n = model.n
    paths = generate(model).write(tmp_path)
    source = next(p for p in paths if p.name == f"{model.name}.c")
    exe = compile_c([source, DRIVER], tmp_path / "driver", optimise="-O1",
                    extra_flags=(*SANITIZE, f"-DPREFIX={model.name}", f"-DNDOF={n}",
                                 "-include", f"{model.name}.h"))
    ref = PinocchioArm(model)
    states = list(random_states(n, 200, seed=5))
    taus = [ref.inverse_dynamics(q, qd, qdd) for q, qd, qdd in states]
    text = "\n".join(" ".join(repr(float(v)) for v in (*q, *qd, *qdd, *tau))
                     for (q, qd, qdd), tau in zip(states, taus)) + "\n"
    run = subprocess.run([str(exe)], input=text, capture_output=True, text=True)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    rows = [np.array(line.split(), dtype=float) for line in run.stdout.splitlines()]
    assert len(rows) == len(states)
    for row, (q, qd, qdd), tau in zip(rows, states, taus):
        H, c, G, tau_c = row[:n * n].reshape(n, n), row[n * n:n * n + n], row[n * n + n:n * n + 2 * n], \
            row[n * n + 2 * n:n * n + 3 * n]
        status, qdd_c = row[n * n + 3 * n], row[n * n + 3 * n + 1:]
        assert rel_err(H, ref.mass_matrix(q)) <= 1e-12
        assert rel_err(c, ref.coriolis(q, qd)) <= 1e-12
        assert rel_err(G, ref.gravity(q)) <= 1e-12
        assert rel_err(tau_c, tau) <= 1e-12
        assert status == 0
        assert rel_err(qdd_c, qdd) <= 1e-12 * np.linalg.cond(ref.mass_matrix(q))
