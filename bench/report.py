"""The report of `make bench`: markdown tables (printed, results.md) and results.json, whose
"report" holds the same tables as data (generator.tools.docs_tables.report_blocks), which `make
bench-docs` makes docs/benchmarks.json and renders into README.md and docs/benchmarks.md.

Ratios are taken round by round (the same phase of the machine) against the faster of the two
Pinocchio builds (the worse ratio for the generated code); the targets table judges the
medians over the rounds and says whether every round met them too.
"""
from __future__ import annotations

import json
import os
import platform
import statistics
import time
from dataclasses import dataclass, field
from importlib.metadata import version
from pathlib import Path

from build import cpu_model, log, tool_version
from cases import (FUNCTIONS, NONLINEAR_EFFECTS, PAPER_N, PIN_ENGINES, REFERENCE_FUNCTION, STEPS,
                   TREE_COMPILE_LIMITS, TREE_DERIVATIVE_TARGETS)
from generator.tools.docs_tables import report_blocks

PIN_NAME = {
    "mass_matrix": "CRBA",
    "coriolis": "RNEA(q, qd, 0), g = 0",
    "gravity": "computeGeneralizedGravity",
    "inverse_dynamics": "RNEA",
    "forward_dynamics": "ABA",
    "rk4_step": "ABA x4 in the same RK4",
    "dynamics": "CRBA + RNEA(q, qd, 0) + gravity, three calls",
    "nonlinear_effects": "nonLinearEffects",
    "nonlinear_effects_one_call": "nonLinearEffects",
    "paper_case": "ABA + the same RK4, 1000 steps",
}
GEN_NAME = {
    "mass_matrix": "H(q)",
    "coriolis": "C(q,qd)·qd",
    "gravity": "G(q)",
    "inverse_dynamics": "inverse dynamics",
    "forward_dynamics": "forward dynamics",
    "rk4_step": "one RK4 step",
    "dynamics": "H, C·qd and G in one call",
    "nonlinear_effects": "C·qd + G (coriolis + gravity, two calls)",
    "nonlinear_effects_one_call": "C·qd + G + F in one call (inverse_dynamics at qdd = 0)",
    "paper_case": "paper case (1000 RK4 steps)",
}
# Agreement between engines on the common state (relative to max(1, |value|)).
AGREE_TOL = 1e-8



def fmt_ns(x) -> str:
    if x is None:
        return "–"
    return f"{x:,.0f}" if x >= 100 else f"{x:.1f}"


def fmt_spread(s) -> str:
    """median ± half the range over the rounds"""
    if s is None:
        return "–"
    half = (s["max"] - s["min"]) / 2
    return f"{fmt_ns(s['median'])} ±{fmt_ns(half)}"


def fmt_ratio(x) -> str:
    return "–" if x is None else f"{x:.3f}"


def table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---:" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def rel_diff(a, b) -> float:
    return max(abs(x - y) / max(1.0, abs(x), abs(y)) for x, y in zip(a, b))


def summary(values):
    if not values:
        return None
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "rounds": len(values)}


class Results:
    """Per-round medians: times[(flags, engine, n, fn)] = [ns per call, one a round]."""

    def __init__(self, records):
        self.times: dict = {}
        self.values: dict = {}
        for r in records:
            key = (r["flags"], r["engine"], r["n"])
            if r["type"] == "time":
                self.times.setdefault(key + (r["fn"],), {})[r["round"]] = r["median_ns"]
            elif r["type"] == "value":
                self.values.setdefault(key + (r["what"],), r["v"])

    def stat(self, flags, engine, n, fn):
        rounds = self.times.get((flags, engine, n, fn))
        return summary(list(rounds.values())) if rounds else None

    def med(self, flags, engine, n, fn):
        s = self.stat(flags, engine, n, fn)
        return None if s is None else s["median"]

    def ratio(self, flags, n, fn, against, engine="generated"):
        """generated / `against` per round (same round, so the same phase of the machine);
        `against` may be a tuple of engines: the faster of them in each round (the worse ratio)."""
        gen = self.times.get((flags, engine, n, fn))
        if not gen:
            return None
        reference = REFERENCE_FUNCTION.get(fn, fn)
        others = [self.times.get((flags, e, n, reference)) for e in (against if isinstance(against, tuple)
                                                                      else (against,))]
        if not all(others):
            return None
        per_round = [gen[r] / min(o[r] for o in others) for r in gen if all(r in o for o in others)]
        return summary(per_round)


