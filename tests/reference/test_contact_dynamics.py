"""Contact-constrained forward dynamics and impacts (contact_dynamics, contact_impulse) of Solo12
on a floating base, its four feet (FL_FOOT .. HR_FOOT, links merged into the lower legs) as
contacts, against Pinocchio built from the same URDF:

* on the tape (derivation/numeric_tape.py, no compiler), for every subset of the four feet
  active: qdd and lambda against pin.constraintDynamics with CONTACT_3D RigidConstraintModels in
  LOCAL_WORLD_ALIGNED (exact KKT: no proximal damping) and against a KKT solve built from
  Pinocchio's H (crba), h (rnea at qdd = 0) and contact Jacobians and drifts
  (getFrameJacobian, getFrameClassicalAcceleration); the impact against pin.impulseDynamics; a
  welded foot (6d) against the KKT solve with its six rows; Baumgarte's velocity gain against
  constraintDynamics with the same Kd;
* compiled: the same subsets through the C, and a rank-deficient set, a twin of FL_FOOT at the
  same place (two coincident feet), returns STATUS_NOT_POSITIVE_DEFINITE (never NaN) while
  either twin alone solves;
* a fixed-base Solo12 batch, each state with its own mask, through the vector and threaded
  shims: the scalar function's results and statuses bit for bit;
* compare's tolerance of the contact rows, max(rtol, 10 eps cond(H) cond(Lambda)): the engine's
  cond(Lambda) is that of Pinocchio's Delassus matrix (computeDelassusMatrix) for every mask,
  fixed and floating, and compare on a random fixed-base Solo12 passes its contact rows (four
  states, one with cond(Lambda) = 5e6, which a Lambda taken at the wrong contact points put at
  250 and failed 19-fold);
* simulation: one second of Solo12 held by its four feet, zero torque (every joint passive),
  from a perturbed posture, RK4 on the manifold (tests/floating_reference.rk4_manifold_step)
  with the generated contact_dynamics and integrate: the feet stay within 1e-6 m of where they
  started, and the trajectory is the same RK4 run on Pinocchio's constraintDynamics and
  pin.integrate to 1e-9 (RKMK4, the generated rk4_step's scheme). The posture hangs the body
  from the feet (the base upside down): a robot standing on passive joints collapses, its
  joints reach 160 rad/s, and the feet drift by 6e-3 m at 1 ms steps. Hanging, Baumgarte's
  velocity term (Kd = 20/s; the API has no anchors for a position term) keeps the constraint's
  velocity error from accumulating (2.1e-4 m without it at 1 ms, 1.4e-5 m with it), and what is
  left shrinks at the integrator's fourth order (9.0e-7 m at 0.5 ms): hence 0.25 ms.
"""
from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pinocchio as pin
import pytest

from floating_reference import Layout, rk4_manifold_step
from generator.derivation.arrays import array_symbols
from generator.derivation.numeric_tape import numpy_function
from generator.derivation.recipes import PIVOT_TOLERANCE
from generator.derivation.spatial.contact import constraint_rows
from generator.derivation.spatial.dynamics import SpatialDynamics
from generator.derivation.tape import Tape
from generator.emission.c_abi import STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK
from generator.model.chain import Contact, Frame
from generator.model.robots import erd_path
from generator.model.urdf import load_urdf
from generator.verification.engines.pinocchio_engine import PinocchioArm

SOLO12 = "solo_description/robots/solo12.urdf"
FEET = ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")
RTOL = 1e-11
MASKS = [np.array(m, dtype=float) for m in itertools.product((0.0, 1.0), repeat=4)]


def solo12(contacts=",".join(FEET), damping=0.0, gravity=(0.0, 0.0, -9.81)):
    return load_urdf(erd_path(SOLO12), floating_base=True, name="solo12", gravity=gravity,
                     contacts=contacts, contact_damping=damping)


