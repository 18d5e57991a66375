"""The dynamic regressor, the base parameters and --params base.

* Y theta and Yb theta_b equal the generated inverse dynamics to 1e-12 relative, for uniform
  and random planar arms with friction and armature, the Panda, the UR5, random spatial chains
  (revolute, prismatic, oblique axes) and a DH SCARA with a prismatic joint;
* Y equals Pinocchio's computeJointTorqueRegressor (mapped to the standard layout), entry by
  entry, for the chain Pinocchio builds and for Pinocchio's own parse of the URDF;
* the base set: Yb has full column rank b on fresh random states and Y = Yb K there; b is
  6n - 1 for a planar arm (3 per link, armature and friction, the first joint's armature
  regrouped), two fewer without in-plane gravity, and the rank of Pinocchio's regressor
  stacked over random states (with the joint columns) for every chain;
* --params base: H, C, C qd, G, friction, ID, FD, T and V - V(0) of a base build equal the
  standard build's; the regressor's operation count stays within twice inverse dynamics.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import MODELS as DH_MODELS, random_model, with_joint_models
from generator.derivation.base_parameters import base_parameters, regressor_function
from generator.emission.c_functions import build_functions
from generator.model.standard_parameters import standard_parameters, standard_values
from generator.verification.engines import PinocchioArm
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.model.planar_loader import as_chain
from generator.model.random_chain import random_chain
from generator.emission.render import generate
from generator.model.robots import erd_path

TOL = 1e-12
ROBOTS = {"panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
          "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0")}
WORST: dict[str, dict[str, float]] = {}


@pytest.fixture(scope="module", autouse=True)
def _report_worst():
    yield
    if WORST:
        print("\nworst relative error of the regressors and the base build:")
        for name, per in WORST.items():
            print(f"  {name:>16}: " + ", ".join(f"{k} {v:.1e}" for k, v in per.items()))


def record(model, key, value):
    per = WORST.setdefault(model.name, {})
    per[key] = max(per.get(key, 0.0), value)


def robot(name):
    path, tip = ROBOTS[name]
    return load_any_model(erd_path(path), name=name, tip=tip)


def with_rotors_and_friction(chain, seed):
    rng = np.random.default_rng(seed)
    return dataclasses.replace(chain, name=f"{chain.name}_jm", joints=tuple(dataclasses.replace(
        j, rotor_inertia=float(rng.uniform(1e-5, 1e-4)), gear_ratio=float(rng.uniform(20, 100)),
        viscous_friction=float(rng.uniform(0, 2)), coulomb_friction=float(rng.uniform(0, 3)),
        coulomb_smoothing=float(rng.uniform(0.01, 0.1)) if k % 2 else 0.0)
        for k, j in enumerate(chain.joints)))


@pytest.fixture(scope="module")
def chains(tmp_path_factory):
    """Random chains of 3 and 6 joints (from generator.model.random_chain, with an overlay's rotors,
    friction and oblique gravity) and the DH SCARA (a prismatic quill)."""
    out = {}
    for n, seed in ((3, 7), (6, 12)):
        d = tmp_path_factory.mktemp(f"chain{n}")
        rc = random_chain(n, seed)
        (d / "chain.urdf").write_text(rc.urdf)
        (d / "chain.toml").write_text(rc.overlay_toml("chain.urdf", name=f"chain{n}_{seed}"))
        out[f"chain{n}"] = load_any_model(d / "chain.toml")
    out["scara"] = load_any_model(DH_MODELS / "scara_dh.toml")
    return out


PLANAR = {
    "uniform7": as_chain(uniform_model(7)),
    "random5_sign": as_chain(with_joint_models(random_model(5, seed=21), seed=3, smoothing=False)),
    "random7_tanh": as_chain(with_joint_models(random_model(7, seed=22), seed=4, smoothing=True)),
}
SPATIAL = ("panda", "ur5_jm", "chain3", "chain6", "scara")


def model_named(name, chains):
    if name in PLANAR:
        return PLANAR[name]
    if name == "ur5_jm":
        return with_rotors_and_friction(robot("ur5"), seed=5)
    if name in ROBOTS:
        return robot(name)
    return chains[name]


def states(n, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n), rng.uniform(-10, 10, n)


def rel(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))


@pytest.mark.parametrize("name", [*PLANAR, *SPATIAL])
def test_regressor_times_parameters_is_the_inverse_dynamics(compiled, chains, name):
    model = model_named(name, chains)
    arm = compiled(model)
    theta = standard_values(model)
    basis = base_parameters(model)
    theta_b = basis.values(theta)
    for q, qd, qdd in states(model.n, 200, seed=1):
        tau = arm.inverse_dynamics(q, qd, qdd)
        Y, Yb = arm.regressor(q, qd, qdd), arm.base_regressor(q, qd, qdd)
        assert Y.shape == (model.n, basis.p) and Yb.shape == (model.n, basis.b)
        assert np.array_equal(Yb, Y[:, list(basis.independent)])
        for key, value in (("Y theta", rel(Y @ theta, tau)), ("Yb theta_b", rel(Yb @ theta_b, tau))):
            record(model, key, value)
            assert value <= TOL, (key, value)


@pytest.mark.parametrize("name", ["random7_tanh", "panda", "ur5_jm", "chain6", "scara"])
def test_base_build_has_the_standard_dynamics(compiled, chains, name):
    """H, C, C qd, G, F, ID, FD, T and V - V(0) from --params base (the model's base parameters
    in <name>_params) equal the standard (baked) build's."""
    model = model_named(name, chains)
    baked, base = compiled(model), compiled(model, params="base")
    zero = np.zeros(model.n)
    for q, qd, qdd in states(model.n, 100, seed=2):
        tau = baked.inverse_dynamics(q, qd, qdd)
        cond = np.linalg.cond(baked.mass_matrix(q))
        pairs = {
            "H": (base.mass_matrix(q), baked.mass_matrix(q)),
            "C": (base.coriolis_matrix(q, qd), baked.coriolis_matrix(q, qd)),
            "C qd": (base.coriolis(q, qd), baked.coriolis(q, qd)),
            "G": (base.gravity(q), baked.gravity(q)),
            "F": (base.friction(qd), baked.friction(qd)),
            "ID": (base.inverse_dynamics(q, qd, qdd), tau),
            "T": (base.kinetic_energy(q, qd), baked.kinetic_energy(q, qd)),
            "V - V(0)": (base.potential_energy(q), baked.potential_energy(q) - baked.potential_energy(zero)),
        }
        for key, (got, want) in pairs.items():
            record(model, f"base {key}", rel(got, want))
            assert rel(got, want) <= TOL, key
        fd = rel(base.forward_dynamics(q, qd, tau), qdd)
        record(model, "base FD", fd)
        assert fd <= max(TOL, 10 * np.finfo(float).eps * cond)


