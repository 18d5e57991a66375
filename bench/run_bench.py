#!/usr/bin/env python3
"""Benchmark driver: generated C vs Pinocchio (C++) vs MuJoCo (C), the floor, and generation cost.

Run with the project venv (``make bench`` does): ``.venv/bin/python bench/run_bench.py``.

What it does, in order:

1. Describes the robots as **cases** (``Case``, cases.py): each gives a model, the generated C (built
   from it by ``generator.emission.render.generate``), the Pinocchio model the same robot is built
   as, optionally a MuJoCo model, and the functions to time. The planar arms of ``--ns`` and
   the robots of ``--robots`` (serial chains and trees from URDFs, Solo12 and TALOS on a
   free-flyer root with ``--floating-base``) are the cases; another robot is one more ``Case``
   with its own writers, not a new driver.
2. Builds (build.py) the reference programs once per flag set (cached by a hash of sources and
   flags): ``pinocchio_bench`` twice (header-only with the same flags as the generated C,
   and linked to the wheel's precompiled ``libpinocchio_default.so``) and ``mujoco_bench``.
   The C++ builds take a minute or two and run in the background while the generated C of
   every case and flag set is written and compiled (a separate translation unit, no LTO).
3. Times (timing.py) everything in ``--rounds`` interleaved rounds: every round runs every flag set,
   every case and every engine once, pinned to one core, so a slow phase of the machine
   lands on all of them. Each program reports, per function, the median over ``--reps`` x 8
   calls each timed alone with cold caches (``--calls cold``, a user's call, bench_common.h),
   or over ``--reps`` repetitions of ~``--target-us`` of back-to-back calls (``--calls hot``,
   throughput-style); the tables give the median of those per-round medians and their spread
   (half the range over the rounds).
   Then (unless ``--no-throughput``) the throughput table: threads_throughput.py once per
   model (planar7, the Panda) and flag set, unpinned, its threads on every core: states per
   second of the scalar loop, the vector shim at 4 and 8 lanes (the flags' width), the
   vector shim over ``--throughput-threads`` threads, Pinocchio's abaInParallel /
   rneaInParallel and mujoco.rollout at that thread count, and issue 19's targets.
4. Times ``robot-codegen generate --links N`` as a subprocess for ``--gen-ns`` (wall time
   end to end, max RSS of that child from ``os.wait4``), takes op / trig counts from
   ``generate(...).functions`` (``CFunction.operations``, never from the header text), and
   times the paper's reference formulation (symbolic 7-link H_53 and n = 4, numeric n = 15).
   Before that, the whole-body rows (wholebody.py: frames, centre of mass, A_G, contact
   dynamics of Solo12 and TALOS floating, their own programs and rounds; ``--no-wholebody``).
5. Prints (report.py) markdown tables and writes ``results.md`` and ``results.json`` under ``--out``; the
   JSON's ``report`` holds the same tables as data, which ``make bench-docs`` makes
   docs/benchmarks.json and renders into README.md and docs/benchmarks.md.

Nothing here asserts on timings: this is a measurement, not a test. The targets table says
which targets the run met, judged on the medians over the rounds against the faster of the
two Pinocchio builds (the worse ratio), at every flag set.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

# the checkout's generator, and this directory's modules: robot-codegen bench runs this file
# by path (runpy), so neither is on sys.path otherwise
sys.path[:0] = [str(Path(__file__).resolve().parents[1]), str(Path(__file__).resolve().parent)]

from build import FLAG_SETS, ROOT, Toolchain, generate_and_build, log, start_reference_builds  # noqa: E402
from cases import BENCH_NS, GEN_NS, PAPER_N, operation_counts, planar_case, spatial_cases  # noqa: E402
from generator.model.planar import uniform_model  # noqa: E402
from generator.emission.render import generate  # noqa: E402
from report import Measured, environment, write_report  # noqa: E402
import threads_throughput  # noqa: E402
from wholebody import ROBOTS as WHOLEBODY_ROBOTS, run as time_wholebody  # noqa: E402
from timing import (run_json, time_derivatives, time_generations, time_reference_formulation,  # noqa: E402
                    timed_rounds)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "build" / "bench"), help="output directory")
    ap.add_argument("--ns", default=",".join(map(str, BENCH_NS)), help="link counts to time")
    ap.add_argument("--robots", default="panda,ur5,xarm7,so101,planar_urdf7,solo12,talos,panda9",
                    help="spatial robots to time: panda, ur5, xarm7, so101 (serial chains of example-robot-data URDFs), "
                         "planar_urdf<N> (the planar arm written as URDF), solo12, talos, panda9 (trees: "
                         "Solo12, TALOS full, the Panda with its fingers); '' for none")
    ap.add_argument("--floating-base", action="store_true",
                    help="also time Solo12 and TALOS on a free-flyer root (Pinocchio's JointModelFreeFlyer), "
                         "as solo12_floating and talos_floating")
    ap.add_argument("--gen-ns", default=",".join(map(str, GEN_NS)),
                    help="link counts for generation time/memory ('' to skip)")
    ap.add_argument("--rounds", type=int, default=11,
                    help="interleaved rounds (every flag set, case and engine once a round)")
    ap.add_argument("--reps", type=int, default=31, help="timed repetitions per function and round")
    ap.add_argument("--target-us", type=float, default=300.0, help="length of one repetition, µs")
    ap.add_argument("--cflags", action="append", default=None,
                    help="optimisation flags for BOTH the generated C and Pinocchio; repeat the "
                         f"option for several flag sets (default: {' and '.join(map(repr, FLAG_SETS))})")
    ap.add_argument("--cpu", default="auto", help="core to pin timing runs to ('auto', a number, or 'none')")
    ap.add_argument("--clock", choices=("cpu", "wall"), default="cpu",
                    help="time by the timing thread's CPU time (default: what the scheduler gives other "
                         "processes on a shared machine is not counted) or by the wall clock")
    ap.add_argument("--calls", choices=("cold", "hot"), default="cold",
                    help="cold (default): what a user's call costs, each call timed alone after 1 MiB of "
                         "other memory is written (bench_common.h); hot: back-to-back calls on 256 states, "
                         "code and data warm in L1/L2 (a throughput-style number)")
    ap.add_argument("--no-formulation", action="store_true",
                    help="skip timing the paper's reference formulation (symbolic H_53 and n = 4, numeric n = 15)")
    ap.add_argument("--no-derivatives", action="store_true",
                    help="skip the derivatives' rows (bench/derivatives.py)")
    ap.add_argument("--no-wholebody", action="store_true",
                    help="skip the whole-body rows (bench/wholebody.py: Solo12 and TALOS of --robots, floating, "
                         "with their contacts)")
    ap.add_argument("--no-throughput", action="store_true",
                    help="skip the throughput table (bench/threads_throughput.py: batches, vectors, threads, rollouts)")
    ap.add_argument("--throughput-threads", type=int, default=os.cpu_count(),
                    help="the throughput table's thread count, for the generated C, Pinocchio and MuJoCo alike "
                         "(default: the cores)")
    ap.add_argument("--throughput-rounds", type=int, default=11, help="the throughput table's rounds")
    args = ap.parse_args(argv)

    out = Path(args.out).resolve()
    ns = sorted({int(x) for x in args.ns.split(",") if x.strip()} | {PAPER_N})
    gen_ns = [int(x) for x in args.gen_ns.split(",") if x.strip()]
    flag_sets = [f.strip() for f in (args.cflags or FLAG_SETS) if f.strip()] or ["-O2"]
    cases = [planar_case(n) for n in ns] + spatial_cases([r.strip() for r in args.robots.split(",") if r.strip()],
                                                         args.floating_base)
    if args.cpu == "none":
        cpu = None
    elif args.cpu == "auto":
        cpu = max(os.sched_getaffinity(0))
    else:
        cpu = int(args.cpu)
    started = time.perf_counter()
    load_start = os.getloadavg()

    # 1. reference programs, per flag set (background); 2. the generated C, compiled meanwhile
    tools = Toolchain.find()
    refs = start_reference_builds(tools, flag_sets, out)
    builds = generate_and_build(cases, flag_sets, out, tools.cc)
    ref_exes = {flags: {e: b.wait() for e, b in bs.items()} for flags, bs in refs.items()}

    # 3. timings: interleaved rounds, pinned; 3b. the derivatives (derivatives.py: its own programs)
    timing = ["--reps", str(args.reps), "--target-us", str(args.target_us), "--clock", args.clock, "--calls", args.calls]
    t_timing = time.perf_counter()
    records = timed_rounds(cases, builds, ref_exes, flag_sets, args.rounds, timing, cpu)
    derivative_md, derivative_data = ([], {}) if args.no_derivatives else \
        time_derivatives(ns, cases, tools, flag_sets, out, cpu, timing)
    robots = [r.strip() for r in args.robots.split(",") if r.strip() in WHOLEBODY_ROBOTS]
    wholebody = ("", [], {}) if args.no_wholebody or not robots else \
        time_wholebody(robots, flag_sets, out, tools, args.rounds, timing, cpu, run_json)
    # 3c. throughput on every core (threads_throughput.py, a process per model and flag set)
    throughput_md, throughput_data, throughput_targets = ([], [], []) if args.no_throughput else \
        threads_throughput.bench_step(flag_sets, out, args.throughput_threads, args.throughput_rounds, log)
    bench_s = time.perf_counter() - t_timing

    # 4. generation time / memory (nothing else running now), op counts, reference formulation
    generation, spatial_generation = time_generations(gen_ns, cases, out)
    extra_ops = {}
    for n in sorted(set(gen_ns) - set(ns)):
        log(f"operation counts for n = {n} (generate in process)")
        extra_ops[n] = operation_counts(generate(uniform_model(n)))
    formulation = [] if args.no_formulation else time_reference_formulation()

    # 5. report
    env = environment(args, cpu, flag_sets, tools, load_start)
    write_report(out, args, env, cases, records, ns, Measured(
        generation, spatial_generation, extra_ops, formulation, derivative_md, derivative_data, bench_s, started,
        *wholebody, throughput_md=throughput_md, throughput_data=throughput_data,
        throughput_targets=throughput_targets))
    return 0


if __name__ == "__main__":
    sys.exit(main())
