"""The public Python API (generator.runtime.python_api): every generated function on numpy arrays,
single states and batches, against the reference engines; batches as one C call; status
codes as exceptions and masks; compile from a model, a link count or a file; load."""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import generator
import numpy_reference as ref
from conftest import ROOT, random_model, rel_err, with_joint_models
from generator.derivation.base_parameters import base_parameters
from generator.emission.batch import render_batch
from generator.runtime.library import describe
from generator.model.chain import ChainModel
from generator.runtime.compiled import _dataclass_from_dict
from generator.runtime.build import STRICT_FLAGS, compiler
from generator.verification.engines import PinocchioArm, friction_torque
from generator.model.loaders import load_any_model
from generator.model.planar import Link, RobotModel, load_model, uniform_model, validate
from generator.emission.options import GenerationOptions
from generator.model.planar_loader import as_chain
from generator.emission.render import generate
from generator.runtime.python_api import STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK

K = 40
TOL = 1e-12


class Reference:
    """Each generated function computed by Pinocchio (or, where Pinocchio has no such
    quantity, the independent numpy reference), one state at a time."""

    def __init__(self, model):
        # the engines take the one model (the chain); numpy_reference the planar arm's description
        self.arm, self.model = model, as_chain(model)
        self.pin = PinocchioArm(self.model)
        if self.model.plane:     # the planar kinematics' (x, y, angle) conventions
            self.pm, self.tip = self.pin.model, self.pin.tip_frame
            self.pd = self.pm.createData()

    def __call__(self, name, q, qd, qdd, tau):
        m, e = self.model, self.pin
        if not m.plane and name in ("forward_kinematics", "tip_jacobian", "coriolis_matrix", "potential_energy"):
            return {"forward_kinematics": lambda: (e.joint_origins(q), e.forward_kinematics(q)[:3]),
                    "tip_jacobian": lambda: e.tip_jacobian(q),
                    "coriolis_matrix": lambda: e.coriolis_matrix(q, qd),
                    "potential_energy": lambda: e.potential_energy(q)}[name]()
        if name in ("forward_kinematics", "tip_jacobian"):
            pin.framesForwardKinematics(self.pm, self.pd, q)
            J = pin.computeFrameJacobian(self.pm, self.pd, q, self.tip, pin.LOCAL_WORLD_ALIGNED)
            joints = np.array([self.pd.oMi[i].translation[:2] for i in range(1, m.n + 1)])
            tip_pose = np.array([*self.pd.oMf[self.tip].translation[:2], q.sum()])
            return {"forward_kinematics": (joints, tip_pose), "tip_jacobian": J[[0, 1, 5]]}[name]
        return {
            "mass_matrix": lambda: e.mass_matrix(q),
            "coriolis_matrix": lambda: ref.coriolis_matrix(self.arm, q, qd),
            "coriolis": lambda: e.coriolis(q, qd),
            "gravity": lambda: e.gravity(q),
            "friction": lambda: friction_torque(m, qd),
            "inverse_dynamics": lambda: e.inverse_dynamics(q, qd, qdd),
            "kinetic_energy": lambda: 0.5 * qd @ e.mass_matrix(q) @ qd,
            "potential_energy": lambda: ref.potential_energy(self.arm, q),
            "forward_dynamics": lambda: e.forward_dynamics(q, qd, tau),
            "inverse_dynamics_derivatives": lambda: e.inverse_dynamics_derivatives(q, qd, qdd),
            "forward_dynamics_derivatives": lambda: e.forward_dynamics_derivatives(q, qd, tau),
            "dynamics": lambda: (e.mass_matrix(q), e.coriolis(q, qd), e.gravity(q)),
            "regressor": lambda: e.regressor(q, qd, qdd),
            "base_regressor": lambda: e.regressor(q, qd, qdd)[:, list(base_parameters(m).independent)],
        }[name]()


def _states(n, count, seed):
    rng = np.random.default_rng(seed)
    return {"q": rng.uniform(-np.pi, np.pi, (count, n)), "qd": rng.uniform(-3, 3, (count, n)),
            "qdd": rng.uniform(-10, 10, (count, n)), "tau": rng.uniform(-20, 20, (count, n))}