def with_twin(chain):
    """The chain with a fifth contact: a frame at FL_FOOT's place on FL_FOOT's body."""
    foot = chain.contacts[0].frame
    twin = Frame(name="FL_TWIN", body=foot.body, placement=foot.placement)
    return dataclasses.replace(chain, frames=chain.frames + (twin,), contacts=chain.contacts + (Contact(frame=twin),))


def states(engine, count, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        quat = rng.normal(size=4)
        q = np.concatenate([rng.uniform(-1, 1, 3), quat / np.linalg.norm(quat), rng.uniform(-np.pi, np.pi, 12)])
        out.append((q, rng.uniform(-2, 2, engine.nv), rng.uniform(-3, 3, engine.nv)))
    return out


class TapeContacts:
    """contact_dynamics and contact_impulse of a chain evaluated on the tape, with their pivots."""

    def __init__(self, chain):
        tape = Tape()
        self.nv, k = chain.nv, len(chain.contacts)
        q, qd, qdd, tau = (array_symbols(s, n) for s, n in (("q", chain.nq), ("qd", chain.nv),
                                                              ("qdd", chain.nv), ("tau", chain.nv)))
        active = array_symbols("active", k)
        d = SpatialDynamics(tape, chain, q, qd, qdd)
        tolerance = PIVOT_TOLERANCE["double"]
        qdd_, lam, pivots, bounds = d.contact_dynamics(tau, active, tolerance)
        v_plus, impulse, ipivots, ibounds = d.contact_impulse(active, tolerance)
        self.m = len(lam)
        self._dynamics = numpy_function(tape, ("q", "qd", "tau", "active"), qdd_ + lam + pivots + bounds)
        self._impulse = numpy_function(tape, ("q", "qd", "active"), v_plus + impulse + ipivots + ibounds)
        self.npivots = len(pivots)

    @staticmethod
    def _column(*arrays):
        return [np.asarray(a, dtype=float)[:, None] for a in arrays]

    def dynamics(self, q, qd, tau, active):
        """(qdd, lambda, pivots - thresholds)."""
        out = self._dynamics(*self._column(q, qd, tau, active))[:, 0]
        nv, m, p = self.nv, self.m, self.npivots
        return out[:nv], out[nv:nv + m], out[nv + m:nv + m + p] - out[nv + m + p:]

    def impulse(self, q, qd, active):
        out = self._impulse(*self._column(q, qd, active))[:, 0]
        nv, m, p = self.nv, self.m, self.npivots
        return out[:nv], out[nv:nv + m], out[nv + m:nv + m + p] - out[nv + m + p:]


@pytest.fixture(scope="module")
def solo():
    chain = solo12()
    return chain, TapeContacts(chain), PinocchioArm.from_urdf(erd_path(SOLO12), chain)


def kkt(engine, names_dims, q, qd, tau):
    """(qdd, lambda) of [H Jc^T; Jc 0] [qdd; -lambda] = [tau - h; -Jdot qd] from Pinocchio's H,
    h, the frames' LOCAL_WORLD_ALIGNED Jacobians and classical-acceleration drifts."""
    model, data = engine.model, engine.data
    H = pin.crba(model, data, q)
    H = np.triu(H) + np.triu(H, 1).T
    h = pin.rnea(model, data, q, qd, np.zeros(engine.nv))
    pin.computeJointJacobians(model, data, q)
    pin.forwardKinematics(model, data, q, qd, np.zeros(engine.nv))
    pin.updateFramePlacements(model, data)
    rows, drift = [], []
    for name, dim in names_dims:
        fid = model.getFrameId(name)
        rows.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:dim])
        drift.append(pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector[:dim])
    if not rows:
        return np.linalg.solve(H, tau - h), np.zeros(0)
    J, gamma = np.vstack(rows), np.concatenate(drift)
    m = len(J)
    x = np.linalg.solve(np.block([[H, J.T], [J, np.zeros((m, m))]]), np.concatenate([tau - h, -gamma]))
    return x[:engine.nv], -x[engine.nv:]


def close(got, want, rtol=RTOL):
    return np.abs(np.asarray(got) - np.asarray(want)).max(initial=0.0) <= rtol * max(1.0, np.abs(want).max(initial=0.0))


