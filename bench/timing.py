"""Timing for `make bench`: interleaved rounds, pinned to one core (bench/README.md, "How it is
made fair"): every round runs every flag set, every case and every engine once, so a slow
phase of the machine lands on all of them; each program reports, per function, the median
over --reps repetitions (the tables take the median over the rounds, report.py). Then the
derivatives' rows (derivatives.py), the generation's wall time and memory as a subprocess,
and the paper's reference formulation.
"""
from __future__ import annotations

import json
import os
import re
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy as sp

import derivatives
from build import CachedBuild, PAPER_DEFINES, flag_options, flags_bin_dir, log, nq_define, run_checked
from cases import PIN_ENGINES, SPATIAL, STEPS, TREE_GENERATION_LIMITS, quaternion_offsets, write_chain_model
from generator.derivation.paper_formulation import (
    joint_symbols, paper_mass_matrix, paper_terms, paper_terms_for_model, symbolic_link_parameters)
from generator.model.planar import uniform_model
from generator.model.random_chain import random_chain
from generator.model.robots import erd_path


def pin_to_cpu(cpu):
    if cpu is None:
        return None
    return lambda: os.sched_setaffinity(0, {cpu})


def run_json(cmd: list[str], cpu) -> list[dict]:
    res = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=pin_to_cpu(cpu))
    if res.returncode != 0:
        raise SystemExit(f"bench: {shlex.join(cmd)} failed ({res.returncode}):\n{res.stderr[-4000:]}")
    if res.stderr.strip():
        log(res.stderr.strip())
    return [json.loads(line) for line in res.stdout.splitlines() if line.startswith("{")]


# Runs CMD as a child of this small helper and reports the child's wall time and peak RSS.
# The helper matters: a child forked straight from the driver (vfork + exec) inherits the
# driver's RSS high-water mark into its ru_maxrss; one forked from a ~10 MiB helper does not
# (the helper's own size is the floor of what can be measured).
_TIMER = """
import json, os, sys, time
t0 = time.perf_counter()
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
wall = time.perf_counter() - t0
with open(sys.argv[1], "w") as f:
    json.dump({"wall_s": wall, "maxrss_kib": usage.ru_maxrss,
               "exit": os.waitstatus_to_exitcode(status)}, f)
"""