def _inputs(arm, name, states):
    signature = next(f for f in arm.signatures if f.name == name)
    return [states[a.name] for a in signature.args if a.const and not a.is_params]


def _as_tuple(x):
    return x if isinstance(x, tuple) else (x,)


def _check_against_reference(arm, model, seed, tol):
    """batch == per-state calls (bit for bit: the same C function) == the reference."""
    reference, states = Reference(model), _states(model.n, K, seed)
    # (the base regressor belongs to the generated geometry, which a runtime build may change)
    assert set(arm.functions) == {"mass_matrix", "coriolis_matrix", "coriolis", "gravity", "friction",
                                  "inverse_dynamics", "kinetic_energy", "potential_energy",
                                  "forward_kinematics", "tip_jacobian", "forward_dynamics", "dynamics",
                                  "inverse_dynamics_derivatives", "forward_dynamics_derivatives",
                                  "regressor"} | ({"base_regressor"} if arm.options.params != "runtime" else set())
    for name in arm.functions:
        method = getattr(arm, name)
        batch = _as_tuple(method(*_inputs(arm, name, states)))
        for k in range(K):
            state = {key: v[k] for key, v in states.items()}
            single = _as_tuple(method(*_inputs(arm, name, state)))
            want = _as_tuple(reference(name, state["q"], state["qd"], state["qdd"], state["tau"]))
            solved = name in ("forward_dynamics", "forward_dynamics_derivatives")     # through H^-1
            scale = np.linalg.cond(reference.pin.mass_matrix(state["q"])) if solved else 1
            for b, s, w in zip(batch, single, want):
                assert np.array_equal(b[k], s), (name, k)
                assert rel_err(s, w) <= tol * scale, (name, k)


def test_batch_equals_single_calls_equals_reference(compiled):
    model = with_joint_models(random_model(4, seed=11), seed=3, smoothing=True)
    _check_against_reference(compiled(model), model, seed=1, tol=TOL)


def test_runtime_parameter_batches_follow_set_parameters(compiled):
    arm = compiled(random_model(3, seed=5, name="rt3"), params="runtime")
    other = with_joint_models(random_model(3, seed=6), seed=4, smoothing=False)
    arm.set_parameters(other)
    _check_against_reference(arm, other, seed=2, tol=TOL)


def test_spatial_chain_batches(tmp_path):
    """A DH chain with a prismatic joint, rotors and friction, from its model file."""
    model = load_any_model(ROOT / "models" / "scara_dh.toml")
    assert isinstance(model, ChainModel)
    arm = generator.compile(ROOT / "models" / "scara_dh.toml", build_dir=tmp_path)
    _check_against_reference(arm, model, seed=7, tol=TOL)
    assert generator.load(tmp_path).model == model


def test_float_build_batches(compiled):
    model = random_model(3, seed=8)
    _check_against_reference(compiled(model, precision="float"), model, seed=3, tol=2e-5)


def test_a_batch_is_one_c_call(compiled):
    """Count the foreign calls: one of <prefix>_f_batch with count = K, none of <prefix>_f."""
    arm = compiled(random_model(3, seed=9))
    calls = []

    class Counting:
        def __init__(self, kind, name, c_function):
            self.kind, self.name, self.c_function = kind, name, c_function

        def __call__(self, *args):
            calls.append((self.kind, self.name, args))
            return self.c_function(*args)

    for name in arm.functions:
        arm._single[name] = Counting("single", name, arm._single[name])
        arm._batch[name] = Counting("batch", name, arm._batch[name])
    states = _states(3, K, seed=4)
    for name in arm.functions:
        calls.clear()
        getattr(arm, name)(*_inputs(arm, name, states))
        assert [(kind, fn) for kind, fn, _ in calls] == [("batch", name)]
        assert calls[0][2][0].value == K            # the C loop's count: the whole batch
    calls.clear()
    arm.gravity(states["q"][0])
    assert [(kind, fn) for kind, fn, _ in calls] == [("single", "gravity")]