def active_rows(mask, dims=(3, 3, 3, 3)):
    return np.concatenate([np.full(d, m != 0) for d, m in zip(dims, mask)])


def test_every_mask_matches_constraint_dynamics_and_kkt(solo):
    chain, tape, engine = solo
    for q, qd, tau in states(engine, 3, 1):
        for mask in MASKS:
            qdd, lam, margins = tape.dynamics(q, qd, tau, mask)
            assert np.all(margins > 0)
            want_qdd, want_lam = engine.contact_dynamics(q, qd, tau, mask)
            assert close(qdd, want_qdd) and close(lam, want_lam), mask
            rows = active_rows(mask)
            assert np.all(lam[~rows] == 0)
            k_qdd, k_lam = kkt(engine, [(f, 3) for f, m in zip(FEET, mask) if m], q, qd, tau)
            assert close(qdd, k_qdd) and close(lam[rows], k_lam), mask


def test_every_mask_impulse_matches_impulse_dynamics(solo):
    chain, tape, engine = solo
    for q, qd, _ in states(engine, 2, 2):
        for mask in MASKS:
            v_plus, impulse, margins = tape.impulse(q, qd, mask)
            assert np.all(margins > 0)
            want_v, want_p = engine.contact_impulse(q, qd, mask)
            assert close(v_plus, want_v) and close(impulse, want_p), mask
            assert np.all(impulse[~active_rows(mask)] == 0)


def test_welded_foot_and_baumgarte_gain():
    """A 6d contact's six rows against the KKT solve; Kd = 20/s against constraintDynamics'
    Baumgarte corrector with the same gain."""
    welded = solo12("FL_FOOT:6d,HR_FOOT")
    tape, engine = TapeContacts(welded), PinocchioArm.from_urdf(erd_path(SOLO12), welded)
    damped = solo12(damping=20.0)
    tape_kd, engine_kd = TapeContacts(damped), PinocchioArm.from_urdf(erd_path(SOLO12), damped)
    for q, qd, tau in states(engine, 2, 3):
        qdd, lam, _ = tape.dynamics(q, qd, tau, np.ones(2))
        k_qdd, k_lam = kkt(engine, [("FL_FOOT", 6), ("HR_FOOT", 3)], q, qd, tau)
        assert close(qdd, k_qdd) and close(lam, k_lam)
        for mask in (np.ones(4), np.array([1.0, 0, 1, 0])):
            qdd, lam, _ = tape_kd.dynamics(q, qd, tau, mask)
            want_qdd, want_lam = engine_kd.contact_dynamics(q, qd, tau, mask)
            assert close(qdd, want_qdd) and close(lam, want_lam)


def test_coincident_feet_are_not_positive_definite_on_the_tape():
    twin = TapeContacts(with_twin(solo12()))
    q, qd, tau = states(twin, 1, 4)[0]
    _, _, margins = twin.dynamics(q, qd, tau, np.array([1.0, 1, 0, 0, 1]))
    assert np.any(margins <= 0)
    for mask in (np.array([1.0, 1, 0, 0, 0]), np.array([0.0, 1, 0, 0, 1])):
        _, _, margins = twin.dynamics(q, qd, tau, mask)
        assert np.all(margins > 0)


FLAGS = ("-O0",)


