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
import json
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


def measure(model_name: str, flags: str, threads: int = 2, lane_counts=(), states: int = 4096, rollouts: int = 64,
            steps: int = 100, step: float = 1e-3, rounds: int = 11) -> dict:
    """Time every row (module docstring) and return them as data: {"rows": [{function, entry,
    threads, per_core, all_cores, vs_scalar}], ...}, rates in states (steps) per second.
    lane_counts: the vector libraries' lanes (each a vector row; the threads run the widest);
    () for the flags' default_lanes."""
    model, flag_list, T = MODELS[model_name](), tuple(flags.split()), threads
    rng = np.random.default_rng(1)
    inputs = {name: rng.uniform(-2, 2, (states, model.n)) for name in ("q", "qd", "qdd", "tau")}
    q0, qd0 = rng.uniform(-1, 1, (rollouts, model.n)), rng.uniform(-1, 1, (rollouts, model.n))
    tau = rng.uniform(-5, 5, (rollouts, steps, model.n))
    lane_counts = sorted(lane_counts or (default_lanes("double", flag_list),))
    rows = {}       # (function, row name) -> (threads, call, outputs or None)
    with tempfile.TemporaryDirectory() as tmp:
        scalar = compile_model(model, Path(tmp) / "scalar", GenerationOptions(), extra_flags=flag_list, lanes=0)
        vectors = {lanes: compile_model(model, Path(tmp) / f"vector{lanes}", GenerationOptions(),
                                        extra_flags=flag_list, lanes=lanes) for lanes in lane_counts}
        widest = max(lane_counts)
        vector = vectors[widest]
        for name in FUNCTIONS:
            rows[name, "scalar loop"] = (1, *batch_call(scalar, name, scalar._batch, inputs, states, None))
            for lanes, library in vectors.items():
                rows[name, f"vector W={lanes}"] = (1, *batch_call(library, name, library._simd, inputs, states, None))
            rows[name, f"vector + {T} threads"] = (T, *batch_call(vector, name, vector._parallel, inputs, states, T))
        for (name, t), call in pinocchio_calls(model, inputs, T).items():
            rows[name, f"Pinocchio {'aba' if name == 'forward_dynamics' else 'rnea'}InParallel, {t} thread(s)"] = (t, call, None)
        rows["rollout", "scalar rk4 loop"] = (1, *rollout_call(scalar, q0, qd0, tau, step, 1))
        for lanes, library in vectors.items():
            rows["rollout", f"vector W={lanes}"] = (1, *rollout_call(library, q0, qd0, tau, step, 1))
        rows["rollout", f"vector + {T} threads"] = (T, *rollout_call(vector, q0, qd0, tau, step, T))
        for t, call in mujoco_calls(model, q0, qd0, tau, step, T).items():
            rows["rollout", f"MuJoCo rollout, {t} thread(s)"] = (t, call, None)
        wall, cpu = {key: [] for key in rows}, {key: [] for key in rows}
        for _ in range(rounds):
            for key, (_, call, _) in rows.items():
                # one thread: its own CPU time; several: the process's (every thread's)
                clock = time.thread_time if rows[key][0] == 1 else time.process_time
                start, start_cpu = time.perf_counter(), clock()
                call()
                cpu[key].append(clock() - start_cpu)
                wall[key].append(time.perf_counter() - start)
    # the threaded results are the one-thread ones bit for bit
    for name in (*FUNCTIONS, "rollout"):
        for a, b in zip(rows[name, f"vector W={widest}"][2], rows[name, f"vector + {T} threads"][2]):
            assert np.array_equal(a, b), name
    table = []
    for name in (*FUNCTIONS, "rollout"):
        work = states if name in FUNCTIONS else rollouts * steps
        base = work / statistics.median(cpu[name, "scalar loop" if name in FUNCTIONS else "scalar rk4 loop"])
        for (function, row), seconds in cpu.items():
            if function == name:
                per_core = work / statistics.median(seconds)
                table.append({"function": FUNCTIONS.get(name, "RK4 rollout"), "entry": row, "threads": rows[function, row][0],
                              "per_core": per_core, "all_cores": work / min(wall[function, row]),
                              "vs_scalar": per_core / base})
    return {"model": model_name, "flags": flags, "threads": T, "lanes": lane_counts, "states": states,
            "rollouts": rollouts, "steps": steps, "step": step, "rounds": rounds, "rows": table}


HEADERS = ["function", "entry", "threads", "per core (CPU time)", "all cores (wall, best round)",
           "per core vs scalar loop"]


def table_rows(result: dict, model_column: bool = False) -> list[list[str]]:
    """The markdown cells of measure()'s rows (Mstates/s), with the model and flags first if
    model_column."""
    return [([result["model"], f"`{result['flags']}`"] if model_column else [])
            + [r["function"], r["entry"], str(r["threads"]), f"{r['per_core'] / 1e6:.3f}", f"{r['all_cores'] / 1e6:.3f}",
               f"{r['vs_scalar']:.2f}x"] for r in result["rows"]]


def rate(result: dict, function: str, entry: str, key: str):
    """One row's rate (key per_core or all_cores), or None where the row is missing."""
    return next((r[key] for r in result["rows"] if r["function"] == function and r["entry"] == entry), None)