def test_leading_shapes_and_broadcasting(compiled):
    arm = compiled(random_model(3, seed=10))
    states = _states(3, 12, seed=5)
    q = states["q"].reshape(3, 4, 3)
    H = arm.mass_matrix(q)
    assert H.shape == (3, 4, 3, 3)
    assert np.array_equal(H.reshape(12, 3, 3), arm.mass_matrix(states["q"]))
    # one velocity for every configuration
    c = arm.coriolis(states["q"], states["qd"][0])
    assert np.array_equal(c, arm.coriolis(states["q"], np.tile(states["qd"][0], (12, 1))))
    assert arm.kinetic_energy(q, q).shape == (3, 4)
    with pytest.raises(ValueError, match="vector of 3"):
        arm.gravity(np.zeros((5, 4)))
    with pytest.raises(ValueError):
        arm.coriolis(np.zeros((5, 3)), np.zeros((4, 3)))     # batches that do not broadcast
    with pytest.raises(TypeError, match="takes q, qd"):
        arm.coriolis(np.zeros(3))


def test_status_masks_and_exceptions(compiled):
    """Link 1 massless about its joint, link 2 a point mass at its tip: H is singular when
    the arm is straight (q2 = 0); a NaN input is refused before anything is computed."""
    model = validate(RobotModel("pointmass2b", (Link(1.0, 1.0, 0.0, 0.0), Link(1.0, 1.0, 1.0, 0.0))))
    arm = compiled(model)
    q = np.array([[0.1, 0.5], [0.3, 0.0], [0.2, -1.0], [np.nan, 0.4], [0.0, 1.2]])
    qd, tau = np.full((5, 2), 0.5), np.ones((5, 2))
    want = np.array([STATUS_OK, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK, STATUS_NOT_FINITE, STATUS_OK])
    qdd, status = arm.forward_dynamics_status(q, qd, tau)
    assert np.array_equal(status, want)
    good = status == STATUS_OK
    assert np.isnan(qdd[~good]).all()
    for k in np.flatnonzero(good):
        assert rel_err(qdd[k], ref.forward_dynamics(model, q[k], qd[k], tau[k])) <= TOL
        assert np.array_equal(qdd[k], arm.forward_dynamics(q[k], qd[k], tau[k]))
    with pytest.raises(generator.StatusError) as raised:
        arm.forward_dynamics(q, qd, tau)
    error = raised.value
    assert np.array_equal(error.status, want) and np.array_equal(error.failed, ~good)
    assert np.array_equal(error.outputs, qdd, equal_nan=True)
    assert "2 of 5 states" in str(error) and "index 1" in str(error)
    # a single state: the status as an int, the exception as before
    assert arm.forward_dynamics_status(q[1], qd[1], tau[1])[1] == STATUS_NOT_POSITIVE_DEFINITE
    with pytest.raises(generator.StatusError, match="NOT_FINITE"):
        arm.forward_dynamics(q[3], qd[3], tau[3])


