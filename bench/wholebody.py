#!/usr/bin/env python3
"""The whole-body rows of `make bench` (issue 21): the generated frame kinematics, centre of mass,
centroidal momentum matrix and contact dynamics of Solo12 (its four feet, point contacts) and
TALOS full (its two soles, welded), both on a free-flyer root, against Pinocchio's algorithms,
header-only with the same flags and the wheel's libpinocchio_default.so, at every flag set:

=============================  ==================================================================
generated                      Pinocchio
=============================  ==================================================================
frame_placements               framesForwardKinematics
frame_jacobians                computeJointJacobians + getFrameJacobian (LOCAL_WORLD_ALIGNED) per frame
frame_accelerations_drift      forwardKinematics(q, v, 0) + getFrameClassicalAcceleration per frame
center_of_mass                 jacobianCenterOfMass (the centre of mass comes with it)
centroidal_momentum_matrix     ccrba
centroidal_momentum_drift      dccrba, then dA_G v
contact_dynamics, all active   the faster of constraintDynamics (RigidConstraintModels, no
                               proximal damping) and the KKT forwardDynamics on crba,
                               nonLinearEffects and the contacts' Jacobians and drifts
contact_dynamics, changing     the same function, call k with the k-th subset of the contacts
mask                           (all 16 for four feet, cycled); judged against its all-active time
=============================  ==================================================================

The frames are the CLI's default (a floating base's leaf links: Solo12's four feet; TALOS's
feet, grippers' fingers, head and so on). Interleaved rounds as the main rounds (timing.py):
each round runs every flag set, robot and engine once, pinned; ratios are taken round by round
against the faster Pinocchio build (and, for the contact dynamics, the faster of its two
algorithms) in that round. The programs: wholebody_generated_bench.c (per robot and flag set),
wholebody_pinocchio_bench.cpp (twice per flag set), reading the robot as write_chain_model
writes it plus a file of its frames and contacts (write_frames).

run_bench.py calls run() after the main rounds (--no-wholebody skips it). Standalone, for a
partial run: ``python bench/wholebody.py --robots solo12 --rounds 5`` (``--build-only``: build
and cache the programs, generation included, without timing them).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

from build import (FLAG_SETS, PAPER_DEFINES, PIN_DEFINES, CachedBuild, Toolchain, flag_options,  # noqa: E402
                   flags_bin_dir, log, run_checked)
from cases import PIN_ENGINES, quaternion_offsets, write_chain_model  # noqa: E402
from generator.emission.render import generate  # noqa: E402
from generator.model.loaders import load_any_model  # noqa: E402
from generator.model.robots import erd_path  # noqa: E402

# (URDF, the loader's options): floating, with their contacts (the frames: the CLI's default)
ROBOTS = {
    "solo12": ("solo_description/robots/solo12.urdf",
               {"floating_base": True, "contacts": "FL_FOOT,FR_FOOT,HL_FOOT,HR_FOOT"}),
    "talos": ("talos_data/robots/talos_full_v2.urdf",
              {"mimic": "independent", "floating_base": True, "contacts": "left_sole_link:6d,right_sole_link:6d"}),
}
FUNCTIONS = ("frame_placements", "frame_jacobians", "frame_accelerations_drift", "center_of_mass",
             "centroidal_momentum_matrix", "centroidal_momentum_drift", "contact_dynamics")
PIN_NAME = {
    "frame_placements": "framesForwardKinematics",
    "frame_jacobians": "computeJointJacobians + getFrameJacobian per frame",
    "frame_accelerations_drift": "forwardKinematics(q, v, 0) + getFrameClassicalAcceleration per frame",
    "center_of_mass": "jacobianCenterOfMass",
    "centroidal_momentum_matrix": "ccrba",
    "centroidal_momentum_drift": "dccrba (then dA_G v)",
    "contact_dynamics": "the faster of constraintDynamics and the KKT forwardDynamics",
}
# Pinocchio's two contact-dynamics algorithms (wholebody_pinocchio_bench.cpp): the reference is the faster
CONTACT_REFERENCES = ("contact_dynamics_constrained", "contact_dynamics_kkt")
MASK = "contact_dynamics_mask"
# issue 21: generated / the faster Pinocchio build (Solo12 and TALOS, every flag set), and the
# changing mask against the all-active time
TARGETS = {"frame_jacobians": 0.25, "centroidal_momentum_matrix": 0.25, "contact_dynamics": 0.25}
MASK_TARGET = 1.10
AGREE_TOL = 1e-8


def load(name: str):
    path, options = ROBOTS[name]
    return load_any_model(erd_path(path), name=f"{name}_floating", **options)


def write_frames(chain, path: Path) -> None:
    """wholebody_pinocchio_bench.cpp's FRAMES file: "K C", per generated frame its parent joint in
    Pinocchio's numbering (body + 1, 0 the universe) and placement in that joint's frame, per
    contact the same and its dimension."""
    def placement(frame):
        return " ".join(repr(float(x)) for x in (*frame.placement.rotation, *frame.placement.translation))

    frames = chain.generated_frames
    lines = [f"{len(frames)} {len(chain.contacts)}"]
    lines += [f"{f.body + 1} {placement(f)}" for f in frames]
    lines += [f"{c.frame.body + 1} {c.dimension} {placement(c.frame)}" for c in chain.contacts]
    path.write_text("\n".join(lines) + "\n")


def _source_digest(chain) -> str:
    """What the generated files depend on: the model and the generator's sources and templates."""
    h = hashlib.sha256(chain.digest().encode())
    root = HERE.parent
    for p in sorted([*(root / "generator").rglob("*.py"), *(root / "templates").rglob("*.j2")]):
        h.update(p.read_bytes())
    return h.hexdigest()


