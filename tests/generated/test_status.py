"""A status-returning function returns OK only with finite outputs; a failed RK4 step
leaves q and qd as they were; runtime parameters are checked first."""
from __future__ import annotations

import ctypes
import math
import sys

import numpy as np
import pytest

from generator.emission.api import STATUS_NOT_FINITE, STATUS_OK
from generator.runtime.compiled import TORQUE_FN
from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from conftest import MODELS

DBL_MAX = sys.float_info.max
MODEL = uniform_model(3)


def rk4_step(arm, q, qd, torque, t=0.0, h=1e-3):
    """One <prefix>_rk4_step in place on copies, the torque a function of the stage (0..3);
    returns (status, q, qd) as the C left them."""
    c, np_type = arm._c, arm._np
    q, qd = np.array(q, dtype=np_type), np.array(qd, dtype=np_type)
    stage = iter(range(4))

    def callback(t, _q, _qd, _ctx, tau):
        np.ctypeslib.as_array(tau, (arm.n,))[:] = torque(next(stage))

    fn = TORQUE_FN[arm.precision](callback)
    status = arm._single["rk4_step"](*arm._leading(), c(t), c(h), q.ctypes.data_as(ctypes.c_void_p),
                                     qd.ctypes.data_as(ctypes.c_void_p), fn, None)
    return status, q, qd


@pytest.mark.parametrize("precision,qd,tau", [
    ("double", 1e160, 1.0),          # qd^2 overflows: C qd is inf, qdd NaN
    ("double", 0.0, DBL_MAX),        # tau - G overflows in the solve
    ("float", 0.0, 1e38),            # the same, in single precision
])
def test_forward_dynamics_with_finite_but_huge_inputs_is_not_ok(compiled, precision, qd, tau):
    arm = compiled(MODEL, precision)
    n = MODEL.n
    qdd, status = arm.forward_dynamics_status(np.full(n, 0.3), np.full(n, qd), np.full(n, tau))
    assert status == STATUS_NOT_FINITE, (status, qdd)


@pytest.mark.parametrize("precision,huge", [("double", DBL_MAX), ("float", 3e38)])
def test_a_step_whose_last_stage_overflows_leaves_the_state_unchanged(compiled, precision, huge):
    arm = compiled(MODEL, precision)
    q0, qd0 = np.full(MODEL.n, 0.25), np.full(MODEL.n, -0.5)
    h = 1e-3
    # stages 1-3 see an ordinary torque; stage 4 (t + h) a huge but finite one
    status, q, qd = rk4_step(arm, q0, qd0, lambda stage: huge if stage == 3 else 1.0, h=h)
    assert status == STATUS_NOT_FINITE
    assert np.array_equal(q, q0.astype(q.dtype)) and np.array_equal(qd, qd0.astype(qd.dtype))
    # and an ordinary step still advances
    status, q, qd = rk4_step(arm, q0, qd0, lambda stage: 1.0, h=h)
    assert status == STATUS_OK and not np.array_equal(q, q0) and np.all(np.isfinite(qd))


def test_a_step_whose_new_state_overflows_is_refused(compiled):
    """Every stage's inputs and outputs finite, but q + h/6 (v1 + 2 v2 + 2 v3 + v4) is not
    (one link: no Coriolis term to overflow first): nothing is committed."""
    model = uniform_model(1)
    arm = compiled(model)
    h, x = 100.0, DBL_MAX / 400          # stage 3's qdd ~ x: v4 = h x finite, h^2 x / 6 is not
    inertia = arm.mass_matrix([0.0])[0, 0]
    status, q, qd = rk4_step(arm, [0.0], [0.0], lambda stage: x * inertia if stage == 2 else 0.0, h=h)
    assert status == STATUS_NOT_FINITE and q[0] == 0.0 and qd[0] == 0.0


@pytest.mark.parametrize("field,index", [("gravity", 1), ("viscous_friction", 0), ("coulomb_friction", 2),
                                         ("mass", 1), ("inertia", 2), ("length", 0)])
def test_a_non_finite_runtime_parameter_is_not_finite(compiled, field, index):
    arm = compiled(MODEL, "double", "runtime")
    n = MODEL.n
    try:
        getattr(arm._params, field)[index] = math.nan
        _, status = arm.forward_dynamics_status(np.zeros(n), np.zeros(n), np.zeros(n))
        assert status == STATUS_NOT_FINITE, (field, status)
        status, _, _ = rk4_step(arm, np.zeros(n), np.zeros(n), lambda stage: 0.0)
        assert status == STATUS_NOT_FINITE
    finally:
        arm.set_parameters(MODEL)
    _, status = arm.forward_dynamics_status(np.zeros(n), np.zeros(n), np.zeros(n))
    assert status == STATUS_OK