def test_compile_from_count_and_file_and_load(tmp_path):
    model_file = ROOT / "models" / "arm3.toml"
    arm = generator.compile(model_file, build_dir=tmp_path / "arm3", precision="float")
    assert arm.model == as_chain(load_model(model_file)) and arm.precision == "float"
    loaded = generator.load(tmp_path / "arm3")
    states = _states(3, K, seed=6)
    assert np.array_equal(loaded.inverse_dynamics(states["q"], states["qd"], states["qdd"]),
                          arm.inverse_dynamics(states["q"], states["qd"], states["qdd"]))
    assert loaded.model == arm.model and loaded.options == arm.options
    uniform = generator.compile(2)       # the paper's arm, in a temporary directory
    assert rel_err(uniform.gravity(np.zeros(2)), PinocchioArm(uniform.model).gravity(np.zeros(2))) <= TOL
    # a library that is not the manifest's is refused
    # (replaced, not overwritten in place: truncating a library this process has mapped is a
    # SIGBUS when its pages are next touched, at the latest at exit)
    (tmp_path / "other.so").write_bytes(b"not the library")
    os.replace(tmp_path / "other.so", tmp_path / "arm3" / "libarm3.so")
    with pytest.raises(generator.ManifestError, match="rebuilt or changed"):
        generator.load(tmp_path / "arm3")
    with pytest.raises(generator.ManifestError, match="no compiled model"):
        generator.load(tmp_path)
    # a FIFO for the manifest or the library is refused, not waited on
    fifo = tmp_path / "fifo"
    fifo.mkdir()
    os.mkfifo(fifo / "arm3_python.json")
    with pytest.raises(generator.ManifestError, match="not a regular file"):
        generator.load(fifo)
    os.replace(tmp_path / "arm3" / "arm3_python.json", fifo / "arm3_python.json")
    os.unlink(tmp_path / "arm3" / "libarm3.so")
    os.mkfifo(tmp_path / "arm3" / "libarm3.so")
    os.replace(fifo / "arm3_python.json", tmp_path / "arm3" / "arm3_python.json")
    with pytest.raises(generator.ManifestError, match="not a regular file"):
        generator.load(tmp_path / "arm3")
    with pytest.raises(TypeError, match="RobotModel or ChainModel, a link count"):
        generator.compile(2.5)


def test_readme_example_runs(tmp_path, monkeypatch):
    """The README's Python API section is runnable as written."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    (tmp_path / "models").symlink_to(ROOT / "models")      # the example's paths are the checkout's
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})


@pytest.mark.parametrize("precision,params", [("float", "runtime"), ("double", "baked")])
def test_batch_shim_is_strict_c99_and_host_only(tmp_path, precision, params):
    """The shim compiles warning-free under the float builds' strictest flags, and the
    header does not list it among the firmware files."""
    generated = generate(uniform_model(3), GenerationOptions(precision=precision, params=params))
    generated.write(tmp_path)
    (name, text), = render_batch(generated, describe(generated)).items()
    (tmp_path / name).write_text(text)
    subprocess.run([*compiler(), *STRICT_FLAGS, "-Wdouble-promotion", "-Wconversion", "-Wmissing-prototypes",
                    "-O1", "-c", str(tmp_path / name), "-o", str(tmp_path / "b.o")], check=True)
    firmware_line = next(line for line in (tmp_path / "planar3.h").read_text().splitlines()
                         if "Firmware files:" in line)
    assert "planar3.h" in firmware_line and name not in firmware_line


@pytest.fixture(scope="module")
def base_build(tmp_path_factory):
    """A base-parameter build of models/arm3.toml in a directory of its own (for load())."""
    build_dir = tmp_path_factory.mktemp("arm3_base")
    arm = generator.compile(ROOT / "models" / "arm3.toml", build_dir=build_dir, params="base")
    return build_dir, arm


def test_load_imports_neither_sympy_nor_jinja2(base_build):
    """generator.load, every kind of call and set_base_parameters in a fresh interpreter:
    no sympy, no jinja2 in sys.modules afterwards."""
    build_dir, arm = base_build
    script = f"""