def fmt_ratio_stat(s) -> str:
    """median ratio over the rounds, and its worst round"""
    if s is None:
        return "–"
    return f"{s['median']:.3f} (≤ {s['max']:.3f})"


def _fd_shapes_table(R, cases, flag_sets, first: str) -> str:
    """Both forward-dynamics shapes of every case that times them (Case.fd_variants), side by
    side with their op counts and the shape auto picks; `first` heads the case column (its n
    for the planar arms, its name for the spatial robots)."""
    rows = []
    for case in cases:
        if not case.fd_variants:
            continue
        for flags in flag_sets:
            l = R.med(flags, "generated_ldlt", case.key, "forward_dynamics")
            a = R.med(flags, "generated_aba", case.key, "forward_dynamics")
            faster = "–" if l is None or a is None else ("ldlt" if l < a else "aba")
            rows.append([case.n if case.planar else case.name, f"`{flags}`",
                         fmt_spread(R.stat(flags, "generated_ldlt", case.key, "forward_dynamics")),
                         fmt_spread(R.stat(flags, "generated_aba", case.key, "forward_dynamics")),
                         fmt_ratio(None if l is None or a is None else l / a),
                         case.ops["ldlt"]["forward_dynamics"]["ops"], case.ops["aba"]["forward_dynamics"]["ops"],
                         case.fd_shape, faster])
    return table([first, "flags", "ldlt", "aba", "ldlt/aba", "ldlt ops", "aba ops", "auto picks",
                  "faster (measured)"], rows)


