"""The derivatives' rows of `make bench`: the generated inverse/forward dynamics derivatives and
linearised RK4 step against Pinocchio's analytic derivatives (computeRNEADerivatives,
computeABADerivatives, and four of the latter plus the chain rule of one RK4 step in Eigen),
header-only with the same flags, for the planar arms, Panda and UR5, and the trees of --robots
(Solo12, TALOS, the Panda with its fingers; floating with --floating-base). A model with
quaternions in q (a floating base) times the two derivatives only: the Pinocchio side's RK4
chain rule adds q + a qd, which is not a step on its configuration manifold.

timing.py calls run() after the timing rounds; this module builds its two programs
(derivatives_generated_bench.c per model, derivatives_pinocchio_bench.cpp once), runs them
pinned and interleaved per model, and returns the tables (markdown) and the raw records.
"""
from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from generator.model.loaders import load_any_model
from generator.model.planar import uniform_model
from generator.model.planar_loader import chain_from_planar
from generator.emission.render import generate
from generator.model.robots import erd_path

HERE = Path(__file__).resolve().parent
FUNCTIONS = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives", "rk4_step_linearized")
PIN_NAME = {
    "inverse_dynamics_derivatives": "computeRNEADerivatives",
    "forward_dynamics_derivatives": "computeABADerivatives",
    "rk4_step_linearized": "4 ABA derivatives + chain rule (Eigen)",
}
# the targets of the derivatives issue: generated / Pinocchio
TARGETS = {"inverse_dynamics_derivatives": 0.2, "forward_dynamics_derivatives": 0.2}
def cases(ns, robots, trees):
    """(label, model, its chain for Pinocchio) per benchmarked robot; robots: name -> (URDF
    path in example-robot-data, tip link); trees: the tree cases' (name, ChainModel)."""
    out = []
    for n in ns:
        model = uniform_model(n)
        out.append((f"planar{n}", model, chain_from_planar(model)))
    for name, (path, tip) in robots.items():
        chain = load_any_model(erd_path(path), name=name, tip=tip)
        out.append((name, chain, chain))
    out += [(name, chain, chain) for name, chain in trees]
    return out


def run(ns, robots, trees, out: Path, opt, cc, cxx, pin_flags, bin_dir: Path, cpu, timing, *, CachedBuild,
        run_checked, run_json, log, write_chain_model, quaternion_offsets, nq_define):
    """Build, time and tabulate; returns (markdown, {"records": ..., "ops": ...})."""
    gen_dir, model_dir = out / "gen_derivatives", out / "models"
    gen_dir.mkdir(parents=True, exist_ok=True)
    common = [HERE / "bench_common.h", HERE / "pinocchio_model.h"]
    pin_src = HERE / "derivatives_pinocchio_bench.cpp"
    pin = CachedBuild(bin_dir / "derivatives_pinocchio_bench",
                      [*cxx, "-std=c++17", *opt, *pin_flags, str(pin_src), "-o",
                       str(bin_dir / "derivatives_pinocchio_bench")], [pin_src, *common])
    if not pin.fresh():
        log("building derivatives_pinocchio_bench (Pinocchio's derivatives header-only: a few minutes)")
    pin.start()
    builds, ops, labels, dofs, states = [], {}, [], {}, {}
    gen_src = HERE / "derivatives_generated_bench.c"
    for label, model, chain in cases(ns, robots, trees):
        write_chain_model(chain, model_dir / f"{label}_chain.txt")
        t0 = time.perf_counter()
        g = generate(model)
        vdir = gen_dir / label
        g.write(vdir)
        name = model.name
        ops[label] = {f.name: {"ops": f.operations, **f.operation_kinds} for f in g.functions}
        log(f"generated {label} ({time.perf_counter() - t0:.2f} s)")
        exe = bin_dir / f"derivatives_gen_{label}"
        quats = quaternion_offsets(chain)
        # with quaternions in q: the two derivatives only (module doc), where they are in q
        states[label] = ["--fns", ",".join(FUNCTIONS[:2]), "--quats", quats] if quats else []
        builds.append((exe, [*cc, "-std=c99", *opt, "-Wall", "-Wextra", f"-I{HERE}", f"-I{vdir}",
                             f"-DBENCH_PREFIX={name}", f'-DBENCH_HEADER="{name}.h"',
                             f"-DBENCH_NDOF={name.upper()}_NDOF", *nq_define(quats, name), str(gen_src),
                             str(vdir / f"{name}.c"), "-o", str(exe), "-lm"]))
        labels.append(label)
        dofs[label] = model.n
    log("compiling the generated derivatives benchmarks")
    compile_s = {}

    def build(b):
        t0 = time.perf_counter()
        run_checked(b[1], f"compiling {b[0].name}")
        compile_s[b[0].name] = time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(build, builds))
    pin_exe = pin.wait()
    records = []
    for label, (exe, _) in zip(labels, builds):
        log(f"timing the derivatives of {label}" + (f" on cpu {cpu}" if cpu is not None else ""))
        for engine_cmd in ([str(exe), *timing, *states[label]],
                           [str(pin_exe), str(model_dir / f"{label}_chain.txt"), *timing, *states[label]]):
            for r in run_json(engine_cmd, cpu):
                r["case"] = label
                records.append(r)
    return report(labels, dofs, records, ops, compile_s, {name for name, _ in trees}), {
        "records": records, "ops": ops, "compile_s": compile_s}