import sys
import numpy as np
import generator
arm = generator.load({str(build_dir)!r})
q = np.full(3, 0.2)
arm.set_base_parameters(np.full({len(arm._params.base)}, 0.5))
arm.mass_matrix(q)
arm.forward_dynamics_status(np.zeros((4, 3)), q, q)
arm.rk4_step_linearized(0.0, 0.01, q, q, q)
arm.simulate(0.02, 0.01, None, q, q)
print(sorted(m for m in ("sympy", "jinja2") if m in sys.modules))
"""
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def test_dir_lists_the_lazy_api():
    names = dir(generator)
    assert {"compile", "load", "CompiledArm", "StatusError", "ManifestError", "__version__"} <= set(names)
    assert all(hasattr(generator, name) for name in generator.__all__)


def test_simulate_takes_none_as_zero_torque_and_documents_torque_fn(base_build):
    _, arm = base_build
    q0, qd0 = np.array([0.3, -0.2, 1.1]), np.array([0.5, 0.0, -0.4])
    t, q, qd = arm.simulate(0.05, 0.01, None, q0, qd0)
    zero = arm.simulate(0.05, 0.01, lambda t, q, qd: np.zeros(3), q0, qd0)
    assert np.array_equal(t, zero[0]) and np.array_equal(q, zero[1]) and np.array_equal(qd, zero[2])
    assert not np.array_equal(q[-1], q0)          # gravity moved it: the steps were taken
    assert "torque_fn(t, q, qd) -> tau" in arm.simulate.__doc__ and "None" in arm.simulate.__doc__


@pytest.mark.parametrize("bad", [[None] * 3, [True, False, True], [1j, 0, 0], ["0.1", "0.2", "0.3"]],
                         ids=["object", "bool", "complex", "str"])
def test_non_numeric_inputs_are_refused(base_build, bad):
    """numpy would turn None into NaN, True into 1, "0.1" into 0.1: each is a TypeError."""
    _, arm = base_build
    q = np.zeros(3)
    calls = [lambda: arm.gravity(bad), lambda: arm.coriolis(np.array([bad, bad]), q),
             lambda: arm.forward_dynamics_status(q, q, bad), lambda: arm.rk4_step_linearized(0.0, 0.01, bad, q, q),
             lambda: arm.simulate(0.01, 0.01, None, bad, q),
             lambda: arm.simulate(0.01, 0.01, lambda t, q, qd: np.array(bad), q, q),
             lambda: arm.set_base_parameters([bad[0]] * len(arm._params.base))]
    for call in calls:
        with pytest.raises(TypeError, match="real numbers"):
            call()


def _edit_manifest(build_dir: Path, tmp_path: Path, edit) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(build_dir, copy)
    path, = copy.glob("*_python.json")
    manifest = json.loads(path.read_text())
    edit(manifest)
    path.write_text(json.dumps(manifest))
    return copy


def _function(manifest, name):
    return next(f for f in manifest["functions"] if f["name"] == name)


def _heavier(manifest):
    manifest["model"]["joints"][0]["body"]["mass"] *= 2
    manifest["model_sha256"] = _dataclass_from_dict(ChainModel, manifest["model"]).digest()


@pytest.mark.parametrize("edit", [
    lambda m: _function(m, "mass_matrix")["args"][-1].update(length=1, shape=[1]),
    lambda m: _function(m, "gravity")["args"].pop(),
    lambda m: _function(m, "forward_dynamics").update(returns="void"),
    lambda m: m["options"].update(precision="float"),
    lambda m: m["options"].update(params="baked", base_values=[]),
    _heavier,
], ids=["output-length", "argument-dropped", "returns", "precision", "params", "model"])
def test_an_edited_manifest_is_refused_not_called(base_build, tmp_path, edit):
    """The library's SHA-256 is unchanged; what the manifest says of it is not. Loading
    must refuse it (before, a shorter H or a dropped parameter pointer was a segfault)."""
    build_dir, _ = base_build
    with pytest.raises(generator.ManifestError, match="not built for the"):
        generator.load(_edit_manifest(build_dir, tmp_path, edit))


def test_joint_names_and_parents_come_from_the_manifest(base_build):
    """A loaded library names its joints and their tree as the header's macros do, from the
    manifest (checked against the library's own description), without the model file."""
    build_dir, arm = base_build
    loaded = generator.load(build_dir)
    model = as_chain(load_model(ROOT / "models" / "arm3.toml"))
    assert loaded.joint_names == arm.joint_names == tuple(j.name for j in model.joints)
    assert loaded.parents == arm.parents == (-1, 0, 1)
    header = (build_dir / f"{model.name}.h").read_text()
    macro = lambda what: re.search(rf"#define {model.name.upper()}_{what} \{{(.*?)\}}", header, re.S).group(1)
    assert tuple(re.findall(r'"([^"]*)"', macro("JOINT_NAMES"))) == loaded.joint_names
    assert tuple(int(p) for p in macro("PARENTS").split(",")) == loaded.parents