def generated(chain, gen_dir: Path) -> tuple[Path, dict]:
    """The chain's generated files under gen_dir/<name> (kept while model and generator are the
    same) and their op counts {function: ops} (CFunction.operations, kept beside them)."""
    vdir = gen_dir / chain.name
    stamp, key, counts = vdir / "stamp", _source_digest(chain), vdir / "operations.json"
    if not (stamp.is_file() and stamp.read_text() == key and counts.is_file()):
        t0 = time.perf_counter()
        g = generate(chain)
        g.write(vdir)
        counts.write_text(json.dumps({f.name: f.operations for f in g.functions}))
        stamp.write_text(key)
        log(f"generated {chain.name} with its frames and contacts ({time.perf_counter() - t0:.1f} s)")
    return vdir, json.loads(counts.read_text())


def build(names, flag_sets, out: Path, tools: Toolchain):
    """{(flags, name): generated exe}, {flags: {engine: pin exe}}, {name: (chain, pin args, frames
    file, op counts)}."""
    gen_dir, model_dir = out / "gen_wholebody", out / "models"
    model_dir.mkdir(parents=True, exist_ok=True)
    common = [HERE / "bench_common.h", HERE / "pinocchio_model.h"]
    pin_src, gen_src = HERE / "wholebody_pinocchio_bench.cpp", HERE / "wholebody_generated_bench.c"
    pins = {}
    for flags in flag_sets:
        opt, bin_dir = flag_options(flags) + PAPER_DEFINES, flags_bin_dir(out, flags)
        base = [*tools.cxx, "-std=c++17", f"-I{HERE}", f"-I{tools.prefix / 'include'}", f"-I{tools.eigen}",
                *PIN_DEFINES, str(pin_src)]
        so_opt = [f for f in opt if not f.startswith("-m")]     # the wheel's ABI (build.py)
        pins[flags] = {
            "pinocchio": CachedBuild(bin_dir / "wholebody_pinocchio_bench",
                                     base + opt + ["-o", str(bin_dir / "wholebody_pinocchio_bench")],
                                     [pin_src, *common]),
            "pinocchio_so": CachedBuild(
                bin_dir / "wholebody_pinocchio_bench_so",
                base + so_opt + ["-DBENCH_PIN_SO", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-o",
                                 str(bin_dir / "wholebody_pinocchio_bench_so"), f"-L{tools.prefix / 'lib'}",
                                 "-lpinocchio_default", f"-Wl,-rpath,{tools.prefix / 'lib'}"],
                [pin_src, *common])}
    robots, gens = {}, {}
    for name in names:
        chain = load(name)
        vdir, ops = generated(chain, gen_dir)
        tree, frames = model_dir / f"{chain.name}_wholebody.txt", model_dir / f"{chain.name}_frames.txt"
        write_chain_model(chain, tree)
        write_frames(chain, frames)
        robots[name] = (chain, [str(tree)], str(frames), ops)
        P, c = chain.name.upper(), chain.name
        for flags in flag_sets:
            exe = flags_bin_dir(out, flags) / f"wholebody_gen_{c}"
            cmd = [*tools.cc, "-std=c99", *flag_options(flags), *PAPER_DEFINES, "-Wall", "-Wextra", f"-I{HERE}",
                   f"-I{vdir}", f"-DBENCH_PREFIX={c}", f'-DBENCH_HEADER="{c}.h"', f"-DBENCH_NDOF={P}_NDOF",
                   f"-DBENCH_NQ={P}_NQ", f"-DBENCH_NFRAMES={P}_NFRAMES", f"-DBENCH_NCONTACTS={P}_NCONTACTS",
                   f"-DBENCH_NCONTACT_ROWS={P}_NCONTACT_ROWS", str(gen_src), str(vdir / f"{c}.c"), "-o", str(exe),
                   "-lm"]
            gens[(flags, name)] = CachedBuild(exe, cmd, [gen_src, HERE / "bench_common.h", vdir / f"{c}.c",
                                                         vdir / f"{c}.h"])
    todo = [b for b in (*gens.values(), *(b for bs in pins.values() for b in bs.values())) if not b.fresh()]
    if todo:
        log(f"compiling {len(todo)} whole-body programs, two at a time")

    def make(b):
        b.start()
        b.wait()

    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(make, todo))
    return ({k: b.output for k, b in gens.items()}, {f: {e: b.output for e, b in bs.items()} for f, bs in pins.items()},
            robots)