def time_generation(n, out_dir: Path, repeats: int, model_args=None, name=None) -> dict:
    """`robot-codegen generate --links n` (or with `model_args`, e.g. a URDF and its tip) as a
    child process: wall time and its max RSS."""
    exe = Path(sys.executable).with_name("robot-codegen")
    cmd = [str(exe), "generate", *(model_args or ["--links", str(n)]), "--out", str(out_dir)]
    walls, rss, reported = [], [], []
    for _ in range(repeats):
        with tempfile.NamedTemporaryFile("r", suffix=".json") as res:
            proc = subprocess.run([sys.executable, "-I", "-S", "-c", _TIMER, res.name, *cmd],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            info = json.loads(Path(res.name).read_text() or "{}")
        if proc.returncode != 0 or info.get("exit") != 0:
            raise SystemExit(f"bench: {shlex.join(cmd)} failed:\n{proc.stderr}")
        walls.append(info["wall_s"])
        rss.append(info["maxrss_kib"] / 1024.0)          # KiB -> MiB on Linux
        m = re.search(r"([\d.]+) s\)\s*$", proc.stderr.strip())
        reported.append(float(m.group(1)) if m else float("nan"))
    source = out_dir / f"{name or f'planar{n}'}.c"
    return {"n": n, "wall_s": statistics.median(walls), "wall_min_s": min(walls), "wall_all_s": walls,
            "max_rss_mib": max(rss), "cli_reported_s": statistics.median(reported),
            "c_bytes": source.stat().st_size, "repeats": repeats}


def time_reference_formulation() -> list[dict]:
    """The paper's trace formulation (the reference path the tests check against): the
    7-link H_53 and the n = 4 terms symbolically, n = 15 numerically (numpy), wall time in
    this process. These were timing assertions in tests/paper/test_paper_formulation.py; the
    benchmark reports them instead."""
    out = []
    a, m = sp.symbols("a1:8", positive=True), sp.symbols("m1:8", positive=True)
    t0 = time.perf_counter()
    paper_mass_matrix(7, a, m, [x / 2 for x in a], [mi * x**2 / 12 for mi, x in zip(m, a)],
                      joint_symbols(7), "sympy", entries=[(4, 2), (2, 4)])
    out.append({"what": "symbolic H_53 and H_35 of the paper's 7-link arm (sympy)",
                "s": time.perf_counter() - t0, "was_asserted_below_s": 30.0})
    t0 = time.perf_counter()
    L, M, C, I, g = symbolic_link_parameters(4)
    paper_terms(4, L, M, C, I, g, joint_symbols(4), "sympy")
    out.append({"what": "symbolic H, D3, G, n = 4 (sympy)", "s": time.perf_counter() - t0,
                "was_asserted_below_s": 10.0})
    model = uniform_model(15)
    q = np.random.default_rng(15).uniform(-np.pi, np.pi, 15)
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        paper_terms_for_model(model, q, "numpy")
        runs.append(time.perf_counter() - t0)
    out.append({"what": "numeric H, D3, G, n = 15 (numpy, median of 3)", "s": statistics.median(runs),
                "was_asserted_below_s": 2.0})
    return out


def timed_rounds(cases, builds, ref_exes, flag_sets, rounds: int, timing: list[str], cpu) -> list[dict]:
    """Every program's JSON records over `rounds` interleaved rounds (the values, for the
    agreement check, in the first round only)."""
    records = []
    for rnd in range(rounds):
        log(f"round {rnd + 1}/{rounds}" + (f" on cpu {cpu}" if cpu is not None else ""))
        for flags in flag_sets:
            for case in cases:
                values = [] if rnd == 0 else ["--no-values"]
                paper = ["--paper"] if case.paper else []
                fns = ["--fns", ",".join(case.functions)]
                runs = []
                for b in builds:
                    if b.flags != flags or b.case is not case:
                        continue
                    if b.engine == "generated":
                        runs.append((b.engine, [str(b.exe), *timing, *fns, *paper, *values, *case.state_args()]))
                    elif b.engine == "floor":
                        runs.append((b.engine, [str(b.exe), *timing, "--no-values"]))
                    else:
                        runs.append((b.engine, [str(b.exe), *timing, "--fns", "forward_dynamics", "--no-values",
                                                *case.state_args()]))
                for engine in PIN_ENGINES:
                    runs.append((engine, [str(ref_exes[flags][engine]), *case.pin_args, *timing, *fns,
                                          *paper, *values, *case.state_args()]))
                steps = [f for f in STEPS if f in case.functions]
                if case.mj_args and steps:
                    runs.append(("mujoco", [str(ref_exes[flags]["mujoco"]), *case.mj_args, *timing,
                                            "--fns", ",".join(steps), *paper, *values]))
                for engine, cmd in runs:
                    for r in run_json(cmd, cpu):
                        r.update(engine=engine if engine.startswith(("generated_", "floor")) else r["engine"],
                                 flags=flags, round=rnd, case=case.name, n=case.key)
                        records.append(r)
    return records


def time_derivatives(ns, cases, tools, flag_sets, out: Path, cpu, timing: list[str]) -> tuple[list[str], dict]:
    """The derivatives' tables (markdown, one per flag set) and raw records (derivatives.py),
    for the planar arms of `ns`, SPATIAL's chains and the tree cases among `cases`."""
    derivative_md, derivative_data = [], {}
    trees = [(c.name, c.model) for c in cases if c.model is not None]
    for flags in flag_sets:
        text, derivative_data[flags] = derivatives.run(
            ns, SPATIAL, trees, out, flag_options(flags) + PAPER_DEFINES, tools.cc, tools.cxx, tools.pin_includes(),
            flags_bin_dir(out, flags), cpu, timing,
            CachedBuild=CachedBuild, run_checked=run_checked, run_json=run_json, log=log,
            write_chain_model=write_chain_model, quaternion_offsets=quaternion_offsets, nq_define=nq_define)
        derivative_md.append(text.replace("ns/call\n", f"ns/call, `{flags}`\n", 1))
    return derivative_md, derivative_data


def time_generations(gen_ns, cases, out: Path) -> tuple[list[dict], list[dict]]:
    """`robot-codegen generate` timed as a subprocess (nothing else running now): the planar
    arms of `gen_ns`, and with spatial robots among `cases` the URDF chains, a random 30-joint
    chain and the tree cases (every function each, as the CLI generates them)."""
    generation, spatial_generation = [], []
    with tempfile.TemporaryDirectory(prefix="gen-timing-", dir=out) as tmp:
        for n in gen_ns:
            log(f"timing robot-codegen generate --links {n}")
            generation.append(time_generation(n, Path(tmp) / f"n{n}", repeats=5 if n <= 30 else 1))
        if any(not c.planar for c in cases):
            for name, (path, tip) in SPATIAL.items():
                log(f"timing robot-codegen generate --model {name}'s URDF" + (f" --tip {tip}" if tip else ""))
                spatial_generation.append(dict(time_generation(
                    7, Path(tmp) / name, 5, ["--model", str(erd_path(path)), "--name", name,
                                             *(["--tip", tip] if tip else [])], name), robot=f"{name} (URDF)"))
            chain = random_chain(30, 5)
            (Path(tmp) / "chain30.urdf").write_text(chain.urdf)
            (Path(tmp) / "chain30.toml").write_text(chain.overlay_toml("chain30.urdf", name="chain30"))
            log("timing robot-codegen generate --model a random 30-joint chain")
            spatial_generation.append(dict(time_generation(
                30, Path(tmp) / "chain30", 1, ["--model", str(Path(tmp) / "chain30.toml")], "chain30"),
                robot="random 30-joint chain (URDF + overlay)"))
        for case in cases:
            if case.generation is None:
                continue
            log(f"timing robot-codegen generate {' '.join(case.generation)}")
            spatial_generation.append(dict(time_generation(
                case.n, Path(tmp) / case.name, 3 if case.n <= 20 else 1, case.generation, case.name),
                robot=f"{case.name} (URDF tree)", limits=TREE_GENERATION_LIMITS.get(case.name)))
    return generation, spatial_generation
