#!/usr/bin/env python3
"""Throughput on one core and on all cores, states per second: forward dynamics, inverse
dynamics, H and the forward-dynamics derivatives of a batch, and an RK4 rollout, for the
planar 7-link arm or the Panda (tip panda_hand). Rows: the scalar loop <name>_<f>_batch, the
vector shim <name>_<f>_simd (generator/emission/simd.py), the threaded shim
<name>_<f>_parallel over the vector shim (generator/emission/parallel.py), and the same three
for <name>_rollout_batch (the scalar library's, rk4_step calls; the vector library's, W
rollouts at a time); against Pinocchio's abaInParallel / rneaInParallel (a ModelPool,
OpenMP) at the same thread counts and MuJoCo's `rollout` (mujoco.rollout, RK4, the torques
as qfrc_applied) at the same thread count and step count.

    .venv/bin/python bench/threads_throughput.py --model panda --flags "-O3 -march=native" --threads 2

Every round calls every entry once on the same --states random states (--rollouts x --steps
for the rollouts), each through one foreign call with preallocated outputs, so no Python
conversion is timed. Per core is the work over the CPU time (the median round; the calling
thread's for one thread, the process's for several, OpenMP's waiting made passive):
what one core does, the threads' overhead and any spinning included, and unaffected by the
machine's other load taking the core away; all cores is the work over the wall time of the
best round, which other load on a shared machine lowers (a thread that waits for a core
holds up its call). A rollout's rate counts simulated steps (each a state). The threaded
results are checked against the one-thread results, bit for bit. On a shared machine the
numbers of a short run are noisy.
"""
from __future__ import annotations

import argparse
import ctypes
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
# OpenMP's threads (Pinocchio's) sleep between parallel regions instead of spinning, which
# would count as CPU time of the calls timed after them
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from generator.emission.options import GenerationOptions  # noqa: E402
from generator.model.loaders import load_any_model  # noqa: E402
from generator.model.planar import uniform_model  # noqa: E402
from generator.runtime.library import compile_model, default_lanes  # noqa: E402

MODELS = {"planar7": lambda: uniform_model(7),
          "panda": lambda: load_any_model("erd:panda_description/urdf/panda.urdf", tip="panda_hand")}
FUNCTIONS = {"forward_dynamics": "FD", "inverse_dynamics": "ID", "mass_matrix": "H",
             "forward_dynamics_derivatives": "dFD"}
ptr = lambda a: a.ctypes.data_as(ctypes.c_void_p)


def batch_call(arm, name: str, table: dict, inputs: dict, count: int, threads: int | None):
    """(a function of no arguments making the C call, its outputs)."""
    signature = next(s for s in arm.signatures if s.name == name)
    outputs = [np.zeros((count, a.length)) for a in signature.args if not a.const]
    outputs += [np.zeros(count, dtype=np.intc)] if signature.returns.value == "int" else []
    args = [*([ctypes.c_int(threads)] if threads else []), ctypes.c_int(count),
            *(ptr(inputs[a.name]) for a in signature.args if a.const and not a.is_params), *map(ptr, outputs)]
    function = table[name]
    return lambda: function(*args), outputs


def rollout_call(arm, q0, qd0, tau, h, threads: int):
    count, steps, n = tau.shape
    outputs = [np.zeros((count, steps + 1, 2 * n)), np.zeros(count, dtype=np.intc), np.zeros(count, dtype=np.intc)]
    args = [ctypes.c_int(threads), ctypes.c_int(count), ctypes.c_int(steps), ctypes.c_double(h),
            ptr(q0), ptr(qd0), ptr(tau), ptr(outputs[0]), None, None, ptr(outputs[1]), ptr(outputs[2])]
    return lambda: arm._rollout(*args), outputs


def pinocchio_calls(model, inputs, threads: int):
    """{(function, threads): call} of Pinocchio's parallel ABA and RNEA, or {} without them."""
    import pinocchio as pin
    from generator.verification.engines import PinocchioArm
    if not hasattr(pin, "abaInParallel"):
        return {}
    pm = PinocchioArm(model).model
    if pm.nq != model.n:
        return {}           # (continuous joints: (cos, sin) coordinates)
    pool = pin.ModelPool(pm, threads)
    q, qd, qdd, tau = (np.asfortranarray(inputs[k].T) for k in ("q", "qd", "qdd", "tau"))
    out = np.asfortranarray(np.zeros_like(q))
    calls = {}
    for t in sorted({1, threads}):
        calls["forward_dynamics", t] = lambda t=t: pin.abaInParallel(t, pool, q, qd, tau, out)
        calls["inverse_dynamics", t] = lambda t=t: pin.rneaInParallel(t, pool, q, qd, qdd, out)
    return calls


