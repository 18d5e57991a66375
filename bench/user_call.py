#!/usr/bin/env python3
"""A user's call against `make bench`'s (issue 19): the same robot timed by a small harness
of its own (user_call.h, user_call.c, user_call_pinocchio.cpp), outside the bench's machinery,
one factor at a time between bench_common.h's method and a user's control loop.

The generated C is made with the CLI and compiled as a user would (`gcc FLAGS user_call.c panda.c`:
two translation units, as `gcc -c` of each then linking, no LTO; `same TU` includes panda.c in the harness
instead); Pinocchio header-only with the same flags and -DNDEBUG, and against the wheel's
libpinocchio_default.so (build.py's commands). Every configuration runs for every engine in
`--rounds` interleaved rounds, pinned to one core; the table gives medians over the rounds
and gen / faster Pinocchio.

    .venv/bin/python bench/user_call.py --model panda --rounds 3
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from build import FLAG_SETS, HERE, ROOT, CachedBuild, Toolchain, flag_slug, log  # noqa: E402
from cases import SPATIAL, write_chain_model  # noqa: E402
from generator.model.loaders import load_any_model  # noqa: E402
from generator.model.robots import erd_path  # noqa: E402

FNS = ("forward_dynamics", "inverse_dynamics", "mass_matrix", "inverse_dynamics_derivatives")
# (label, harness options): bench_common.h's method first, then one factor changed at a time,
# then a user's control loop (all of them), then that with cold caches.
CONFIGS = (
    ("bench: independent calls, block timer, pool", ["--loop", "independent", "--timer", "block", "--states", "pool"]),
    ("dependent chain", ["--loop", "chain", "--timer", "block", "--states", "pool"]),
    ("lfence after each call", ["--loop", "fence", "--timer", "block", "--states", "pool"]),
    ("per-call timer", ["--loop", "independent", "--timer", "call", "--states", "pool"]),
    ("walk states", ["--loop", "independent", "--timer", "block", "--states", "walk"]),
    ("user: chain, per-call timer, walk", ["--loop", "chain", "--timer", "call", "--states", "walk"]),
    ("user + 1 MiB evicted between calls", ["--loop", "chain", "--timer", "call", "--states", "walk",
                                            "--evict", "1024", "--calls", "200", "--reps", "20"]),
)
SAME_TU = ("bench: independent calls, block timer, pool", "user: chain, per-call timer, walk")


def build(model: str, flag_sets, out: Path, tools: Toolchain, engines) -> tuple[Path, dict]:
    """The model file and {flags: {engine: exe}}."""
    path, tip = SPATIAL[model]
    gen_dir = out / "gen"
    subprocess.run([sys.executable, "-m", "generator", "generate", "--model", f"erd:{path}", "--tip", tip,
                    "--name", model, "--out", str(gen_dir)], check=True, cwd=ROOT, capture_output=True)
    model_file = out / f"{model}.txt"
    write_chain_model(load_any_model(erd_path(path), name=model, tip=tip), model_file)
    exes, pending = {}, []
    for flags in flag_sets:
        opt = flags.split()
        bdir = out / "bin" / flag_slug(opt)
        bdir.mkdir(parents=True, exist_ok=True)
        user = [f"-DUSER_PREFIX={model}", f'-DUSER_HEADER="{model}.h"', f"-DUSER_NDOF={model.upper()}_NDOF",
                f"-I{gen_dir}", f"-I{HERE}"]
        harness = [HERE / "user_call.c", HERE / "user_call.h", gen_dir / f"{model}.c", gen_dir / f"{model}.h"]
        c = [*tools.cc, "-std=c99", *opt, *user, str(HERE / "user_call.c")]
        builds = {
            # two translation units in one command (as `gcc -c` of each, then linking: no LTO)
            "generated": CachedBuild(bdir / "gen", c + [str(gen_dir / f"{model}.c"), "-o", str(bdir / "gen"), "-lm"],
                                     harness),
            "generated_same_tu": CachedBuild(bdir / "gen_same_tu", c + [
                "-DUSER_SAME_TU", f'-DUSER_SOURCE="{model}.c"', "-o", str(bdir / "gen_same_tu"), "-lm"], harness),
        }
        src = HERE / "user_call_pinocchio.cpp"
        base = [*tools.cxx, "-std=c++17", *tools.pin_includes(), str(src)]
        inputs = [src, HERE / "user_call.h", HERE / "pinocchio_model.h"]
        lib = tools.prefix / "lib"
        builds |= {
            "pinocchio": CachedBuild(bdir / "pin", base + opt + ["-DNDEBUG", "-o", str(bdir / "pin")], inputs),
            # the wheel's ABI: no -m flags (build.py)
            "pinocchio_so": CachedBuild(bdir / "pin_so", base + [f for f in opt if not f.startswith("-m")] + [
                "-DNDEBUG", "-DUSER_PIN_SO", "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-o", str(bdir / "pin_so"),
                f"-L{lib}", "-lpinocchio_default", f"-Wl,-rpath,{lib}"], inputs),
        }
        exes[flags] = {}
        pending.append((flags, builds))
    for flags, builds in pending:   # one at a time: a header-only build takes minutes and GiBs
        for engine, b in builds.items():
            if engine.split("_same_tu")[0] not in engines:
                continue
            if not b.fresh():
                log(f"building {b.output.name} for {flags}")
            b.start()
            exes[flags][engine] = b.wait()
    return model_file, exes


def run(cmd: list[str], cpu) -> dict:
    res = subprocess.run(["taskset", "-c", str(cpu), *cmd] if cpu is not None else cmd,
                         capture_output=True, text=True)
    if res.returncode != 0:
        raise SystemExit(f"user_call: {' '.join(cmd)} failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default="panda", choices=sorted(SPATIAL))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cflags", action="append", default=None, help="flag sets (repeatable; default both)")
    ap.add_argument("--fns", default=",".join(FNS))
    ap.add_argument("--engines", default="generated,pinocchio,pinocchio_so")
    ap.add_argument("--cpu", default="1", help="core to pin to, or 'none'")
    ap.add_argument("--out", default=str(ROOT / "build" / "user_call"))
    args = ap.parse_args(argv)
    flag_sets = args.cflags or list(FLAG_SETS)
    fns = [f for f in args.fns.split(",") if f]
    cpu = None if args.cpu == "none" else int(args.cpu)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    engines = args.engines.split(",")
    model_file, exes = build(args.model, flag_sets, out, Toolchain.find(), engines)
    records = []
    for rnd in range(args.rounds):
        log(f"round {rnd + 1}/{args.rounds}")
        for flags in flag_sets:
            for fn in fns:
                for label, opts in CONFIGS:
                    runs = [e for e in ("generated", "pinocchio", "pinocchio_so") if e in engines]
                    runs += ["generated_same_tu"] if label in SAME_TU and "generated" in engines else []
                    for engine in runs:
                        model = [] if engine.startswith("generated") else [str(model_file)]
                        r = run([str(exes[flags][engine]), *model, "--fn", fn, *opts], cpu)
                        records.append(dict(r, engine=engine, flags=flags, config=label, round=rnd))
    (out / "results.json").write_text(json.dumps(records, indent=1) + "\n")
    if records:
        print(table(records, flag_sets, fns))
    return 0


def table(records, flag_sets, fns) -> str:
    """Medians over the rounds of each run's interquartile mean, ns per call, and gen / the faster Pinocchio round by round."""
    def med(flags, fn, config, engine):
        v = [r["iqm_ns"] for r in records if (r["flags"], r["fn"], r["config"], r["engine"]) ==
             (flags, fn, config, engine)]
        return v
    lines = []
    for flags in flag_sets:
        lines += [f"\n### `{flags}`, ns per call (median over the rounds)\n",
                  "| function | method | generated | same TU | pin | pin.so | gen / faster pin |",
                  "|---|---|---:|---:|---:|---:|---:|"]
        for fn in fns:
            for label, _ in CONFIGS:
                g, s, p, so = (med(flags, fn, label, e) for e in
                               ("generated", "generated_same_tu", "pinocchio", "pinocchio_so"))
                ratio = f"{statistics.median(a / min(b, c) for a, b, c in zip(g, p, so)):.3f}" if p and so else ""
                cell = lambda v: f"{statistics.median(v):,.0f}" if v else ""  # noqa: E731
                lines.append(f"| {fn} | {label} | {cell(g)} | {cell(s)} | {cell(p)} | {cell(so)} | {ratio} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