def time_rounds(names, flag_sets, gens, pins, robots, rounds, timing, cpu, run_json) -> list[dict]:
    """Every program's records over `rounds` interleaved rounds (values in the first only)."""
    records = []
    for rnd in range(rounds):
        log(f"whole-body round {rnd + 1}/{rounds}" + (f" on cpu {cpu}" if cpu is not None else ""))
        for flags in flag_sets:
            for name in names:
                chain, pin_args, frames, _ = robots[name]
                common = [*timing, "--quats", quaternion_offsets(chain), *([] if rnd == 0 else ["--no-values"])]
                runs = [[str(gens[(flags, name)]), *common]]
                runs += [["env", f"BENCH_FRAMES={frames}", str(pins[flags][e]), *pin_args, *common] for e in PIN_ENGINES]
                for cmd in runs:
                    for r in run_json(cmd, cpu):
                        r.update(flags=flags, round=rnd, case=name)
                        records.append(r)
    return records


class Times:
    """times[(flags, engine, robot, fn)] = {round: ns}; the contact dynamics' reference per
    engine is the faster of its two algorithms in each round."""

    def __init__(self, records):
        self.t, self.v = {}, {}
        for r in records:
            if r["type"] == "time":
                self.t.setdefault((r["flags"], r["engine"], r["case"], r["fn"]), {})[r["round"]] = r["median_ns"]
            elif r["type"] == "value":
                self.v[(r["flags"], r["engine"], r["case"], r["what"])] = r["v"]
        for (flags, engine, case, fn), rounds in list(self.t.items()):
            if fn == CONTACT_REFERENCES[0]:
                other = self.t.get((flags, engine, case, CONTACT_REFERENCES[1]), {})
                self.t[(flags, engine, case, "contact_dynamics")] = {
                    r: min(x, other.get(r, x)) for r, x in rounds.items()}

    def rounds(self, flags, engines, case, fn):
        """The faster of `engines` in each round where all have it."""
        got = [self.t.get((flags, e, case, fn)) for e in engines]
        if not all(got):
            return {}
        return {r: min(g[r] for g in got) for r in got[0] if all(r in g for g in got)}

    def ratio(self, flags, case, fn, against=PIN_ENGINES, against_fn=None):
        gen, ref = self.t.get((flags, "generated", case, fn)), self.rounds(flags, against, case, against_fn or fn)
        per = [gen[r] / ref[r] for r in gen if r in ref] if gen else []
        return {"median": statistics.median(per), "max": max(per), "min": min(per)} if per else None

    def stat(self, flags, engines, case, fn):
        x = list(self.rounds(flags, engines, case, fn).values())
        return {"median": statistics.median(x), "min": min(x), "max": max(x)} if x else None


