#!/usr/bin/env python3
"""Throughput of the batch entry points, states per second on one core: the scalar loop
<name>_<f>_batch against the vector shim <name>_<f>_simd (generator/emission/simd.py) at each
lane count, for the planar 7-link arm or the Panda (tip panda_hand), at one flag set.

    .venv/bin/python bench/simd_throughput.py --model panda --flags="-O3 -march=native" --lanes 2,4,8

Each library is built by generator.runtime.library.compile_model (lanes 0: the scalar loop
alone); the process is pinned to one core; every round calls every function of every build
once on the same --states random states (C calls through ctypes, the outputs preallocated, so
that no Python conversion is timed), and the report gives per function the median over the
rounds of states per second and the median of each round's ratio to the scalar loop's (paired:
a round's load on a shared machine falls on both). Every vector result is checked against the
scalar loop's, bit for bit unless the flags enable FMA (then to 1e-13, simd.py says why).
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

from generator.emission.options import GenerationOptions  # noqa: E402
from generator.model.loaders import load_any_model  # noqa: E402
from generator.model.planar import uniform_model  # noqa: E402
from generator.runtime.library import compile_model  # noqa: E402

MODELS = {"planar7": lambda: uniform_model(7),
          "panda": lambda: load_any_model("erd:panda_description/urdf/panda.urdf", tip="panda_hand")}
FUNCTIONS = ("forward_dynamics", "inverse_dynamics", "mass_matrix", "forward_dynamics_derivatives")


def entry(arm, name: str, lanes: int, inputs: dict, count: int):
    """(C function, its arguments, its output arrays) of one batch call."""
    signature = next(s for s in arm.signatures if s.name == name)
    ptr = lambda a: a.ctypes.data_as(ctypes.c_void_p)
    outputs = [np.zeros((count, a.length)) for a in signature.args if not a.const]
    status = [np.zeros(count, dtype=np.intc)] if signature.returns.value == "int" else []
    args = [ctypes.c_int(count), *(ptr(inputs[a.name]) for a in signature.args if a.const and not a.is_params),
            *map(ptr, outputs), *map(ptr, status)]
    return (arm._simd if lanes else arm._batch)[name], args, outputs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=MODELS, default="planar7")
    ap.add_argument("--flags", default="-O2", help="compiler flags after the defaults (default -O2; --flags=\"...\")")
    ap.add_argument("--lanes", default="2,4,8", help="lane counts of the vector shim, comma-separated")
    ap.add_argument("--states", type=int, default=4096)
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    model, flags = MODELS[args.model](), tuple(args.flags.split())
    lane_counts = [0] + [int(x) for x in args.lanes.split(",")]
    rng = np.random.default_rng(1)
    inputs = {name: rng.uniform(-2, 2, (args.states, model.n)) for name in ("q", "qd", "qdd", "tau")}
    calls = {}
    with tempfile.TemporaryDirectory() as tmp:
        for lanes in lane_counts:
            start = time.perf_counter()
            arm = compile_model(model, Path(tmp) / str(lanes), GenerationOptions(), extra_flags=flags, lanes=lanes)
            print(f"# built lanes {lanes} in {time.perf_counter() - start:.1f} s", file=sys.stderr)
            for name in FUNCTIONS:
                calls[name, lanes] = entry(arm, name, lanes, inputs, args.states)
        rates = {key: [] for key in calls}
        for _ in range(args.rounds):
            for key, (function, call_args, _) in calls.items():
                start = time.perf_counter()
                function(*call_args)
                rates[key].append(args.states / (time.perf_counter() - start))
    fused = any(f.startswith(("-march", "-mfma")) for f in flags)
    for name in FUNCTIONS:
        scalar = calls[name, 0][2]
        for lanes in lane_counts[1:]:
            for a, b in zip(calls[name, lanes][2], scalar):
                assert np.array_equal(a, b) or (fused and np.allclose(a, b, rtol=1e-13, atol=1e-13)), (name, lanes)
        ratio = lambda lanes: statistics.median(v / s for v, s in zip(rates[name, lanes], rates[name, 0]))
        cells = [f"scalar {statistics.median(rates[name, 0]) / 1e6:.2f}"] + [
            f"W={lanes} {statistics.median(rates[name, lanes]) / 1e6:.2f} ({ratio(lanes):.2f}x)"
            for lanes in lane_counts[1:]]
        print(f"| {args.model} | {args.flags} | {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
