"""Calibration end to end: excite, simulate a "true" robot with the generated RK4, add sensor
noise, identify, and check the result against the truth and on a held-out trajectory; the
excite and identify commands and their refusals.

Round trip (a random 7-link planar arm with rotors, viscous and smoothed Coulomb friction,
and the UR5 with rotors and friction): the arm follows the excite trajectory under computed
torque plus PD feedback (its own generated inverse dynamics), simulated by the generated
<name>_rk4_step at 1 ms; tau is logged with N(0, 0.05 N m) noise. Every identified base
parameter lies within 3 of its reported standard deviations of K theta_true, the Mahalanobis
distance is that of a chi-square, and over 40 noise draws on the same motion the deviations
prove honest (mean distance b, 4.6 % of the z-scores beyond 2). A second
trajectory, held out, is predicted by the C of `generate --params base` with the identified
values: the residual against the noisy torques is the noise and against the true torques within
3 noise sqrt(b / samples), the estimate's own error. The numbers are printed with pytest -s.
"""
from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from conftest import random_model, with_joint_models
from generator.derivation.base_parameters import base_parameters
from generator.runtime.library import compile_model
from generator.model.standard_parameters import standard_values
from generator.tools.identification import (LIMIT_MARGIN, MAX_CONDITION, RAMP_STEP, IdentificationError, Log,
                                      differentiate, excitation_csv, excite, identify, joint_limits,
                                      least_squares, ramp_from_rest, read_base_parameters, report,
                                      single_threaded)
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.emission.options import GenerationOptions
from generator.model.planar_loader import as_chain
from generator.model.robots import erd_path

NOISE = 0.05           # N m, standard deviation of the torque sensor noise
STEP = 1e-3            # s, RK4 step and log sample time
KP, KD = 400.0, 40.0   # PD gains around the computed torque


def ur5_with_joint_models():
    ur5 = load_any_model(erd_path("ur_description/urdf/ur5_robot.urdf"), name="ur5_true", tip="tool0")
    rng = np.random.default_rng(8)
    return dataclasses.replace(ur5, joints=tuple(dataclasses.replace(
        j, rotor_inertia=float(rng.uniform(1e-5, 5e-5)), gear_ratio=100.0,
        viscous_friction=float(rng.uniform(0.5, 3)), coulomb_friction=float(rng.uniform(0.5, 3)),
        coulomb_smoothing=0.05) for j in ur5.joints))


TRUE_ROBOTS = {
    "planar7": lambda: as_chain(with_joint_models(random_model(7, seed=5, name="true7"), seed=2, smoothing=True)),
    "ur5": ur5_with_joint_models,
}


def closed_loop_log(arm, trajectory, seed: int):
    """(Log of one period with noisy tau, the noise-free tau): the true arm tracking the
    trajectory, simulated by its generated RK4 step."""
    def torque(t, q, qd):
        qr, qdr, qddr = (x[0] for x in trajectory(t))
        return arm.inverse_dynamics(q, qd, qddr + KP * (qr - q) + KD * (qdr - qd))

    q0, qd0, _ = trajectory(0.0)
    t, q, qd = arm.simulate(trajectory.period, STEP, torque, q0[0], qd0[0])
    tau = np.array([torque(*sample) for sample in zip(t, q, qd)])
    noisy = tau + NOISE * np.random.default_rng(seed).standard_normal(tau.shape)
    return Log(t, q, qd, noisy), tau


@pytest.fixture(scope="module", params=sorted(TRUE_ROBOTS))
def round_trip(request, compiled):
    model = TRUE_ROBOTS[request.param]()
    arm = compiled(model)
    excitation = excite(model, iterations=8, seed=0)
    log, clean = closed_loop_log(arm, excitation.trajectory, seed=1)
    basis = base_parameters(model)
    truth = basis.values(standard_values(model))
    held_out = excite(model, iterations=0, seed=7).trajectory
    check_log, check_tau = closed_loop_log(arm, held_out, seed=2)
    return dict(model=model, excitation=excitation, log=log, clean=clean, basis=basis, truth=truth,
                check=(check_log, check_tau))