def test_compiled_masks_and_rank_deficient_status(compiled):
    chain = with_twin(solo12())
    arm = compiled(chain, extra_flags=FLAGS)
    engine = PinocchioArm.from_urdf(erd_path(SOLO12), solo12())
    q, qd, tau = states(engine, 1, 5)[0]
    for mask in MASKS:
        qdd, lam, status = arm.contact_dynamics_status(q, qd, tau, np.append(mask, 0.0))
        assert status == STATUS_OK
        want_qdd, want_lam = engine.contact_dynamics(q, qd, tau, mask)
        assert close(qdd, want_qdd) and close(lam[:12], want_lam) and np.all(lam[12:] == 0)
        v_plus, impulse, status = arm.contact_impulse_status(q, qd, np.append(mask, 0.0))
        want_v, want_p = engine.contact_impulse(q, qd, mask)
        assert status == STATUS_OK and close(v_plus, want_v) and close(impulse[:12], want_p)
    both = np.array([1.0, 0, 0, 0, 1])
    for result in (arm.contact_dynamics_status(q, qd, tau, both), arm.contact_impulse_status(q, qd, both)):
        assert result[-1] == STATUS_NOT_POSITIVE_DEFINITE
    qdd, lam, status = arm.contact_dynamics_status(q, qd, tau, np.array([0.0, 0, 0, 0, 1]))
    want_qdd, want_lam = engine.contact_dynamics(q, qd, tau, np.array([1.0, 0, 0, 0]))
    assert status == STATUS_OK and close(qdd, want_qdd) and close(lam[12:], want_lam[:3])


class Stance:
    """forward_dynamics, integrate and the layout for rk4_manifold_step: the four feet held."""

    def __init__(self, dynamics, integrate, layout):
        self.forward_dynamics, self.integrate, self.layout = dynamics, integrate, layout


@pytest.mark.slow
def test_hanging_second_matches_pinocchio_and_holds_the_feet(compiled):
    """Zero torque with every joint passive: the body hangs from its four feet (the base turned
    upside down, the legs bent), from a perturbed posture; RK4 steps of 0.25 ms (module doc)."""
    chain = solo12(damping=20.0)
    arm = compiled(chain, extra_flags=FLAGS)
    engine = PinocchioArm.from_urdf(erd_path(SOLO12), chain)
    four = np.ones(4)
    layout = Layout(engine.model)
    ours = Stance(lambda q, v, tau: arm.contact_dynamics(q, v, tau, four)[0], lambda q, dv: arm.integrate(q, dv, 1.0)[0],
                  layout)
    theirs = Stance(lambda q, v, tau: engine.contact_dynamics(q, v, tau, four)[0],
                    lambda q, dv: pin.integrate(engine.model, q, dv), layout)
    rng = np.random.default_rng(6)
    legs = np.tile([0.0, 0.8, -1.6], 4) * np.repeat([1, 1, -1, -1], 3)
    q = np.concatenate([[0.0, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0], legs])     # (x, y, z, w): half a turn about x
    q = pin.integrate(engine.model, q, rng.uniform(-0.05, 0.05, 18))
    v = np.zeros(18)
    start = feet_positions(engine, q)
    h, zero = 2.5e-4, np.zeros(18)
    q_ours, v_ours, q_pin, v_pin = q, v, q, v
    worst_drift = worst_q = worst_v = fastest = 0.0
    for _ in range(4000):
        q_ours, v_ours = rk4_manifold_step(ours, h, q_ours, v_ours, zero)
        q_pin, v_pin = rk4_manifold_step(theirs, h, q_pin, v_pin, zero)
        worst_drift = max(worst_drift, np.abs(feet_positions(engine, q_ours) - start).max())
        worst_q = max(worst_q, np.abs(pin.difference(engine.model, q_pin, q_ours)).max())
        worst_v = max(worst_v, np.abs(v_ours - v_pin).max() / max(1.0, np.abs(v_pin).max()))
        fastest = max(fastest, np.abs(v_ours).max())
    assert worst_drift < 1e-6
    assert worst_q <= 1e-9 and worst_v <= 1e-9
    assert fastest > 5.0          # it swung (rad/s)


def feet_positions(engine, q):
    pin.framesForwardKinematics(engine.model, engine.data, q)
    return np.array([engine.data.oMf[engine.model.getFrameId(f)].translation for f in FEET])