# issue 19's targets: per-core forward dynamics of the vector shim over the scalar loop's at 4
# and 8 double lanes (planar7 and the Panda), and on all cores over Pinocchio's abaInParallel
# and MuJoCo's rollout (a simulated step each) at the same thread count, on the Panda
LANE_TARGETS = {4: 3.0, 8: 5.0}
ALL_CORE_TARGETS = (("FD", "Pinocchio abaInParallel, {T} thread(s)", 10.0),
                    ("RK4 rollout", "MuJoCo rollout, {T} thread(s)", 20.0))


def bench_lanes(flags: str) -> tuple[int, ...]:
    """The vector rows of a flag set in `make bench`: the target's 4 and 8 lanes where the
    flags' vectors hold them, else the flags' own width."""
    widest = default_lanes("double", tuple(flags.split()))
    return tuple(lanes for lanes in LANE_TARGETS if lanes <= widest) or (widest,)


def targets(results: list[dict]) -> list[list[str]]:
    """The targets table's rows [target, flags, measured, limit, status] of measure()'s results."""
    out = []

    def add(label, flags, value, limit):
        status = "–" if value is None else "met" if value >= limit else "**not met**"
        out.append([label, f"`{flags}`", "–" if value is None else f"{value:.2f}x", f"≥ {limit:g}", status])

    for result in results:
        for lanes in result["lanes"]:
            if lanes in LANE_TARGETS:
                scalar = rate(result, "FD", "scalar loop", "per_core")
                vector = rate(result, "FD", f"vector W={lanes}", "per_core")
                add(f"{result['model']} FD per core, {lanes} lanes / scalar loop", result["flags"],
                    vector / scalar if vector and scalar else None, LANE_TARGETS[lanes])
        if result["model"] == "panda":
            T = result["threads"]
            for function, against, limit in ALL_CORE_TARGETS:
                ours = rate(result, function, f"vector + {T} threads", "all_cores")
                theirs = rate(result, function, against.format(T=T), "all_cores")
                add(f"panda {function} all cores ({T} threads) / {against.format(T=T)}", result["flags"],
                    ours / theirs if ours and theirs else None, limit)
    return out


def bench_step(flag_sets, out: Path, threads: int, rounds: int, log=print):
    """run_bench.py's throughput step: this script once per model and flag set (a process of
    its own, unpinned: the threads take every core), its JSON kept under out/throughput/.
    Returns (markdown chunks of the report, the results, the targets' rows)."""
    import subprocess
    directory = out / "throughput"
    directory.mkdir(parents=True, exist_ok=True)
    results = []
    for flags in flag_sets:
        for model in MODELS:
            path = directory / f"{model}_{'_'.join(f.lstrip('-') for f in flags.split())}.json"
            log(f"throughput: {model} at {flags}")
            subprocess.run([sys.executable, __file__, "--model", model, f"--flags={flags}", "--threads", str(threads),
                            "--lanes", ",".join(map(str, bench_lanes(flags))), "--rounds", str(rounds),
                            "--json", str(path)], check=True, stdout=subprocess.DEVNULL)
            results.append(json.loads(path.read_text()))
    first = results[0]
    md = ["## Throughput: many states at once (issue 19)\n",
          f"States per second (millions) of a batch of {first['states']} random states through one foreign call "
          f"(bench/threads_throughput.py): the scalar loop `<name>_<f>_batch`, the vector shim `<name>_<f>_simd` at "
          f"W double lanes, the vector shim over {threads} threads (`<name>_<f>_parallel`), against Pinocchio's "
          f"abaInParallel / rneaInParallel (a ModelPool, OpenMP) at the same thread counts; the RK4 rollout is "
          f"{first['rollouts']} rollouts x {first['steps']} steps of {first['step']:g} s (`<name>_rollout_batch`) "
          f"against mujoco.rollout at the same thread count and step count, a rate counting simulated steps. "
          f"Per core: the work over the CPU time of the median of {first['rounds']} rounds (a thread's for one, "
          "the process's for several); all cores: over the wall time of the best round, which the machine's "
          "other load lowers.\n",
          "| " + " | ".join(["model", "flags", *HEADERS]) + " |\n| " + " | ".join("---" for _ in range(len(HEADERS) + 2))
          + " |\n" + "\n".join("| " + " | ".join(cells) + " |" for result in results
                                for cells in table_rows(result, model_column=True)) + "\n"]
    return md, results, targets(results)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=MODELS, default="planar7")
    ap.add_argument("--flags", default="-O2", help="compiler flags after the defaults (default -O2)")
    ap.add_argument("--threads", type=int, default=2, help="the all-cores thread count (default 2)")
    ap.add_argument("--lanes", default="", help="the vector rows' lane counts, comma-separated (default: the "
                                                "flags' widest vector; the threads run the largest)")
    ap.add_argument("--states", type=int, default=4096)
    ap.add_argument("--rollouts", type=int, default=64)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--step", type=float, default=1e-3, help="RK4 step, s")
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--json", help="also write the rows as JSON to this file (run_bench.py's throughput step)")
    args = ap.parse_args(argv)
    result = measure(args.model, args.flags, args.threads, tuple(int(x) for x in args.lanes.split(",") if x.strip()),
                     args.states, args.rollouts, args.steps, args.step, args.rounds)
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1))
    print(f"{args.model}, flags {args.flags}, {args.states} states, rollouts {args.rollouts} x {args.steps} "
          f"steps of {args.step:g} s, median of {args.rounds} rounds (Mstates/s)\n")
    print("| " + " | ".join(HEADERS) + " |")
    print("| " + " | ".join("---" for _ in HEADERS) + " |")
    for cells in table_rows(result):
        print("| " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