@pytest.mark.slow
@pytest.mark.parametrize("measured_qd", [True, False], ids=["q+qd", "q only"])
def test_round_trip_recovers_the_base_parameters_within_three_sigma(round_trip, measured_qd):
    model, log, basis, truth = (round_trip[k] for k in ("model", "log", "basis", "truth"))
    result = identify(model, log if measured_qd else dataclasses.replace(log, qd=None))
    error = result.values - truth
    z = error / result.std
    d2 = float(error @ np.linalg.solve(result.covariance, error)) / basis.b
    well = result.relative_std < 10
    print(f"\n{model.name} ({'q, qd' if measured_qd else 'q'} logged): b = {basis.b}, cond(Yb) = "
          f"{round_trip['excitation'].condition:.4g} (excite, from {round_trip['excitation'].initial_condition:.4g}), "
          f"{result.samples} samples; max |error| / sigma = {np.max(np.abs(z)):.2f} ({basis.names[int(np.argmax(np.abs(z)))]}), "
          f"Mahalanobis d^2 / b = {d2:.2f}; relative error of the well-excited ones (< 10 % sigma) "
          f"{np.max(np.abs(result.values - truth)[well] / np.abs(truth[well])):.2e}")
    if measured_qd:
        print(report(result))
        print("  truth:  " + ", ".join(f"{n} {v:.6g}" for n, v in zip(basis.names, truth)))
    assert np.all(np.abs(z) <= 3), dict(zip(basis.names, np.round(z, 2)))
    assert abs(d2 - 1) <= 4 * np.sqrt(2 / basis.b)   # chi-square(b) / b: mean 1, sd sqrt(2 / b)
    assert np.all(np.abs(result.residual_rms / NOISE - 1) <= 0.1)


@pytest.mark.slow
def test_reported_deviations_are_honest_over_many_noise_draws(round_trip):
    """The same motion with 40 independent noise draws: the Mahalanobis distance of the
    estimate from the truth averages b (chi-square), and 4.6 % of the z-scores lie beyond 2."""
    model, log, basis, truth = (round_trip[k] for k in ("model", "log", "basis", "truth"))
    clean = round_trip["clean"]
    t, q, qd, qdd, tau = differentiate(log)
    trim = (len(log.t) - len(t)) // 2
    d2, outside = [], 0
    for seed in range(100, 140):
        noisy = clean[trim:len(log.t) - trim] + NOISE * np.random.default_rng(seed).standard_normal(tau.shape)
        with single_threaded():
            result = least_squares(model, q, qd, qdd, noisy)
        error = result.values - truth
        d2.append(float(error @ np.linalg.solve(result.covariance, error)) / basis.b)
        outside += int(np.sum(np.abs(error / result.std) > 2))
    share = outside / (40 * basis.b)
    print(f"\n{model.name}, 40 noise draws: mean d^2 / b = {np.mean(d2):.3f}, "
          f"{100 * share:.1f} % of z-scores beyond 2")
    assert abs(np.mean(d2) - 1) <= 4 * np.sqrt(2 / (40 * basis.b))
    assert 0.02 <= share <= 0.08