def test_contact_conditioning_is_pinocchios_delassus_matrix():
    """cond_2 of Lambda = Jc H^-1 Jc^T, which scales compare's contact tolerance, against the
    condition of Pinocchio's own Delassus matrix of the same active contacts, for every mask."""
    fixed = load_urdf(erd_path(SOLO12), name="solo12", contacts=",".join(FEET))
    for chain, q in ((fixed, np.random.default_rng(7).uniform(-np.pi, np.pi, 12)),
                     (solo12(), None)):
        engine = PinocchioArm.from_urdf(erd_path(SOLO12), chain)
        q = states(engine, 1, 7)[0][0] if q is None else q
        for mask in MASKS[1:]:
            models, datas = engine._contact_vectors(engine._contact_models(mask)[0])
            delassus = pin.computeDelassusMatrix(engine.model, engine.data, engine._q(q), models, datas, 0.0)
            assert engine.contact_conditioning(q, mask) == pytest.approx(np.linalg.cond(delassus), rel=1e-6)
        assert engine.contact_conditioning(q, MASKS[0]) == 1.0


def test_compare_contact_rows_on_a_fixed_base(compiled):
    """compare's contact rows on a random fixed-base Solo12 (its states 0..3 of seed 0, each with
    its own mask: cond(Lambda) up to 5e6) within max(1e-12, 10 eps cond(H) cond(Lambda))."""
    from generator.verification.compare import compare
    fixed = load_urdf(erd_path(SOLO12), name="solo12", contacts=",".join(FEET))
    report = compare(fixed, states=4, seed=0, arm=compiled(fixed, extra_flags=FLAGS), trajectory=False,
                     engines=("pinocchio",))
    for quantity in ("CD", "CI"):
        row = report.row(quantity, "pinocchio")
        assert row.ok, (row, report.table())
        assert row.tol_max > 1e-9       # a state whose contact system is ill-conditioned was met


def test_overlay_contacts(tmp_path):
    """An overlay's contacts = [...] and contact_damping are --contacts' and --contact-damping's."""
    from generator.model.loaders import load_any_model
    overlay = tmp_path / "solo.toml"
    overlay.write_text(f'urdf = "erd:{SOLO12}"\nfloating_base = true\n'
                       'contacts = ["FL_FOOT", "HR_FOOT:6d"]\ncontact_damping = 5\n')
    model = load_any_model(overlay)
    assert [(c.name, c.dimension, c.frame.body) for c in model.contacts] == [("FL_FOOT", 3, 3), ("HR_FOOT", 6, 12)]
    assert model.contact_damping == 5.0 and model.contacts == solo12("FL_FOOT,HR_FOOT:6d").contacts


def test_fixed_base_batches_vector_and_threaded_shims(tmp_path):
    """Solo12 on a fixed base, its feet (and FL_FOOT's twin) as contacts: the batch of states
    with their own masks through the vector shim (2 lanes) and two threads is the scalar
    function's, bit for bit, a singular lane's status among ordinary ones; the scalar results
    are Pinocchio's."""
    from generator.runtime.library import compile_model
    fixed = load_urdf(erd_path(SOLO12), name="solo12", contacts=",".join(FEET))
    arm = compile_model(with_twin(fixed), tmp_path, extra_flags=FLAGS, lanes=2)
    engine = PinocchioArm.from_urdf(erd_path(SOLO12), fixed)
    rng = np.random.default_rng(3)
    Q, V, T = (rng.uniform(-2, 2, (5, 12)) for _ in range(3))
    masks = np.array([[1, 1, 0, 1, 0], [1, 0, 0, 0, 1], [0, 0, 0, 0, 0], [1, 1, 1, 1, 0], [0, 1, 0, 1, 1.0]])
    arm.use_simd = False
    scalar = arm.contact_dynamics_status(Q, V, T, masks)
    arm.use_simd = True
    for threads in (1, 2):
        batch = arm.contact_dynamics_status(Q, V, T, masks, threads=threads)
        assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(batch, scalar))
    qdd, lam, status = scalar
    assert list(status) == [STATUS_OK, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK, STATUS_OK, STATUS_OK]
    for k in (0, 2, 3):
        want_qdd, want_lam = engine.contact_dynamics(Q[k], V[k], T[k], masks[k, :4])
        assert close(qdd[k], want_qdd) and close(lam[k, :12], want_lam)