@pytest.mark.parametrize("name", ["random7_tanh", "panda", "ur5_jm", "chain3", "chain6", "scara"])
def test_regressor_is_pinocchios_joint_torque_regressor(compiled, chains, name):
    """Entry by entry, after mapping Pinocchio's 10 per body (m, m c, I about the body frame's
    origin as xx, xy, yy, xz, yz, zz) to the standard order; Pinocchio's own URDF parse too."""
    model = model_named(name, chains)
    arm = compiled(model)
    engines = [PinocchioArm(model)]
    if str(model.source).endswith(".urdf"):
        engines.append(PinocchioArm.from_urdf(model.source, model))
    for q, qd, qdd in states(model.n, 100, seed=3):
        Y = arm.regressor(q, qd, qdd)
        for engine in engines:
            err = rel(Y, engine.regressor(q, qd, qdd))
            record(model, "Y vs Pinocchio", err)
            assert err <= TOL


def test_pinocchio_layout_is_its_dynamic_parameters():
    """The mapping is Pinocchio's Inertia.toDynamicParameters, read off a body by hand."""
    import pinocchio as pin
    from generator.verification.engines.pinocchio_engine import PINOCCHIO_PARAMETER
    I = pin.Inertia(2.0, np.array([0.1, 0.2, 0.3]), np.array([[1, 0.1, 0.2], [0.1, 2, 0.3], [0.2, 0.3, 3.0]]))
    v = I.toDynamicParameters()
    # about the origin: Ixx = 1 + m (cy^2 + cz^2), Ixy = 0.1 - m cx cy, Iyy = 2 + m (cx^2 + cz^2), ...
    expected = {"M": 2.0, "MX": 0.2, "MY": 0.4, "MZ": 0.6, "XX": 1.26, "XY": 0.06, "YY": 2.2,
                "XZ": 0.14, "YZ": 0.18, "ZZ": 3.1}
    for kind, value in expected.items():
        assert v[PINOCCHIO_PARAMETER[kind]] == pytest.approx(value, rel=1e-14)