def _ns(s) -> str:
    if s is None:
        return "–"
    fmt = lambda x: f"{x:,.0f}" if x >= 100 else f"{x:.1f}"   # noqa: E731
    return f"{fmt(s['median'])} ±{fmt((s['max'] - s['min']) / 2)}"


def _ratio(s) -> str:
    return "–" if s is None else f"{s['median']:.3f} (≤ {s['max']:.3f})"


def _table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---:" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def agreement(T: Times, names) -> dict:
    """{(robot, what): max relative difference to the generated C over engines and flag sets}."""
    worst = {}
    for (flags, engine, case, what), v in T.v.items():
        if engine == "generated":
            continue
        g = T.v.get((flags, "generated", case, "contact_dynamics" if what.startswith("contact_dynamics") else what))
        if g is not None:
            g, v = np.asarray(g)[:len(v)], np.asarray(v)     # contact_dynamics_qdd: qdd only
            d = float(np.max(np.abs(g - v) / np.maximum(1.0, np.maximum(np.abs(g), np.abs(v)))))
            worst[(case, what)] = max(worst.get((case, what), 0.0), d)
    return worst


def report(records, names, robots, flag_sets) -> tuple[str, list]:
    """The markdown tables and the targets rows ([target, flags, measured, limit, status])."""
    T = Times(records)
    md, targets = [], []
    for name in names:
        chain, ops = robots[name][0], robots[name][3]
        rows = []
        for fn in (*FUNCTIONS, MASK):
            for flags in flag_sets:
                gen = T.stat(flags, ("generated",), name, fn)
                ref_fn = "contact_dynamics" if fn == MASK else fn
                ratio = T.ratio(flags, name, fn, against_fn=ref_fn)
                faster = ""
                if ref_fn == "contact_dynamics":
                    c, k = (T.stat(flags, PIN_ENGINES, name, f) for f in CONTACT_REFERENCES)
                    faster = "–" if None in (c, k) else ("constraintDynamics" if c["median"] <= k["median"] else "KKT")
                mask = T.ratio(flags, name, MASK, ("generated",), "contact_dynamics") if fn == MASK else None
                target = f"≤ {TARGETS[fn]:g}" if fn in TARGETS else (f"mask / all ≤ {MASK_TARGET:g}" if fn == MASK else "")
                rows.append([fn if fn != MASK else "contact_dynamics, changing mask", f"`{flags}`", _ns(gen),
                             _ns(T.stat(flags, ("pinocchio",), name, ref_fn)),
                             _ns(T.stat(flags, ("pinocchio_so",), name, ref_fn)), _ratio(ratio),
                             _ratio(mask) if fn == MASK else "", faster, target,
                             ops.get("contact_dynamics" if fn == MASK else fn, "–")])
        contacts = ", ".join(f"{c.name} ({c.dimension}d)" for c in chain.contacts)
        md.append(f"## Whole body: {chain.name}, {chain.nv} DOF, {len(chain.generated_frames)} frames, "
                  f"contacts {contacts}; ns per call\n")
        md.append(_table(["function", "flags", "generated", "pin", "pin.so", "gen / faster pin (worst round)",
                          "mask / all active", "faster Pinocchio algorithm", "target", "ops"], rows) + "\n")
        for flags in flag_sets:
            for fn, limit in TARGETS.items():
                targets.append(_target(f"{chain.name} {fn} / {PIN_NAME[fn]} (faster pin)", flags,
                                       T.ratio(flags, name, fn), limit))
            targets.append(_target(f"{chain.name} contact_dynamics, changing mask / all active", flags,
                                   T.ratio(flags, name, MASK, ("generated",), "contact_dynamics"), MASK_TARGET))
    worst = agreement(T, names)
    # Pinocchio's CONTACT_6D holds the frame's spatial acceleration, the generated weld (and the
    # KKT solve) its classical one: the same problem only where the frame is at rest, not on
    # random states, so a robot with welds is checked against the KKT solve only
    welded = {c for c in names if any(x.dimension == 6 for x in robots[c][0].contacts)}
    worst = {k: d for k, d in worst.items() if not (k[0] in welded and k[1] == "contact_dynamics_qdd")}
    md.append("Agreement on state 0 (max relative difference to the generated C, every flag set and build; "
              "contact_dynamics_qdd: constraintDynamics' qdd, contact_dynamics_kkt: the KKT solve's qdd and "
              "lambda; with welded contacts against the KKT solve only, as Pinocchio's CONTACT_6D holds the "
              "frame's spatial acceleration, not its classical one, which differ where the frame moves, as on "
              "random states: the same arithmetic timed, another problem solved): "
              + ", ".join(f"{robots[c][0].name} {w} {d:.1e}" + ("" if d <= AGREE_TOL else " **MISMATCH**")
                          for (c, w), d in sorted(worst.items())) + "\n")
    return "\n".join(md), targets


