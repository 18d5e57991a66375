"""The benchmark harnesses' timing modes (bench/bench_common.h `--calls hot|cold`, issue 19's
user's-call harness bench/user_call.h): they build warning-free, run, and report what they
timed; a bad mode is refused with one line and exit status 2. Nothing asserts on a time."""
from __future__ import annotations

import json
import math
import subprocess

import pytest

from generator.emission.render import generate
from generator.model.planar import uniform_model
from generator.verification.paper_case import PAPER
from conftest import ROOT

BENCH = ROOT / "bench"
WARNINGS = ["-Wall", "-Wextra", "-Werror", "-pedantic"]
PAPER_DEFINES = [f"-DPAPER_AMPLITUDE={PAPER.amplitude!r}", f"-DPAPER_FREQUENCY={PAPER.frequency!r}",
                 f"-DPAPER_STEP={PAPER.step!r}", f"-DPAPER_STEPS={PAPER.steps}"]


@pytest.fixture(scope="module")
def planar3(tmp_path_factory):
    out = tmp_path_factory.mktemp("planar3")
    generate(uniform_model(3)).write(out)
    return out


def build(out, source, defines, name):
    exe = out / name
    subprocess.run(["gcc", "-std=c99", "-O1", *WARNINGS, f"-I{BENCH}", f"-I{out}", *defines, str(BENCH / source),
                    str(out / "planar3.c"), "-o", str(exe), "-lm"], check=True)
    return exe


def lines(cmd):
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return [json.loads(line) for line in res.stdout.splitlines()]


def test_generated_bench_hot_and_cold(planar3):
    exe = build(planar3, "generated_bench.c", [*PAPER_DEFINES, "-DBENCH_PREFIX=planar3",
                                               '-DBENCH_HEADER="planar3.h"', "-DBENCH_NDOF=PLANAR3_NDOF"], "gen")
    common = [str(exe), "--fns", "mass_matrix,forward_dynamics", "--no-values", "--reps", "3", "--target-us", "20"]
    hot, cold = lines(common + ["--calls", "hot"]), lines(common + ["--calls", "cold"])
    assert [r["fn"] for r in hot] == [r["fn"] for r in cold] == ["mass_matrix", "forward_dynamics"]
    assert {r["calls"] for r in hot} == {"hot"} and {r["calls"] for r in cold} == {"cold"}
    # cold: every call alone (count 1), reps x BENCH_COLD_CALLS of them
    assert all(r["calls_per_rep"] == 1 and r["reps"] == 3 for r in cold)
    assert all(r["calls_per_rep"] > 1 for r in hot)
    assert all(math.isfinite(r["median_ns"]) and r["p25_ns"] <= r["median_ns"] <= r["p75_ns"] for r in hot + cold)
    res = subprocess.run([str(exe), "--calls", "warm"], capture_output=True, text=True)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "warm" in res.stderr


def test_user_call_harness(planar3):
    exe = build(planar3, "user_call.c", ["-DUSER_PREFIX=planar3", '-DUSER_HEADER="planar3.h"',
                                         "-DUSER_NDOF=PLANAR3_NDOF"], "user")
    for fn in ("forward_dynamics", "inverse_dynamics", "mass_matrix", "inverse_dynamics_derivatives"):
        for opts in (["--loop", "independent", "--timer", "block"], ["--loop", "fence", "--states", "walk"],
                     ["--loop", "chain", "--timer", "call", "--evict", "64"]):
            (r,) = lines([str(exe), "--fn", fn, *opts, "--calls", "20", "--reps", "3"])
            assert r["fn"] == fn and r["loop"] == opts[1] and math.isfinite(r["iqm_ns"])
            assert r["samples"] == (3 if "block" in opts or "--timer" not in opts else 60)
    res = subprocess.run([str(exe), "--fn", "jacobian"], capture_output=True, text=True)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "jacobian" in res.stderr