def report(labels, dofs, records, ops, compile_s, trees=frozenset()) -> str:
    """The table; the TARGETS lines judge the models not in `trees` (the trees' own targets are
    in the targets table, report.py)."""
    T = {(r["engine"], r["case"], r["fn"]): r["median_ns"] for r in records if r["type"] == "time"}
    V = {(r["engine"], r["case"], r["what"]): r["v"] for r in records if r["type"] == "value"}
    md = ["## Derivatives vs Pinocchio's analytic derivatives (header-only, same flags), ns/call\n",
          "Generated `inverse_dynamics_derivatives`, `forward_dynamics_derivatives` and "
          "`rk4_step_linearized` (h = 1 ms, tau held) against `computeRNEADerivatives`, "
          "`computeABADerivatives` (M^-1 made symmetric) and four of the latter plus the chain rule of "
          "the RK4 step in Eigen. Median of the repetitions of one run; ratio = generated / Pinocchio.\n"]
    rows, met = [], {fn: [] for fn in TARGETS}
    for label in labels:
        row = [label, dofs[label]]
        for fn in FUNCTIONS:
            g, p = T.get(("generated", label, fn)), T.get(("pinocchio", label, fn))
            r = None if g is None or not p else g / p
            row += [_ns(g), _ns(p), "–" if r is None else f"{r:.3f}"]
            if fn in TARGETS and r is not None and label not in trees:
                met[fn].append((label, r))
        rows.append(row)
    headers = ["model", "n"]
    for fn in FUNCTIONS:
        short = {"inverse_dynamics_derivatives": "dID", "forward_dynamics_derivatives": "dFD",
                 "rk4_step_linearized": "RK4 lin"}[fn]
        headers += [f"{short} generated", f"{short} pin ({PIN_NAME[fn]})", f"{short} ratio"]
    md.append(_table(headers, rows) + "\n")
    for fn, limit in TARGETS.items():
        bad = [f"{label} {r:.2f}" for label, r in met[fn] if r > limit]
        md.append(f"* {fn} ≤ {limit} × Pinocchio: " + ("met for every model" if not bad else
                  f"not met for {', '.join(bad)}") + "\n")
    rows = []
    for label in labels:
        o, n = ops[label], dofs[label]
        row = [label, n]
        for fn, base in (("inverse_dynamics_derivatives", "inverse_dynamics"),
                         ("forward_dynamics_derivatives", "forward_dynamics")):
            naive = 2 * n * o[base]["ops"]
            row += [o[fn]["ops"], naive, f"{o[fn]['ops'] / naive:.2f}"]
        row.append(f"{compile_s.get(f'derivatives_gen_{label}', float('nan')):.1f}")
        rows.append(row)
    md.append("### Operation counts against the naive bound 2n x (the function differentiated)\n")
    md.append(_table(["model", "n", "dID ops", "2n ID", "ratio", "dFD ops", "2n FD", "ratio",
                      "gcc s (whole model, 2 jobs)"], rows) + "\n")
    worst = {}
    for (engine, label, what), v in V.items():
        if engine != "pinocchio":
            continue
        g = V.get(("generated", label, what))
        if g is not None:
            g, v = np.asarray(g), np.asarray(v)
            worst[what] = max(worst.get(what, 0.0), float(np.max(np.abs(g - v)) / max(1.0, np.max(np.abs(v)))))
    md.append("Agreement on state 0 (max |generated - Pinocchio| / max(1, max |Pinocchio|), every model): "
              + ", ".join(f"{k} {v:.1e}" for k, v in sorted(worst.items())) + "\n")
    return "\n".join(md)


def _ns(x) -> str:
    return "–" if x is None else (f"{x:,.0f}" if x >= 100 else f"{x:.1f}")


def _table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---:" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)