@pytest.mark.slow
def test_identified_base_build_predicts_a_held_out_trajectory(round_trip, tmp_path):
    """The identified values go straight into the C (--params base); its inverse dynamics on
    another trajectory matches the measured torques to the noise level."""
    model, log = round_trip["model"], round_trip["log"]
    result = identify(model, log)
    arm = compile_model(model, tmp_path, GenerationOptions(params="base", base_values=tuple(result.values)))
    check_log, check_tau = round_trip["check"]
    predicted = np.array([arm.inverse_dynamics(q, qd, qdd) for q, qd, qdd in
                          zip(check_log.q, check_log.qd, np.gradient(check_log.qd, STEP, axis=0))])
    inner = slice(10, -10)                           # the ends of np.gradient are one-sided
    vs_measured = np.sqrt(np.mean((predicted - check_log.tau)[inner] ** 2, axis=0))
    vs_true = np.sqrt(np.mean((predicted - check_tau)[inner] ** 2, axis=0))
    print(f"\n{model.name} held out: RMS(predicted - measured) / noise = "
          + ", ".join(f"{v / NOISE:.3f}" for v in vs_measured)
          + "; RMS(predicted - true) = " + ", ".join(f"{v:.2e}" for v in vs_true) + " N m")
    assert np.all(np.abs(vs_measured / NOISE - 1) <= 0.05)
    # the estimate's own error: about the noise times sqrt(b / samples)
    assert np.all(vs_true <= 3 * NOISE * np.sqrt(len(result.values) / result.samples))


def test_excitation_stays_inside_the_limits_and_is_periodic():
    model = as_chain(uniform_model(3))
    limits = joint_limits(model, "0.8", "1.5,1,0.5", "4")
    ex = excite(model, period=4.0, harmonics=3, limits=limits, iterations=3, seed=2)
    t = np.linspace(0, 4.0, 20001)
    q, qd, qdd = ex.trajectory(t)
    room = 1 - LIMIT_MARGIN / 2
    assert np.all(np.abs(q) <= 0.8 * room + 1e-12)
    assert np.all(np.abs(qd) <= np.array([1.5, 1, 0.5]) * room)
    assert np.all(np.abs(qdd) <= 4 * room)
    # some limit is reached on every joint (it is scaled up to it), and it repeats
    reach = np.max([np.ptp(q, axis=0) / 1.6, np.max(np.abs(qd), axis=0) / [1.5, 1, 0.5],
                    np.max(np.abs(qdd), axis=0) / 4], axis=0)
    assert np.all(reach >= 1 - 2 * LIMIT_MARGIN)
    for a, b in zip(ex.trajectory(0.0), ex.trajectory(4.0)):
        assert np.allclose(a, b, atol=1e-12)
    assert ex.condition <= ex.initial_condition


def test_the_csv_starts_and_ends_at_rest_and_keeps_the_limits_in_its_ramps():
    """The excite CSV blends the periodic trajectory in from rest and out to rest: first and last
    rows at rest at q0, the limits held throughout, qd and qdd the derivatives of q (also in the
    ramps), the periodic trajectory itself between them, and the automatic ramp the shortest."""
    model = as_chain(uniform_model(3))
    limits = joint_limits(model, "0.8", "1.5,1,0.5", "4")
    ex = excite(model, period=4.0, harmonics=3, limits=limits, iterations=3, seed=2)
    ramped = ramp_from_rest(ex, periods=2)
    text = excitation_csv(model, ex, 1000.0, 2, ramped)
    rows = [l for l in text.splitlines() if not l.startswith("#")]
    assert rows[0] == "t,q1,q2,q3,qd1,qd2,qd3,qdd1,qdd2,qdd3"
    data = np.array([[float(x) for x in l.split(",")] for l in rows[1:]])
    t, q, qd, qdd = data[:, 0], data[:, 1:4], data[:, 4:7], data[:, 7:10]
    R = ramped.ramp
    assert R > 0 and t[-1] == 2 * R + 8.0 and len(t) == round(t[-1] * 1000) + 1
    for row in (0, -1):
        assert np.all(qd[row] == 0) and np.all(np.abs(qdd[row]) <= 1e-12)
        np.testing.assert_allclose(q[row], ex.trajectory.q0, rtol=0, atol=1e-15)
    assert np.all(np.abs(q) <= 0.8) and np.all(np.abs(qd) <= np.array([1.5, 1, 0.5]))
    assert np.all(np.abs(qdd) <= 4)
    h = t[1] - t[0]
    assert np.max(np.abs(np.gradient(q, h, axis=0) - qd)[1:-1]) <= 1e-5
    # the jerk steps where a ramp meets the periodic part: there the central difference is off
    # by up to h/2 of the step (measured from qdd on either side), elsewhere by O(h^2)
    error = np.abs(np.gradient(qd, h, axis=0) - qdd)
    junction = np.zeros(len(t), dtype=bool)
    for tj in (R, t[-1] - R):
        j = int(round(tj / h))
        junction[j - 1:j + 2] = True
        step = np.abs((qdd[j + 2] - qdd[j + 1]) - (qdd[j - 1] - qdd[j - 2])) / h
        assert np.all(error[j - 1:j + 2] <= h / 2 * step + 1e-5)
    assert np.max(error[1:-1][~junction[1:-1]]) <= 1e-4
    middle = (t >= R) & (t <= t[-1] - R)
    for got, want in zip((q, qd, qdd), ex.trajectory(t[middle])):
        np.testing.assert_allclose(got[middle], want, rtol=0, atol=1e-12)
    # the shortest: half a step less breaks a limit (and is refused when asked for)
    with pytest.raises(IdentificationError, match=f"{R:g} s keeps them"):
        ramp_from_rest(ex, periods=2, ramp=R - RAMP_STEP)
    assert excitation_csv(model, ex, 1000.0, 2).count("\n") < text.count("\n")    # --ramp 0: none