def _planar_tables(R, planar_cases, flag_sets):
    """The planar arms' tables: n = 7, each function, the forward-dynamics shapes, the shared
    entry point, the paper case, the floor; with the floor estimates {(flags, n): (floor, H / floor)}."""
    md = []
    # headline: n = 7, every function and the paper case, every flag set
    def scaled(s, k):
        return None if s is None else {key: (v / k if key != "rounds" else v) for key, v in s.items()}

    rows = []
    for fn in (*FUNCTIONS, "paper_case"):
        k = 1e3 if fn == "paper_case" else 1.0          # the paper case in µs per run
        for flags in flag_sets:
            st = lambda engine: fmt_spread(scaled(R.stat(flags, engine, PAPER_N, fn), k))
            mj = fn in (*STEPS, "paper_case")
            rows.append([GEN_NAME[fn], f"`{flags}`", st("generated"), st("pinocchio"), st("pinocchio_so"),
                         fmt_ratio_stat(R.ratio(flags, PAPER_N, fn, PIN_ENGINES)),
                         st("mujoco") if mj else "",
                         fmt_ratio_stat(R.ratio(flags, PAPER_N, fn, "mujoco")) if mj else ""])
    md.append(f"## n = {PAPER_N}, ns per call (paper case: µs per 1000-step run)\n")
    md.append(table(["function", "flags", "generated", "pin", "pin.so", "gen / worse pin", "MuJoCo",
                     "gen / MuJoCo"], rows) + "\n")

    for fn in FUNCTIONS:
        rows = []
        for case in planar_cases:
            if fn not in case.functions:
                continue
            for flags in flag_sets:
                row = [case.n, f"`{flags}`", fmt_spread(R.stat(flags, "generated", case.n, fn)),
                       fmt_spread(R.stat(flags, "pinocchio", case.n, fn)),
                       fmt_spread(R.stat(flags, "pinocchio_so", case.n, fn)),
                       fmt_ratio_stat(R.ratio(flags, case.n, fn, PIN_ENGINES))]
                if fn in STEPS:
                    row += [fmt_spread(R.stat(flags, "mujoco", case.n, fn)),
                            fmt_ratio_stat(R.ratio(flags, case.n, fn, "mujoco"))]
                rows.append(row)
        headers = ["n", "flags", f"generated {GEN_NAME[fn]}", f"pin {PIN_NAME[fn]}", "pin.so", "gen / worse pin"]
        if fn in STEPS:
            headers += ["MuJoCo mj_step (RK4)", "gen / MuJoCo"]
        md.append(f"## {GEN_NAME[fn]} (`{fn}`) vs Pinocchio {PIN_NAME[fn]}, ns/call\n")
        md.append(table(headers, rows) + "\n")

    md.append("## Forward dynamics: both generated shapes, ns/call\n")
    md.append(_fd_shapes_table(R, planar_cases, flag_sets, "n") + "\n")

    # the shared entry point against the three calls it replaces
    rows = []
    for case in planar_cases:
        if "dynamics" not in case.functions:
            continue
        for flags in flag_sets:
            parts = [R.med(flags, "generated", case.n, fn) for fn in ("mass_matrix", "coriolis", "gravity")]
            one = R.med(flags, "generated", case.n, "dynamics")
            if one is None or None in parts:
                continue
            rows.append([case.n, f"`{flags}`", fmt_ns(sum(parts)),
                         fmt_spread(R.stat(flags, "generated", case.n, "dynamics")), fmt_ratio(one / sum(parts)),
                         fmt_ratio_stat(R.ratio(flags, case.n, "dynamics", PIN_ENGINES))])
    md.append("## One call for H, C·qd and G (`dynamics`) against the three separate calls, ns\n")
    md.append(table(["n", "flags", "mass_matrix + coriolis + gravity (sum of medians)", "dynamics",
                     "dynamics / sum", "dynamics / worse pin (three calls)"], rows) + "\n")

    # paper case
    rows = []
    for flags in flag_sets:
        ref = R.values.get((flag_sets[0], "generated", PAPER_N, "paper_final"))
        for engine, label in (("generated", "generated C, planar7_rk4_step"),
                              ("pinocchio", "Pinocchio ABA + same RK4 (C++, header-only, same flags)"),
                              ("pinocchio_so", "Pinocchio ABA + same RK4 (C++, wheel .so)"),
                              ("mujoco", "MuJoCo mj_step, RK4, mjcb_control (C)")):
            s = R.stat(flags, engine, PAPER_N, "paper_case")
            fin = R.values.get((flags, engine, PAPER_N, "paper_final"))
            diff = rel_diff(ref, fin) if ref and fin else None
            ratio = None if engine == "generated" else R.ratio(flags, PAPER_N, "paper_case", engine)
            rows.append([f"`{flags}`", label,
                         "–" if s is None else f"{s['median'] / 1e3:,.1f} ±{(s['max'] - s['min']) / 2e3:,.1f}",
                         "1.000" if engine == "generated" else fmt_ratio_stat(ratio),
                         "–" if diff is None else f"{diff:.1e}"])
    md.append(f"## Paper case: n = {PAPER_N}, 1000 RK4 steps, h = 1 ms, tau_i = 20 sin(2 pi t), from rest\n")
    md.append(table(["flags", "engine", "µs per 1000-step run", "generated / this",
                     "final state vs generated (max rel diff)"], rows) + "\n")

    # floor of the mass matrix
    rows = []
    floors = {}
    for case in planar_cases:
        if not case.floor:
            continue
        for flags in flag_sets:
            trig = R.med(flags, "floor", case.n, "mass_matrix_trig")
            arith = R.med(flags, "floor", case.n, "mass_matrix_arith")
            h = R.med(flags, "generated", case.n, "mass_matrix")
            if None in (trig, arith, h):
                continue
            floors[(flags, case.n)] = (trig + arith, h / (trig + arith))
            ops = case.ops["auto"]["mass_matrix"]["ops"]
            rows.append([case.n, f"`{flags}`", ops, fmt_spread(R.stat(flags, "floor", case.n, "mass_matrix_arith")),
                         f"{ops / arith:.1f}", case.floor_angles,
                         fmt_spread(R.stat(flags, "floor", case.n, "mass_matrix_trig")),
                         fmt_ns(trig + arith), fmt_spread(R.stat(flags, "generated", case.n, "mass_matrix")),
                         fmt_ratio(h / (trig + arith))])
    md.append("## Mass matrix against its floor estimate, ns/call\n")
    md.append("The floor is what the mass matrix's two halves cost when each is timed alone, in the "
              "same back-to-back loop: its arithmetic (the same generated statements, with the "
              "sin/cos read from a pool in memory: the sustained rate of this straight-line kernel, "
              "ops / ns beside it) plus its sin/cos pairs (the same inline kernel and prologue on "
              "the same angles). Their sum ignores that the arithmetic waits for the trig, so it is "
              "a floor for this code; H / floor says how close the whole function comes to it.\n")
    md.append(table(["n", "flags", "H ops", "arithmetic alone", "ops/ns", "sin/cos pairs", "their trig alone",
                     "floor (sum)", "H(q)", "H / floor"], rows) + "\n")

    return md, floors