@pytest.mark.parametrize("name", [*PLANAR, *SPATIAL])
def test_base_regressor_has_full_rank_and_spans_the_regressor(chains, name):
    """On 300 fresh random states (not the ones the base set was found on)."""
    model = model_named(name, chains)
    basis = base_parameters(model)
    rng = np.random.default_rng(99)
    q, qd, qdd = (rng.uniform(-r, r, (300, model.n)) for r in (np.pi, 3.0, 10.0))
    W = regressor_function(model)(q, qd, qdd).reshape(-1, basis.p)
    Wb = W[:, list(basis.independent)]
    s = np.linalg.svd(Wb / np.linalg.norm(Wb, axis=0), compute_uv=False)
    assert s[-1] > 1e-6 * s[0]                                # full column rank b
    assert np.max(np.abs(W - Wb @ basis.K)) <= 1e-12 * np.max(np.abs(W))
    assert np.linalg.matrix_rank(W) == basis.b


@pytest.mark.parametrize("n", range(1, 9))
def test_planar_base_count_is_6n_minus_1(n):
    """Per link MXR, MY and ZZR (its mass rides on the parent's first moment and inertia),
    per joint the armature and friction, the first joint's armature regrouped with ZZR1."""
    model = as_chain(random_model(n, seed=40 + n))
    basis = base_parameters(model)
    assert basis.p == 7 * n and basis.b == 6 * n - 1
    kinds = [basis.standard[k].kind for k in basis.independent]
    assert kinds.count("MX") == kinds.count("MY") == kinds.count("ZZ") == n and kinds.count("IA") == n - 1
    assert "M" not in kinds
    # with gravity along the joint axes the first link's first moment (MX1, MY1) does nothing
    flat = dataclasses.replace(model, gravity=(0.0, 0.0, -9.81))
    assert base_parameters(flat).b == 6 * n - 3


def test_planar_two_link_closed_forms():
    """MXR1 = MX1 + a1 M2 and ZZR1 = ZZ1 + IA1 + a1^2 M2, the rest as they are."""
    arm = with_joint_models(random_model(2, seed=3), seed=1, smoothing=True)
    basis = base_parameters(as_chain(arm))
    a1 = arm.links[0].length
    names = [s.name for s in basis.standard]
    K = {basis.names[j]: dict(zip(names, basis.K[j])) for j in range(basis.b)}
    assert basis.names == ("MXR1", "MY1", "ZZR1", "FV1", "FC1", "MX2", "MY2", "ZZ2", "IA2", "FV2", "FC2")
    assert K["MXR1"]["MX1"] == 1 and K["MXR1"]["M2"] == pytest.approx(a1, rel=1e-13)
    assert K["ZZR1"]["ZZ1"] == 1 and K["ZZR1"]["IA1"] == pytest.approx(1, rel=1e-13)
    assert K["ZZR1"]["M2"] == pytest.approx(a1 ** 2, rel=1e-13)
    assert sum(np.count_nonzero(basis.K[j]) for j in range(basis.b)) == 2 + 3 + 9


@pytest.mark.parametrize("name", SPATIAL)
def test_spatial_base_count_is_the_rank_of_pinocchios_regressor(chains, name):
    model = model_named(name, chains)
    engine = PinocchioArm(model)
    W = np.vstack([engine.regressor(q, qd, qdd) for q, qd, qdd in states(model.n, 60, seed=4)])
    norms = np.linalg.norm(W, axis=0)
    # a column of rounding only (the Panda's MZ2: 3e-15 against 40) is a zero column
    W = W[:, norms > 1e-12 * norms.max()] / norms[norms > 1e-12 * norms.max()]
    s = np.linalg.svd(W, compute_uv=False)
    rank = int(np.sum(s > 1e-9 * s[0]))
    assert base_parameters(model).b == rank