def _target(label, flags, stat, limit):
    """One row of the targets table, judged as report.py's: the median, and whether every round met it."""
    if stat is None:
        return [label, f"`{flags}`", "–", f"≤ {limit:g}", "–"]
    status = ("met (every round)" if stat["max"] <= limit else
              f"met (median; worst round {stat['max']:.3f})" if stat["median"] <= limit else "**not met**")
    return [label, f"`{flags}`", _ratio(stat), f"≤ {limit:g}", status]


def run(names, flag_sets, out: Path, tools: Toolchain, rounds: int, timing, cpu, run_json) -> tuple[str, list, dict]:
    """Build, time and tabulate: (markdown, targets rows, raw data)."""
    gens, pins, robots = build(names, flag_sets, out, tools)
    records = time_rounds(names, flag_sets, gens, pins, robots, rounds, timing, cpu, run_json)
    md, targets = report(records, names, robots, flag_sets)
    return md, targets, {"records": records, "ops": {name: robots[name][3] for name in names}}


def main(argv=None) -> int:
    from timing import run_json
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", default=",".join(ROBOTS), help=f"of {', '.join(ROBOTS)}")
    ap.add_argument("--out", default=str(HERE.parent / "build" / "bench"))
    ap.add_argument("--cflags", action="append", default=None)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--reps", type=int, default=31)
    ap.add_argument("--target-us", type=float, default=300.0)
    ap.add_argument("--cpu", default="auto")
    ap.add_argument("--build-only", action="store_true", help="build (and cache) the programs, time nothing")
    args = ap.parse_args(argv)
    names = [r.strip() for r in args.robots.split(",") if r.strip()]
    flag_sets = args.cflags or list(FLAG_SETS)
    out = Path(args.out).resolve()
    tools = Toolchain.find()
    if args.build_only:
        build(names, flag_sets, out, tools)
        return 0
    cpu = None if args.cpu == "none" else max(os.sched_getaffinity(0)) if args.cpu == "auto" else int(args.cpu)
    load = os.getloadavg()[0]
    md, targets, data = run(names, flag_sets, out, tools, args.rounds,
                            ["--reps", str(args.reps), "--target-us", str(args.target_us)], cpu, run_json)
    text = "\n".join([md, "## Whole-body targets\n", _table(["target", "flags", "measured", "limit", "status"],
                                                                targets) + "\n",
                      f"Load average (1 min) at start / end: {load:.2f} / {os.getloadavg()[0]:.2f}; "
                      f"{args.rounds} rounds of {args.reps} repetitions of ~{args.target_us:g} µs.\n"])
    (out / "wholebody.md").write_text(text)
    (out / "wholebody.json").write_text(json.dumps({"targets": targets, **data}, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