def _cost_tables(planar_cases, extra_ops, generation, formulation):
    """Operation counts, generation as a subprocess, the paper's reference formulation."""
    md = []
    # op counts
    cost_rows = []
    names = ("mass_matrix", "coriolis_matrix", "coriolis", "gravity", "inverse_dynamics", "forward_dynamics")
    by_n = {case.n: case for case in planar_cases}
    for n in sorted(set(by_n) | set(extra_ops)):
        c = by_n[n].ops["auto"] if n in by_n else extra_ops[n]
        row = [n] + [f"{c[k]['ops']} / {c[k]['trig']}" if k in c else "–" for k in names]
        if n in by_n and by_n[n].fd_variants:
            row += [by_n[n].ops["ldlt"]["forward_dynamics"]["ops"], by_n[n].ops["aba"]["forward_dynamics"]["ops"]]
        else:
            row += ["–", "–"]
        cost_rows.append(row)
    md.append("## Operation counts (ops / sin+cos values) per generated function, from generate(...).functions\n")
    md.append(table(["n", *names[:-1], "forward_dynamics (auto)", "fd ldlt ops", "fd aba ops"], cost_rows) + "\n")

    # generation
    rows = []
    for rec in generation:
        rows.append([rec["n"], f"{rec['wall_s']:.2f}", f"{rec['wall_min_s']:.2f}", f"{rec['cli_reported_s']:.2f}",
                     f"{rec['max_rss_mib']:.0f}", f"{rec['c_bytes'] / 1024:.0f}", rec["repeats"]])
    if rows:
        md.append("## Generation: `robot-codegen generate --links N` as a subprocess\n")
        md.append(table(["n", "wall s (end to end, median)", "min", "CLI's own report s", "max RSS MiB",
                         "N.c KiB", "runs"], rows) + "\n")
    if formulation:
        md.append("## The paper's reference formulation (generator/derivation/paper_formulation.py), wall s\n")
        md.append(table(["what", "s", "once a test assertion: below"],
                        [[r["what"], f"{r['s']:.2f}", f"{r['was_asserted_below_s']:g}"] for r in formulation]) + "\n")

    return md


def _agreement(R):
    """Every engine against the generated C on the common random state."""
    md = []
    # agreement
    worst = {}
    for (flags, engine, n, what), v in R.values.items():
        if engine.startswith("generated") or what == "paper_final":
            continue
        g = R.values.get((flags, "generated", n, what))
        if g is not None:
            worst[(engine, what)] = max(worst.get((engine, what), 0.0), rel_diff(g, v))
    rows = [[e, w, f"{d:.1e}", "ok" if d <= AGREE_TOL else "**MISMATCH**"] for (e, w), d in sorted(worst.items())]
    md.append("## Agreement on a common random state (max over n and flag sets of max relative difference vs generated)\n")
    md.append(table(["engine", "quantity", "max rel diff", f"≤ {AGREE_TOL:g}"], rows) + "\n")

    return md


def operation_kinds(case, fn) -> dict:
    """{kind: count} of a timed function's generated C (nonlinear_effects: the functions it calls)."""
    kinds = {}
    parts = {"nonlinear_effects": NONLINEAR_EFFECTS, "nonlinear_effects_one_call": ("inverse_dynamics",)}
    for part in parts.get(fn, (fn,)):
        for kind, count in case.ops["auto"][part].get("kinds", {}).items():
            kinds[kind] = kinds.get(kind, 0) + count
    return kinds


