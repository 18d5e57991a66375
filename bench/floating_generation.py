"""Generation and compilation of floating-base robots with every function (issue 20's "Speed
and size": Solo12 <= 15 s, TALOS <= 120 s and <= 4 GiB end to end; gcc -O2 on TALOS's whole
set <= 60 s), measured as a user meets them:

    .venv/bin/python bench/floating_generation.py [--robots solo12,talos] [--out DIR] [--json FILE]

For each robot: `python -m generator generate --floating-base ...` as a child process (its
wall time and peak RSS, from wait4), then `gcc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -c`
of the generated source (wall time, object size), and the header's cost table (floating-point
operations and trig calls per function, as the generator counts them). One line per robot on
stdout, a table at the end; --json writes the numbers.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROBOTS = {
    "solo12": ["--model", "erd:solo_description/robots/solo12.urdf"],
    "hyq": ["--model", "erd:hyq_description/robots/hyq_no_sensors.urdf"],
    # the grippers' mimic joints read as joints of their own: 44 joints + the free one = 50 DOF
    "talos": ["--model", "erd:talos_data/robots/talos_full_v2.urdf", "--mimic", "independent"],
}
GCC = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c"]


def timed(cmd: list[str]) -> tuple[float, int]:
    """(wall seconds, peak RSS in bytes) of cmd as a child process; fails loudly."""
    t0 = time.perf_counter()
    child = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - t0
    out, err = child.stdout.read().decode(), child.stderr.read().decode()
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{out[-2000:]}{err[-4000:]}")
    return wall, usage.ru_maxrss * 1024


def costs(header: Path) -> dict[str, dict]:
    """The header's "Cost per call" table: function -> {"ops", "trig"}."""
    rows = re.findall(r"^ \*\s+(\w+)\s+(\d+) ops, (\d+) trig", header.read_text(), re.M)
    return {name: {"ops": int(ops), "trig": int(trig)} for name, ops, trig in rows}


def measure(robot: str, out: Path) -> dict:
    name = f"{robot}_floating"
    src = out / name
    gen_wall, gen_rss = timed([sys.executable, "-m", "generator", "generate", *ROBOTS[robot], "--floating-base",
                               "--name", name, "--out", str(src), "--progress", "never"])
    obj = out / f"{name}.o"
    gcc_wall, gcc_rss = timed([*GCC, str(src / f"{name}.c"), "-o", str(obj)])
    return {"robot": robot, "generate_s": gen_wall, "generate_rss_mib": gen_rss / 2**20,
            "gcc_O2_s": gcc_wall, "gcc_rss_mib": gcc_rss / 2**20, "object_bytes": obj.stat().st_size,
            "source_bytes": (src / f"{name}.c").stat().st_size, "functions": costs(src / f"{name}.h")}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", default="solo12,talos", help=f"comma-separated, of {', '.join(ROBOTS)}")
    parser.add_argument("--out", help="directory for the generated files (default: a temporary one)")
    parser.add_argument("--json", help="write the measurements here")
    args = parser.parse_args(argv)
    robots = args.robots.split(",")
    unknown = set(robots) - set(ROBOTS)
    if unknown:
        parser.error(f"unknown robot {', '.join(sorted(unknown))}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(args.out or tmp)
        out.mkdir(parents=True, exist_ok=True)
        results = []
        for robot in robots:
            r = measure(robot, out)
            results.append(r)
            print(f"{robot}: generate {r['generate_s']:.1f} s, {r['generate_rss_mib']:.0f} MiB; gcc -O2 "
                  f"{r['gcc_O2_s']:.1f} s, {r['gcc_rss_mib']:.0f} MiB; .o {r['object_bytes']} B", flush=True)
    names = sorted({f for r in results for f in r["functions"]})
    print("\n| function | " + " | ".join(f"{r['robot']} ops (trig)" for r in results) + " |")
    print("| --- |" + " --- |" * len(results))
    for f in names:
        cells = [f"{r['functions'][f]['ops']} ({r['functions'][f]['trig']})" if f in r["functions"] else "-"
                 for r in results]
        print(f"| {f} | " + " | ".join(cells) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
