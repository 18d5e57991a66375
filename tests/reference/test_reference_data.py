"""The generated C against the stored reference data in tests/data, and the data's provenance.

tests/data is written by ``make reference-data`` (robot-codegen reference-data) from
Pinocchio and MuJoCo only; these tests check the generated C against it, and that the files
are exactly what the engines give today (so they cannot have come from the code under test).
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

from generator.verification import reference_data as rd
from generator.verification.compare import (DEFAULT_FD_COND_FACTOR, EPS, build_harness, errors, fd_tolerance,
                               natural_scales, read_trajectory_csv, run_harness)
from generator.model.planar import uniform_model
from conftest import DATA
from generator.model.planar_loader import as_chain

RTOL = 1e-12
CASES = [(kind, n) for kind in rd.KINDS for n in rd.SIZES]


def load_states(kind, n):
    with np.load(DATA / rd.state_file(kind, n), allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


@pytest.mark.parametrize("kind, n", CASES, ids=[f"{k}{n}" for k, n in CASES])
def test_generated_c_matches_stored_states(compiled, kind, n):
    data = load_states(kind, n)
    model = as_chain(rd.model_from_arrays(data, f"ref_{kind}{n}"))
    meta = json.loads(data["meta"].item())
    assert meta["n"] == n and meta["kind"] == kind and "Pinocchio" in meta["values_from"]
    arm = compiled(model)
    worst = {}
    for s in range(data["q"].shape[0]):
        q, qd, qdd, tau = data["q"][s], data["qd"][s], data["qdd"][s], data["tau"][s]
        H = data["H"][s]
        scales = natural_scales(model, H, qd, qdd, tau)
        ours = {"H": arm.mass_matrix(q), "Cqd": arm.coriolis(q, qd), "G": arm.gravity(q),
                "ID": arm.inverse_dynamics(q, qd, qdd), "FD": arm.forward_dynamics(q, qd, tau)}
        kinds = {"H": "inertia", "Cqd": "velocity", "G": "gravity", "ID": "torque", "FD": "forward"}
        for key, value in ours.items():
            rel = errors(value, data[key][s], scales[kinds[key]])[1]
            tol = fd_tolerance(RTOL, np.linalg.cond(H), "double", DEFAULT_FD_COND_FACTOR) \
                if key == "FD" else RTOL
            worst[key] = max(worst.get(key, 0.0), rel / tol)
    assert max(worst.values()) <= 1.0, worst


@pytest.fixture(scope="module")
def paper_case(tmp_path_factory):
    """The generated harness's paper case, sampled every 10 ms like the stored files."""
    out = tmp_path_factory.mktemp("ref_paper_case")
    exe = build_harness(uniform_model(7), out)
    t, q, qd = run_harness(exe, out / "case.csv", 7)
    every = rd.SAMPLE_EVERY
    return t[::every], q[::every], qd[::every]


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_harness_matches_stored_paper_case(paper_case, engine):
    t, q, qd = paper_case
    t_ref, q_ref, qd_ref = read_trajectory_csv(DATA / rd.TRAJ_FILES[engine], 7)
    assert t_ref.shape == (101,)
    np.testing.assert_allclose(np.diff(t_ref), 0.01, rtol=0, atol=1e-12)     # every 10 ms
    assert np.max(np.abs(t - t_ref)) <= 1e-12
    assert np.max(np.abs(q - q_ref)) <= 1e-10
    assert np.max(np.abs(qd - qd_ref)) <= 1e-9
    assert q_ref[-1][0] < -1.0                 # the arm sags, as in the paper


def test_stored_data_is_what_the_engines_give_and_no_generated_code_is_loaded():
    """--check recomputes every file from Pinocchio/MuJoCo; the code under test is never imported."""
    code = (
        "import sys\n"
        "from generator.verification import reference_data as rd\n"
        "problems = rd.check()\n"
        "assert not problems, problems\n"
        "banned = ['generator.runtime.compiled', 'generator.emission.render', 'generator.emission.c_functions',\n"
        "          'generator.emission.c_printer', 'generator.derivation', 'generator.derivation.tape',\n"
        "          'generator.verification.compare', 'generator.runtime.build']\n"
        "loaded = [m for m in banned if m in sys.modules]\n"
        "assert not loaded, loaded\n"
        "assert 'pinocchio' in sys.modules and 'mujoco' in sys.modules\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_regeneration_is_one_command_and_reproducible(tmp_path):
    r = subprocess.run([sys.executable, "-m", "generator", "reference-data", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    written = sorted(p.name for p in tmp_path.iterdir())
    stored = sorted(p.name for p in DATA.iterdir() if p.suffix in (".npz", ".csv"))
    assert written == stored
    versions = json.loads(load_states("uniform", 7)["meta"].item())["versions"]
    same_engines = versions == rd._versions()
    for name in written:
        if same_engines:                # same engine builds: byte for byte
            assert (tmp_path / name).read_bytes() == (DATA / name).read_bytes(), name
    r = subprocess.run([sys.executable, "-m", "generator", "reference-data", "--check", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 0 and "MATCHES" in r.stdout


def test_check_detects_tampered_data(tmp_path):
    for p in DATA.iterdir():
        shutil.copy(p, tmp_path / p.name)
    data = load_states("nonuniform", 3)
    data["G"] = data["G"].copy()
    data["G"][4, 1] *= 1 + 1e-9
    (tmp_path / rd.state_file("nonuniform", 3)).write_bytes(rd.npz_bytes(data))
    csv = tmp_path / rd.TRAJ_FILES["mujoco"]
    lines = csv.read_text().splitlines()
    fields = lines[-1].split(",")
    fields[1] = repr(float(fields[1]) + 1e-6)            # q1 at t = 1 s off by 1 microradian
    lines[-1] = ",".join(fields)
    csv.write_text("\n".join(lines) + "\n")
    problems = rd.check(tmp_path)
    assert any("states_nonuniform_n3.npz: G" in p for p in problems)
    assert any(rd.TRAJ_FILES["mujoco"] in p for p in problems)
    assert len(problems) == 2


def test_stored_files_are_small_and_complete():
    total = sum(p.stat().st_size for p in DATA.iterdir())
    assert total < 300_000
    for kind, n in CASES:
        data = load_states(kind, n)
        assert data["q"].shape == (rd.STATES, n) and data["H"].shape == (rd.STATES, n, n)
        for key in ("Cqd", "G", "ID", "FD", "qd", "qdd", "tau"):
            assert data[key].shape == (rd.STATES, n) and np.all(np.isfinite(data[key]))
    # the non-uniform arms are really non-uniform, with gravity partly out of the plane
    data = load_states("nonuniform", 7)
    assert np.ptp(data["length"]) > 0.1 and np.ptp(data["mass"]) > 0.1 and data["gravity"][2] != 0