def _spatial_tables(R, spatial, flag_sets, spatial_generation):
    """One table per spatial robot, and their generation from the URDF."""
    md = []
    # spatial chains (issue 9)
    for case in spatial:
        rows = []
        for fn in case.functions:
            kinds, reference = operation_kinds(case, fn), REFERENCE_FUNCTION.get(fn, fn)
            for flags in flag_sets:
                ratio = R.ratio(flags, case.key, fn, PIN_ENGINES)
                rows.append([fn, f"`{flags}`", fmt_spread(R.stat(flags, "generated", case.key, fn)),
                             fmt_spread(R.stat(flags, "pinocchio", case.key, reference)),
                             fmt_spread(R.stat(flags, "pinocchio_so", case.key, reference)), fmt_ratio_stat(ratio),
                             f"≤ {case.targets[fn]:g}" if fn in case.targets else "",
                             f"{kinds.get('mul', 0)} mul + {kinds.get('add', 0)} add" + (
                                 f" + {kinds['div']} div" if kinds.get("div") else "")])
        nv = "" if case.model is None or case.model.nv == case.n else f" ({case.model.nv} DOF)"
        md.append(f"## {case.label}: {case.n} joints{nv}, ns per call\n")
        md.append(table(["function", "flags", "generated", "pin", "pin.so", "gen / worse pin (worst round)",
                         "target", "operations (+ sin/cos)"], rows) + "\n")
    if any(case.fd_variants for case in spatial):
        md.append("## Forward dynamics of the spatial robots and trees: both generated shapes, ns/call\n")
        md.append(_fd_shapes_table(R, spatial, flag_sets, "robot") + "\n")
    if spatial_generation:
        rows = [[rec["robot"], f"{rec['wall_s']:.2f}", f"{rec['wall_min_s']:.2f}", f"{rec['max_rss_mib']:.0f}",
                 rec["repeats"]] for rec in spatial_generation]
        md.append("## Generation from a URDF: `robot-codegen generate --model ...` as a subprocess, end to end\n")
        md.append(table(["robot", "wall s (median)", "min", "max RSS MiB", "runs"], rows) + "\n")

    return md


def _targets(R, flag_sets, planar_cases, floors, spatial, generation, spatial_generation, derivatives):
    """The targets table's rows: [target, flags, measured, limit, status]."""
    # targets
    tgt = []

    def add(label, flags, stat, limit, text=None):
        value = None if stat is None else stat["median"]
        if value is None:
            status = "–"
        elif stat["max"] <= limit:
            status = "met (every round)"
        elif value <= limit:
            status = f"met (median; worst round {stat['max']:.3f})"
        else:
            status = "**not met**"
        tgt.append([label, f"`{flags}`" if flags else "", "–" if value is None else (text or fmt_ratio_stat(stat)),
                    f"≤ {limit:g}", status])

    for flags in flag_sets:
        add(f"mass matrix n={PAPER_N} / CRBA (worse pin)", flags, R.ratio(flags, PAPER_N, "mass_matrix", PIN_ENGINES), 0.10)
        add(f"forward dynamics n={PAPER_N} / ABA (worse pin)", flags,
            R.ratio(flags, PAPER_N, "forward_dynamics", PIN_ENGINES), 0.08)
        add(f"inverse dynamics n={PAPER_N} / RNEA (worse pin)", flags,
            R.ratio(flags, PAPER_N, "inverse_dynamics", PIN_ENGINES), 0.10)
        add("paper case / MuJoCo's RK4", flags, R.ratio(flags, PAPER_N, "paper_case", "mujoco"), 0.10)
        worst_ahead = None
        for case in planar_cases:
            if case.n > 30:
                continue
            for fn in case.functions:
                s = R.ratio(flags, case.n, fn, PIN_ENGINES)
                if s is not None and (worst_ahead is None or s["median"] > worst_ahead[0]["median"]):
                    worst_ahead = (s, fn, case.n)
        if worst_ahead:
            s, fn, n = worst_ahead
            add("ahead of Pinocchio, every function, every n ≤ 30 (largest gen / worse pin)", flags, s, 1.0,
                f"{fmt_ratio_stat(s)} ({fn}, n={n})")
        if (flags, PAPER_N) in floors:
            floor, rel = floors[(flags, PAPER_N)]
            add(f"mass matrix n={PAPER_N} within 2x of its floor ({fmt_ns(floor)} ns)", flags,
                {"median": rel, "max": rel}, 2.0, f"{rel:.2f}")
    for flags in flag_sets:
        for case in spatial:
            for fn, limit in case.targets.items():
                add(f"{case.name} {fn} / Pinocchio (worse pin)", flags, R.ratio(flags, case.key, fn, PIN_ENGINES),
                    limit)
    trees = [c.name for c in spatial if c.model is not None and c.targets]
    for flags, data in derivatives.items():
        # one run per flag set (derivatives.py), against the header-only build only
        T = {(r["engine"], r["case"], r["fn"]): r["median_ns"] for r in data["records"] if r["type"] == "time"}
        for name in trees:
            for fn, limit in TREE_DERIVATIVE_TARGETS.items():
                g, p = T.get(("generated", name, fn)), T.get(("pinocchio", name, fn))
                add(f"{name} {fn} / Pinocchio (header-only pin, one run)", flags,
                    None if g is None or not p else {"median": g / p, "max": g / p}, limit)
        for name, limit in TREE_COMPILE_LIMITS.items():
            t = data["compile_s"].get(f"derivatives_gen_{name}")
            if t is not None and flags == "-O2":
                add(f"gcc -O2, {name}'s whole generated set (wall, 2 jobs at once), s", flags,
                    {"median": t, "max": t}, limit, f"{t:.1f}")
    for rec in spatial_generation:
        limits = rec.get("limits", (2.0 if rec["n"] <= 7 else 10.0, None))
        if limits is None:          # a tree without issue 20's limits (the Panda with its fingers)
            continue
        wall, rss = limits
        add(f"generation from URDF, {rec['robot']}, wall s", "", {"median": rec["wall_s"], "max": rec["wall_s"]},
            wall, f"{rec['wall_s']:.2f}")
        if rss is not None:
            add(f"generation from URDF, {rec['robot']}, max RSS MiB", "",
                {"median": rec["max_rss_mib"], "max": rec["max_rss_mib"]}, rss, f"{rec['max_rss_mib']:.0f}")
    gen_by_n = {rec["n"]: rec for rec in generation}
    for n, limit in ((7, 1.0), (30, 3.0), (100, 30.0)):
        rec = gen_by_n.get(n)
        add(f"generation LINKS={n}, wall s end to end", "",
            None if rec is None else {"median": rec["wall_s"], "max": rec["wall_s"]}, limit,
            None if rec is None else f"{rec['wall_s']:.2f}")
    return tgt