def mujoco_calls(model, q0, qd0, tau, h, threads: int):
    """{threads: call} of mujoco.rollout on the same initial states, torques and step count."""
    import mujoco
    from mujoco import rollout
    from generator.verification.engines import MujocoArm
    m = MujocoArm(model).model
    m.opt.timestep, m.opt.integrator = h, mujoco.mjtIntegrator.mjINT_RK4
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    d = mujoco.MjData(m)
    initial = np.zeros((len(q0), mujoco.mj_stateSize(m, spec)))
    for k in range(len(q0)):
        d.qpos[:], d.qvel[:] = q0[k], qd0[k]
        mujoco.mj_getState(m, d, initial[k], spec)
    count, steps, _ = tau.shape
    state = np.zeros((count, steps, initial.shape[1]))
    calls = {}
    for t in sorted({1, threads}):
        datas = [mujoco.MjData(m) for _ in range(t)]
        calls[t] = lambda datas=datas, t=t: rollout.rollout(
            m, datas, initial, tau, control_spec=mujoco.mjtState.mjSTATE_QFRC_APPLIED, nstep=steps,
            state=state, persistent_pool=t > 1)
    return calls


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=MODELS, default="planar7")
    ap.add_argument("--flags", default="-O2", help="compiler flags after the defaults (default -O2)")
    ap.add_argument("--threads", type=int, default=2, help="the all-cores thread count (default 2)")
    ap.add_argument("--states", type=int, default=4096)
    ap.add_argument("--rollouts", type=int, default=64)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--step", type=float, default=1e-3, help="RK4 step, s")
    ap.add_argument("--rounds", type=int, default=11)
    args = ap.parse_args(argv)
    model, flags, T = MODELS[args.model](), tuple(args.flags.split()), args.threads
    rng = np.random.default_rng(1)
    inputs = {name: rng.uniform(-2, 2, (args.states, model.n)) for name in ("q", "qd", "qdd", "tau")}
    q0, qd0 = rng.uniform(-1, 1, (args.rollouts, model.n)), rng.uniform(-1, 1, (args.rollouts, model.n))
    tau = rng.uniform(-5, 5, (args.rollouts, args.steps, model.n))
    lanes = default_lanes("double", flags)
    rows = {}       # (function, row name) -> (threads, call, outputs or None)
    with tempfile.TemporaryDirectory() as tmp:
        scalar = compile_model(model, Path(tmp) / "scalar", GenerationOptions(), extra_flags=flags, lanes=0)
        vector = compile_model(model, Path(tmp) / "vector", GenerationOptions(), extra_flags=flags, lanes=lanes)
        for name in FUNCTIONS:
            rows[name, "scalar loop"] = (1, *batch_call(scalar, name, scalar._batch, inputs, args.states, None))
            rows[name, f"vector W={lanes}"] = (1, *batch_call(vector, name, vector._simd, inputs, args.states, None))
            rows[name, f"vector + {T} threads"] = (T, *batch_call(vector, name, vector._parallel, inputs, args.states, T))
        for (name, t), call in pinocchio_calls(model, inputs, T).items():
            rows[name, f"Pinocchio {'aba' if name == 'forward_dynamics' else 'rnea'}InParallel, {t} thread(s)"] = (t, call, None)
        rows["rollout", "scalar rk4 loop"] = (1, *rollout_call(scalar, q0, qd0, tau, args.step, 1))
        rows["rollout", f"vector W={lanes}"] = (1, *rollout_call(vector, q0, qd0, tau, args.step, 1))
        rows["rollout", f"vector + {T} threads"] = (T, *rollout_call(vector, q0, qd0, tau, args.step, T))
        for t, call in mujoco_calls(model, q0, qd0, tau, args.step, T).items():
            rows["rollout", f"MuJoCo rollout, {t} thread(s)"] = (t, call, None)
        wall, cpu = {key: [] for key in rows}, {key: [] for key in rows}
        for _ in range(args.rounds):
            for key, (_, call, _) in rows.items():
                # one thread: its own CPU time; several: the process's (every thread's)
                clock = time.thread_time if rows[key][0] == 1 else time.process_time
                start, start_cpu = time.perf_counter(), clock()
                call()
                cpu[key].append(clock() - start_cpu)
                wall[key].append(time.perf_counter() - start)
    # the threaded results are the one-thread ones bit for bit
    for name in (*FUNCTIONS, "rollout"):
        for a, b in zip(rows[name, f"vector W={lanes}"][2], rows[name, f"vector + {T} threads"][2]):
            assert np.array_equal(a, b), name
    print(f"{args.model}, flags {args.flags}, {args.states} states, rollouts {args.rollouts} x {args.steps} "
          f"steps of {args.step:g} s, median of {args.rounds} rounds (Mstates/s)\n")
    print("| function | entry | threads | per core (CPU time) | all cores (wall, best round) | per core vs scalar loop |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in (*FUNCTIONS, "rollout"):
        work = args.states if name in FUNCTIONS else args.rollouts * args.steps
        base = work / statistics.median(cpu[name, "scalar loop" if name in FUNCTIONS else "scalar rk4 loop"])
        for (function, row), seconds in cpu.items():
            if function == name:
                per_core, best = work / statistics.median(seconds), work / min(wall[function, row])
                print(f"| {FUNCTIONS.get(name, 'RK4 rollout')} | {row} | {rows[function, row][0]} | "
                      f"{per_core / 1e6:.3f} | {best / 1e6:.3f} | {per_core / base:.2f}x |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