def test_a_chains_limits_come_from_its_urdf():
    panda = load_any_model(erd_path("panda_description/urdf/panda.urdf"), tip="panda_hand")
    limits = joint_limits(panda)
    assert limits.lower[3] == panda.joints[3].lower and limits.upper[3] == panda.joints[3].upper
    assert limits.velocity[0] == panda.joints[0].velocity_limit


# -- the command line --------------------------------------------------------------------------

def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "generator", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd)


def _write_log(path, t, q, qd, tau, header=True):
    n = q.shape[1]
    names = ["t"] + [f"q{i}" for i in range(1, n + 1)] + ([f"qd{i}" for i in range(1, n + 1)] if qd is not None
                                                          else []) + [f"tau{i}" for i in range(1, n + 1)]
    columns = [t[:, None], q] + ([qd] if qd is not None else []) + [tau]
    rows = np.hstack(columns)
    lines = ([",".join(names)] if header else []) + [",".join(repr(float(v)) for v in r) for r in rows]
    path.write_text("# a test log\n" + "\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def cli_log(compiled, tmp_path_factory):
    """excite from the command line, then torques of the 3-link arm along its CSV (ideal
    tracking, noisy sensor) as a log file."""
    d = tmp_path_factory.mktemp("cli")
    run = _cli("excite", "--links", "3", "--out", d / "traj.csv", "--iterations", "3", "--rate", "500",
               "--period", "6")
    assert run.returncode == 0, run.stderr
    assert "cond(Yb) = " in run.stdout
    lines = [l for l in (d / "traj.csv").read_text().splitlines() if not l.startswith("#")]
    assert lines[0] == "t,q1,q2,q3,qd1,qd2,qd3,qdd1,qdd2,qdd3"
    data = np.array([[float(x) for x in l.split(",")] for l in lines[1:]])
    ramp = (data[-1, 0] - 6) / 2                     # one period between the ramps from and to rest
    assert data.shape == (round(data[-1, 0] * 500) + 1, 10) and ramp > 0 and ramp % RAMP_STEP == 0
    assert f"from rest at its mean position over {ramp:g} s at each end" in run.stdout
    limits = joint_limits(as_chain(uniform_model(3)))
    assert np.all(np.abs(data[:, 1:4]) <= limits.upper) and np.all(np.abs(data[:, 4:7]) <= limits.velocity)
    arm = compiled(as_chain(uniform_model(3)))
    tau = np.array([arm.inverse_dynamics(r[1:4], r[4:7], r[7:10]) for r in data])
    tau += 0.01 * np.random.default_rng(0).standard_normal(tau.shape)
    _write_log(d / "log.csv", data[:, 0], data[:, 1:4], data[:, 4:7], tau)
    return d, data, tau


def test_identify_command_writes_what_generate_reads(cli_log, tmp_path):
    d, _, _ = cli_log
    out = tmp_path / "identified.toml"
    run = _cli("identify", "--links", "3", "--data", d / "log.csv", "--out", out)
    assert run.returncode == 0, run.stderr
    model = as_chain(uniform_model(3))
    basis = base_parameters(model)
    assert "residual RMS per joint" in run.stdout and all(name in run.stdout for name in basis.names)
    data = tomllib.loads(out.read_text())
    assert data["names"] == list(basis.names) and len(data["base"]) == basis.b == len(data["std"])
    truth = basis.values(standard_values(model))
    assert np.all(np.abs(np.array(data["base"]) - truth) <= 4 * np.array(data["std"]) + 1e-9)
    assert read_base_parameters(out, model) == tuple(data["base"])
    # each identified value beside the model's own (K theta) and their difference in sigma
    assert "nominal" in run.stdout.splitlines()[0] and "diff/sigma" in run.stdout.splitlines()[0]
    rows = {line.split()[0]: line.split() for line in run.stdout.splitlines()[1:basis.b + 1]}
    for name, value, std, nominal in zip(basis.names, data["base"], data["std"], truth):
        assert float(rows[name][4]) == pytest.approx(nominal, rel=1e-7, abs=1e-12)
        assert float(rows[name][5]) == pytest.approx((value - nominal) / std, rel=1e-2, abs=1e-2)
    # the C initializer in the comment is the same vector
    assert f"planar3_params p = {{ {{ {', '.join(repr(v) for v in data['base'])} }} }};" in out.read_text()
    gen = _cli("generate", "--links", "3", "--params", "base", "--base-params", out, "--out", tmp_path / "c")
    assert gen.returncode == 0, gen.stderr
    source = (tmp_path / "c" / "planar3.c").read_text()
    for k, v in enumerate(data["base"]):
        assert f"p->base[{k}] = {float(v)!r};" in source


def test_a_log_path_with_control_characters_gives_a_file_generate_reads(cli_log, tmp_path):
    """The log's path goes into the output's comment: a newline there must not end the comment."""
    d, _, _ = cli_log
    odd = tmp_path / 'log\nmodel = "other"\x01\\".csv'
    odd.write_bytes((d / "log.csv").read_bytes())
    out = tmp_path / "identified.toml"
    run = _cli("identify", "--links", "3", "--data", odd, "--out", out)
    assert run.returncode == 0, run.stderr
    data = tomllib.loads(out.read_text())
    assert data["model"] == "planar3" and str(odd) in out.read_text().splitlines()[0].encode().decode(
        "unicode_escape")
    assert read_base_parameters(out, as_chain(uniform_model(3))) == tuple(data["base"])


def _read_numbers(path):
    lines = [l for l in path.read_text().splitlines() if not l.startswith("#")]
    return lines[0], np.array([[float(x) for x in l.split(",")] for l in lines[1:]])


def test_simulate_trajectory_writes_a_log_that_identify_recovers(cli_log, compiled, tmp_path):
    """The dry run: excite's CSV -> simulate --trajectory (the generated inverse dynamics along
    it, plus seeded Gaussian noise) -> identify, which recovers the model's base parameters."""
    d, data, _ = cli_log
    model = as_chain(uniform_model(3))
    exact = compiled(model).inverse_dynamics(data[:, 1:4], data[:, 4:7], data[:, 7:10])
    run = _cli("simulate", "--links", "3", "--trajectory", d / "traj.csv", "--noise", "0.02", "--seed", "4",
               "--out", tmp_path / "c", "--build", tmp_path / "b")
    assert run.returncode == 0, run.stderr
    log = tmp_path / "b" / "planar3_log.csv"
    assert f"log of {len(data)} samples" in run.stdout and str(log) in run.stdout
    header, rows = _read_numbers(log)
    assert header == "t,q1,q2,q3,qd1,qd2,qd3,tau1,tau2,tau3"
    np.testing.assert_array_equal(rows[:, :7], data[:, :7])
    noise = rows[:, 7:] - exact
    assert np.all(np.abs(noise.std(axis=0) / 0.02 - 1) <= 0.05) and np.all(np.abs(noise.mean(axis=0)) <= 0.002)
    # the same seed gives the same file; noise 0 the generated inverse dynamics itself
    again = _cli("simulate", "--links", "3", "--trajectory", d / "traj.csv", "--noise", "0.02", "--seed", "4",
                 "--out", tmp_path / "c", "--build", tmp_path / "b", "--csv", tmp_path / "again.csv")
    assert again.returncode == 0 and (tmp_path / "again.csv").read_bytes() == log.read_bytes()
    clean = _cli("simulate", "--links", "3", "--trajectory", d / "traj.csv", "--out", tmp_path / "c",
                 "--build", tmp_path / "b", "--csv", tmp_path / "clean.csv")
    assert clean.returncode == 0, clean.stderr
    np.testing.assert_allclose(_read_numbers(tmp_path / "clean.csv")[1][:, 7:], exact, rtol=1e-13, atol=1e-12)
    out = tmp_path / "identified.toml"
    assert _cli("identify", "--links", "3", "--data", log, "--out", out).returncode == 0
    found = tomllib.loads(out.read_text())
    basis = base_parameters(model)
    truth = basis.values(standard_values(model))
    assert np.all(np.abs(np.array(found["base"]) - truth) <= 4 * np.array(found["std"]))


@pytest.mark.parametrize("args, message", [
    (["--noise", "0.1"], "--noise applies to --trajectory"),
    (["--trajectory", "T", "--duration", "2"], "--duration does not apply to --trajectory"),
    (["--trajectory", "T", "--noise", "-1"], "--noise must be a finite number >= 0"),
    (["--trajectory", "LOG"], "expected t,q1,q2,q3,qd1,qd2,qd3,qdd1,qdd2,qdd3"),
    (["--trajectory", "MISSING"], "does not exist"),
    (["--trajectory", "T", "--max-csv-mb", "0.1"], "above --max-csv-mb 0.1"),
])
def test_simulate_trajectory_refuses_bad_input_with_one_sentence(cli_log, tmp_path, args, message):
    d, _, _ = cli_log
    files = {"T": d / "traj.csv", "LOG": d / "log.csv", "MISSING": tmp_path / "missing.csv"}
    run = _cli("simulate", "--links", "3", *[files.get(a, a) for a in args], "--out", tmp_path / "c",
               "--build", tmp_path / "b")
    assert run.returncode == 2 and message in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and not (tmp_path / "c").exists()
    assert not (tmp_path / "b").exists() or not list((tmp_path / "b").iterdir())


@pytest.mark.parametrize("case, message", [
    ("columns", "has 5 columns"),
    ("nan", "NaN"),
    ("time", "time does not increase"),
    ("short", "samples"),
    ("still", "does not excite"),
    ("header", "expected t,q1,q2,q3,tau1,tau2,tau3"),
    ("ragged", "line 5 has 6 columns"),
    ("zero tau", None),
    ("1e308 tau", "beyond +-1e+09"),
    ("-1e308 tau", "beyond +-1e+09"),
    ("header only", "the log has 0 samples"),
    ("one row", "the log has 1 sample"),
    ("underscore", "line 5 has a value that is not a number"),
])
def test_identify_refuses_bad_logs_with_one_sentence(cli_log, tmp_path, case, message):
    d, data, tau = cli_log
    log = tmp_path / "bad.csv"
    t, q, qd = data[:, 0], data[:, 1:4], data[:, 4:7]
    if case == "columns":
        log.write_text("\n".join(",".join(str(v) for v in r[:5]) for r in data) + "\n")
    elif case == "nan":
        q = q.copy()
        q[100, 1] = np.nan
        _write_log(log, t, q, qd, tau)
    elif case == "time":
        t = t.copy()
        t[50], t[51] = t[51], t[50]
        _write_log(log, t, q, qd, tau)
    elif case == "short":
        _write_log(log, t[:40], q[:40], qd[:40], tau[:40])
    elif case == "still":
        still = np.tile(q[0], (len(t), 1))
        _write_log(log, t, still, None, tau)
    elif case == "header":
        _write_log(log, t, q, None, tau)
        log.write_text(log.read_text().replace("tau1", "torque1"))
    elif case.endswith(" tau"):      # every torque the same extreme value
        _write_log(log, t, q, qd, np.full_like(tau, float(case.split()[0].replace("zero", "0"))))
    elif case == "underscore":          # float() would read 1_0 as 10
        _write_log(log, t, q, qd, tau)
        lines = log.read_text().splitlines()
        lines[4] = ",".join(["1_0"] + lines[4].split(",")[1:])
        log.write_text("\n".join(lines) + "\n")
    elif case in ("header only", "one row"):
        _write_log(log, t[:1], q[:1], qd[:1], tau[:1])
        if case == "header only":
            log.write_text(log.read_text().splitlines()[1] + "\n")
    else:
        _write_log(log, t, q, qd, tau)
        lines = log.read_text().splitlines()
        lines[4] = ",".join(lines[4].split(",")[:6])
        log.write_text("\n".join(lines) + "\n")
    out = tmp_path / "identified.toml"
    run = _cli("identify", "--links", "3", "--data", log, "--out", out)
    if message is None:       # tau = 0 throughout fits exactly: a result, not a LinAlgError
        assert run.returncode == 0 and run.stderr == "", run.stderr
        assert np.allclose(tomllib.loads(out.read_text())["base"], 0, atol=1e-9)
        return
    assert run.returncode == 2, run.stdout + run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and message in run.stderr, run.stderr
    assert not out.exists()


@pytest.mark.parametrize("args, message", [
    (["--velocity-limit", "1,2"], "--velocity-limit needs one positive number or 3"),
    (["--position-limit", "-1"], "--position-limit"),
    (["--period", "0"], "--period"),
    (["--harmonics", "0"], "--harmonics"),
    (["--rate", "0"], "--rate"),
    (["--ramp", "soon"], "--ramp must be auto or a number"),
    (["--ramp", "-1"], "--ramp must be auto or a number"),
    (["--ramp", "0.01", "--iterations", "0"], "0.01 s from rest exceeds"),
    (["--velocity-limit", "1e300"], "each at most 1e+09"),
    (["--acceleration-limit", "1e-310"], "--acceleration-limit needs one positive number"),
    (["--rate", "1e9", "--periods", "1000"], "above --max-csv-mb 1000"),
    (["--period", "1e300"], "above --max-csv-mb 1000"),
    (["--rate", "1_000"], "'1_000' is not a number"),
])
def test_excite_refuses_bad_options(tmp_path, args, message):
    out = tmp_path / "traj.csv"
    run = _cli("excite", "--links", "3", "--out", out, "--iterations", "0", *args)
    assert run.returncode == 2 and message in run.stderr, run.stderr
    assert len(run.stderr.strip().splitlines()) == 1 and not out.exists()


def test_generate_refuses_base_parameters_of_another_model(cli_log, tmp_path):
    d, _, _ = cli_log
    out = tmp_path / "identified.toml"
    assert _cli("identify", "--links", "3", "--data", d / "log.csv", "--out", out).returncode == 0
    for args, message in ((["--links", "4", "--params", "base"], "names other base parameters"),
                          (["--links", "3", "--params", "runtime"], "--base-params needs --params base")):
        run = _cli("generate", *args, "--base-params", out, "--out", tmp_path / "c")
        assert run.returncode == 2 and message in run.stderr, run.stderr
        assert not (tmp_path / "c").exists()
    with pytest.raises(IdentificationError):
        read_base_parameters(out, as_chain(uniform_model(2)))
    text = out.read_text()
    for bad, message in (("names = 5", "names other base parameters"),
                         ("names = " + "9" * 5000, "cannot be read as TOML")):
        odd = tmp_path / "odd.toml"
        odd.write_text(re.sub(r"(?m)^names = .*$", bad, text))
        with pytest.raises(IdentificationError, match=message):
            read_base_parameters(odd, as_chain(uniform_model(3)))


@pytest.mark.parametrize("still", ["all", "one"])
def test_motion_that_is_rounding_noise_does_not_pass_as_excitation(still):
    """A joint that never moves, whose filtered velocity is rounding noise (as some scipy versions'
    filtfilt returns for a constant signal): sign(qd) is then +-1 noise and normalised columns look
    full rank. The excitation test reads the measured spans and cond(Yb), so it refuses either way."""
    model = as_chain(uniform_model(3))
    tr = excite(model, iterations=0, seed=3).trajectory
    q, qd, qdd = tr(np.linspace(0.0, tr.period, 2000))
    rng = np.random.default_rng(0)
    joints = slice(None) if still == "all" else slice(1, 2)
    q[:, joints] = q[0, joints]
    qd[:, joints] = 1e-16 * rng.standard_normal(qd[:, joints].shape)
    qdd[:, joints] = 1e-13 * rng.standard_normal(qdd[:, joints].shape)
    tau = rng.standard_normal(q.shape)
    with pytest.raises(IdentificationError, match="does not excite every base parameter") as err, single_threaded():
        least_squares(model, q, qd, qdd, tau)
    assert ("joint 2's" in str(err.value)) if still == "one" else ("'s velocity spans" in str(err.value))


def test_a_well_excited_trajectory_passes_the_excitation_test():
    """The thresholds leave every excite trajectory through (its cond(Yb) is ~1e2, far below)."""
    model = as_chain(uniform_model(3))
    tr = excite(model, iterations=0, seed=3).trajectory
    q, qd, qdd = tr(np.linspace(0.0, tr.period, 2000))
    with single_threaded():
        result = least_squares(model, q, qd, qdd, np.random.default_rng(1).standard_normal(q.shape))
    assert result.condition < MAX_CONDITION / 1e3


def test_generate_refuses_base_parameters_of_a_model_with_the_same_layout(cli_log, tmp_path):
    """Another 3-link arm has the same base parameter names: the file's model digest tells them apart."""
    d, _, _ = cli_log
    out = tmp_path / "identified.toml"
    assert _cli("identify", "--links", "3", "--data", d / "log.csv", "--out", out).returncode == 0
    text = out.read_text()
    assert f'model_sha256 = "{as_chain(uniform_model(3)).digest()}"' in text
    assert "planar-codegen" not in text and "planar-codegen" not in (d / "traj.csv").read_text()
    heavier = tmp_path / "heavier.toml"
    heavier.write_text('name = "planar3"\ngravity = [0.0, -9.81, 0.0]\n' + "[[link]]\nlength = 1.0\nmass = 2.5\n" * 3)
    old = tmp_path / "old.toml"            # a file from before the digest, made for model arm3
    old.write_text("\n".join(l for l in text.splitlines() if not l.startswith("model_sha256"))
                   .replace('model = "planar3"', 'model = "arm3"') + "\n")
    for args, base, message in ((["--model", heavier], out, "was identified for another model ('planar3'"),
                                (["--links", "3", "--name", "arm3"], out, "was identified for another model"),
                                (["--links", "3"], old, "was identified for model 'arm3', not 'planar3'")):
        run = _cli("generate", *args, "--params", "base", "--base-params", base, "--out", tmp_path / "c")
        assert run.returncode == 2 and message in run.stderr, run.stderr
        assert len(run.stderr.strip().splitlines()) == 1 and not (tmp_path / "c").exists()