def test_a_non_finite_parameter_of_a_spatial_chain_is_not_finite(compiled):
    """The chain's parameter layout has 2-D fields (com, inertia): each is checked too."""
    chain = load_any_model(MODELS / "scara_dh.toml")
    arm = compiled(chain, "double", "runtime")
    n = chain.n
    for field, flat in (("inertia", 2 * 6 + 5), ("com", 1 * 3 + 1), ("mass", 0)):   # row-major
        values = getattr(arm._params, field)
        saved, values[flat] = values[flat], math.nan
        _, status = arm.forward_dynamics_status(np.zeros(n), np.zeros(n), np.zeros(n))
        values[flat] = saved
        assert status == STATUS_NOT_FINITE, field
    _, status = arm.forward_dynamics_status(np.zeros(n), np.zeros(n), np.zeros(n))
    assert status == STATUS_OK


SPHERICAL_PENDULUM = """<robot name="spherical">
  <link name="base"/>
  <link name="hub"><inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="bob"><inertial><origin xyz="0 0 1"/><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="yaw" type="continuous"><parent link="base"/><child link="hub"/><axis xyz="0 0 1"/></joint>
  <joint name="pitch" type="continuous"><parent link="hub"/><child link="bob"/><axis xyz="1 0 0"/></joint>
</robot>"""


@pytest.mark.parametrize("method", ["ldlt", "aba"])
def test_a_pivot_is_tested_against_a_bound_that_does_not_vanish_with_it(tmp_path, method):
    """H = diag(sin^2 q2, 1) (a point mass 1 m along z; the hub's mass lies on both axes): at
    q2 = 1e-12 the LDL^T pivot H00 = 1e-24 once passed its own 2^-40 H00 and qdd was 1e23.
    Every factorisation refuses it against 2^-40 max_q H_ii = 2^-40 (and the ABA build
    compiles: its guard was printed before its pivot's definition)."""
    from generator.emission.api import STATUS_NOT_POSITIVE_DEFINITE
    from generator.runtime.library import compile_model
    from generator.emission.options import GenerationOptions
    from generator.model.urdf import load_urdf
    path = tmp_path / "spherical.urdf"
    path.write_text(SPHERICAL_PENDULUM)
    arm = compile_model(load_urdf(path), tmp_path / "build", GenerationOptions(forward_dynamics=method))
    zero, tau = np.zeros(2), np.array([1.0, 0.5])
    for q2 in (1e-12, math.pi - 1e-12, 1e-7):             # sin^2 = 1e-24, ~1e-24, 1e-14 < 2^-40
        q = np.array([0.3, q2])
        assert arm.forward_dynamics_status(q, zero, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE, q2
        assert arm.forward_dynamics_derivatives_status(q, zero, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE, q2
        assert arm.rk4_step_linearized_status(0.0, 1e-3, q, zero, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE
        status, q_after, _ = rk4_step(arm, q, zero, lambda stage: tau)
        assert status == STATUS_NOT_POSITIVE_DEFINITE and np.array_equal(q_after, q)
    for q2 in (1e-5, 0.5, 2.0):                           # sin^2 >= 1e-10: solved, and right
        q = np.array([0.3, q2])
        qdd, status = arm.forward_dynamics_status(q, zero, tau)
        want = [tau[0] / math.sin(q2) ** 2, tau[1] + 9.81 * math.sin(q2)]
        assert status == STATUS_OK and np.allclose(qdd, want, rtol=1e-9), (q2, qdd, want)
        *_, status = arm.forward_dynamics_derivatives_status(q, zero, tau)
        assert status == STATUS_OK


TELESCOPE = """<robot name="telescope">
  <link name="base"/>
  <link name="hub"><inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="slider"><inertial><mass value="1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <joint name="turn" type="continuous"><parent link="base"/><child link="hub"/><axis xyz="0 0 1"/></joint>
  <joint name="reach" type="prismatic"><parent link="hub"/><child link="slider"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
</robot>"""


def test_a_pivot_under_an_unbounded_lever_is_tested_against_the_trace(tmp_path):
    """A prismatic joint under a revolute one: H_00 = q2^2 has no bound over q, so the pivots are
    tested against 2^-40 trace H(q) = 2^-40 (q2^2 + 1); H = diag(q2^2, 1), gravity along z."""
    from generator.emission.api import STATUS_NOT_POSITIVE_DEFINITE
    from generator.runtime.library import compile_model
    from generator.model.urdf import load_urdf
    path = tmp_path / "telescope.urdf"
    path.write_text(TELESCOPE)
    arm = compile_model(load_urdf(path), tmp_path / "build")
    zero, tau = np.zeros(2), np.array([1.0, 0.5])
    for q2 in (1e-7, -1e-12):
        assert arm.forward_dynamics_status(np.array([0.3, q2]), zero, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE
        assert arm.forward_dynamics_derivatives_status(np.array([0.3, q2]), zero, tau)[-1] == STATUS_NOT_POSITIVE_DEFINITE
    for q2 in (1e-5, 0.5, -1.5):
        qdd, status = arm.forward_dynamics_status(np.array([0.3, q2]), zero, tau)
        assert status == STATUS_OK and np.allclose(qdd, [tau[0] / q2 ** 2, tau[1]], rtol=1e-9), (q2, qdd)