def _version(dist: str) -> str:
    try:
        return version(dist)
    except Exception:  # noqa: BLE001
        return "?"


def environment(args, cpu, flag_sets, tools, load_start) -> dict:
    """The machine, the tools and the run's settings (results.json "environment")."""
    return {
        "cpu": cpu_model(), "pinned_cpu": cpu, "cc": tool_version(tools.cc[:1]), "cxx": tool_version(tools.cxx[:1]),
        "flag_sets": flag_sets, "python": platform.python_version(),
        "pinocchio": _version("pin"), "mujoco": _version("mujoco"), "eigen": str(tools.eigen),
        "rounds": args.rounds, "reps": args.reps, "target_us": args.target_us, "clock": args.clock,
        "calls": args.calls,
        "loadavg_start": load_start, "loadavg_end": os.getloadavg(), "cores": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
    }


@dataclass
class Measured:
    """What a run measured besides the rounds' records (timing.py)."""
    generation: list            # robot-codegen generate --links N, per N
    spatial_generation: list    # the same from a URDF
    extra_ops: dict             # n -> op counts, for the --gen-ns sizes not timed
    formulation: list           # the paper's reference formulation
    derivative_md: list         # the derivatives' tables, one per flag set
    derivative_data: dict       # their raw records
    bench_s: float              # the timings' wall time
    started: float              # time.perf_counter() at the start of the run
    wholebody_md: str = ""      # the whole-body tables (wholebody.py)
    wholebody_targets: list = field(default_factory=list)   # their rows of the targets table
    wholebody_data: dict = field(default_factory=dict)      # their raw records and op counts
    # the throughput step (threads_throughput.bench_step): its tables, results and targets' rows
    throughput_md: list = field(default_factory=list)
    throughput_data: list = field(default_factory=list)
    throughput_targets: list = field(default_factory=list)