def test_panda_has_43_rigid_body_base_parameters():
    """Gaz et al. (2019) count 43 for the Panda's bodies; with armature and friction on seven
    joints, of which the first two armatures regroup (axis 1 fixed, axis 2 normal to it), 62."""
    basis = base_parameters(robot("panda"))
    joint_kinds = {"IA", "FV", "FC"}
    rigid = [k for k in basis.independent if basis.standard[k].kind not in joint_kinds]
    assert len(rigid) == 43 and basis.b == 62


def test_regressor_costs_less_than_twice_inverse_dynamics_at_seven_links():
    """The paper's arm at n = 7: the regressor shares the sin/cos and the Newton-Euler forward
    pass with inverse dynamics and stays within twice its operation count for every six of the
    standard parameters of a link (the bound was set with M, MX, ZZ, IA, FV, FC; the lateral
    first moment MY adds a seventh column per link: 291 -> 378 operations against 165)."""
    ops = {f.name: f for f in build_functions(uniform_model(7))}
    per_link = len(standard_parameters(as_chain(uniform_model(7)))) / 7
    assert ops["regressor"].operations <= 2 * per_link / 6 * ops["inverse_dynamics"].operations
    assert ops["base_regressor"].operations <= ops["regressor"].operations
    assert ops["regressor"].trig_calls == ops["inverse_dynamics"].trig_calls


def test_numpy_program_equals_the_generated_c(compiled):
    """identify evaluates Yb through generator.derivation.numeric_tape: the same numbers as the C."""
    model = PLANAR["random7_tanh"]
    arm = compiled(model)
    basis = base_parameters(model)
    Yb = regressor_function(model, basis.independent)
    for q, qd, qdd in states(model.n, 20, seed=5):
        assert rel(Yb(q, qd, qdd)[0], arm.base_regressor(q, qd, qdd)) <= 1e-14


def test_tables_document_the_order_and_the_regrouping(tmp_path):
    model = as_chain(uniform_model(2))
    files = generate(model).files
    header = files["planar2.h"]
    assert "#define PLANAR2_NPARAMS 14" in header and "#define PLANAR2_NBASE 11" in header
    assert "theta[7 (i - 1) + k]" in header
    assert "theta_b[0] MXR1 = MX1 + M2" in header and "theta_b[2] ZZR1 = ZZ1 + IA1 + M2" in header
    assert "| 2 | ZZR1 | ZZ1 + IA1 + M2 | 2.66666666667 |" in files["planar2_parameters.md"]
    rows = [l.split(",") for l in files["planar2_parameters.csv"].splitlines() if not l.startswith("#")]
    assert rows[0] == ["index", "name", "link", "meaning", "unit", "value"]
    assert [r[1] for r in rows[1:]] == [s.name for s in standard_parameters(model)]
    lines = [l for l in files["planar2_base_parameters.csv"].splitlines() if not l.startswith("#")]
    head = lines[0].split(",")
    assert head[:4] == ["index", "name", "value", "expression"] and len(head) == 4 + 14
    K = np.array([[float(x) for x in l.rsplit('"', 1)[1].split(",")[1:]] for l in lines[1:]])
    assert np.array_equal(K, base_parameters(model).K)


def test_base_build_takes_identified_values_and_refuses_a_wrong_count(compiled, tmp_path):
    from generator.runtime.library import compile_model
    from generator.emission.options import GenerationOptions
    model = as_chain(uniform_model(3))
    values = tuple(float(v) for v in np.arange(1, base_parameters(model).b + 1))
    arm = compile_model(model, tmp_path, GenerationOptions(params="base", base_values=values))
    assert list(arm._params.base) == list(values)
    with pytest.raises(ValueError, match="17 base parameters, 2 values"):
        generate(model, GenerationOptions(params="base", base_values=(1.0, 2.0)))
    with pytest.raises(ValueError, match="need --params base"):
        GenerationOptions(params="runtime", base_values=(1.0,))
    other = compiled(model, params="base")
    longer = uniform_model(3, length=2.0)
    with pytest.raises(ValueError, match="geometry"):
        other.set_parameters(longer)