def write_report(out: Path, args, env, cases, records, ns, m: Measured) -> None:
    """Print the tables and write results.md and results.json under `out`."""
    cpu, flag_sets, load_start = env["pinned_cpu"], env["flag_sets"], env["loadavg_start"]
    planar_cases = [c for c in cases if c.planar]
    spatial = [c for c in cases if not c.planar]
    R = Results(records)
    md = []
    md.append("# Benchmark: generated C vs Pinocchio vs MuJoCo\n")
    md.append(
        f"CPU: {env['cpu']}; timing runs pinned to cpu {cpu}. Compilers: {env['cc']} / {env['cxx']}. "
        f"Flag sets, each for the generated C **and** Pinocchio's header-only build (plus -DNDEBUG): "
        f"{', '.join(f'`{f}`' for f in flag_sets)}. Pinocchio {env['pinocchio']}, MuJoCo {env['mujoco']}. "
        f"Load average (1 min) at start / end: {load_start[0]:.2f} / {env['loadavg_end'][0]:.2f} on "
        f"{os.cpu_count()} cores. {args.rounds} interleaved rounds (every flag set, robot and engine once "
        # 8 = bench_common.h's BENCH_COLD_CALLS per repetition
        + (f"a round); in each, a function's time is the median over {args.reps} × 8 calls, each "
           "timed alone (rdtsc between lfences, the TSC calibrated against the clock) after 1 MiB "
           "of other memory was written, so its code and data come from L3 as in a control loop "
           "that does other work between calls (a user's call; `--calls hot` times the hot loop "
           "instead), on one pre-generated random state (q in [-π, π]), ns per call"
           if args.calls == "cold" else
           f"a round); in each, a function's time is the median over {args.reps} repetitions of "
           f"~{args.target_us:.0f} µs of back-to-back calls (a hot loop: code and data warm in L1/L2, "
           "a throughput-style number; the default `--calls cold` times a user's call) on 256 "
           "pre-generated random states (q in [-π, π]), ns per call, "
           + ("by the timing thread's CPU time (time the scheduler gives to other processes is not "
              "counted)" if args.clock == "cpu" else "by the wall clock"))
        + ". Tables give the **median over the rounds ± half their range**. "
        "`pin` = Pinocchio compiled header-only in the benchmark with the same flags; `pin.so` = "
        "Pinocchio's precompiled instantiations in the wheel's libpinocchio_default.so (its own "
        "compile flags; no -m flags in its harness, to keep the wheel's Eigen ABI). **gen / worse** "
        "is generated ÷ the faster of pin and pin.so, taken round by round: the median over the "
        "rounds and, after ≤, the worst round.\n")
    planar_md, floors = _planar_tables(R, planar_cases, flag_sets)
    md += planar_md
    md += _cost_tables(planar_cases, m.extra_ops, m.generation, m.formulation)
    md += _agreement(R)
    md += _spatial_tables(R, spatial, flag_sets, m.spatial_generation)
    tgt = _targets(R, flag_sets, planar_cases, floors, spatial, m.generation, m.spatial_generation,
                   m.derivative_data)
    md += m.derivative_md
    if m.wholebody_md:
        md.append(m.wholebody_md)
    tgt += m.wholebody_targets
    md += m.throughput_md
    tgt += m.throughput_targets
    md.append("## Targets\n")
    md.append("Ratios are judged on the median over the rounds of generated / the faster Pinocchio build "
              "(the worse ratio), at every flag set; \"every round\" means the worst round met it too."
              + (" The throughput rows (≥) are rates' ratios of the throughput table." if m.throughput_targets else "")
              + "\n")
    md.append(table(["target", "flags", "measured", "limit", "status"], tgt) + "\n")
    md.append(f"Benchmark timings took {m.bench_s:.0f} s; total run {time.perf_counter() - m.started:.0f} s.\n")

    text = "\n".join(md)
    (out / "results.md").write_text(text)
    (out / "results.json").write_text(json.dumps({
        "environment": env, "ns": ns, "records": records,
        # the tables above as data: what `make bench-docs` renders README.md and docs/ from
        "report": report_blocks(text),
        # keyed by model name: the Panda and planar7 both have 7 joints
        "ops": {c.name: c.ops for c in cases} | {f"planar{n}": {"auto": o} for n, o in m.extra_ops.items()},
        "fd_auto_shape": {c.name: c.fd_shape for c in cases}, "generation": m.generation,
        "reference_formulation": m.formulation, "targets": tgt, "derivatives": m.derivative_data,
        "wholebody": m.wholebody_data,
        "throughput": m.throughput_data,
    }, indent=1))
    print(text)
    log(f"wrote {out / 'results.md'} and {out / 'results.json'}")
