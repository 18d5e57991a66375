"""The throughput step of `make bench` (bench/threads_throughput.py bench_step): its targets
rows judge issue 19's ratios from a run's rates, per core (the vector shim at 4 and 8 lanes
over the scalar loop, both models) and on all cores (the Panda's vector shim over threads
against Pinocchio's abaInParallel and MuJoCo's rollout at the same thread count), and say
"–" where a reference's row is missing (no Pinocchio with abaInParallel)."""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench"))
from threads_throughput import table_rows, targets  # noqa: E402


def result(model: str, rates: dict, threads: int = 2, lanes=(4, 8)) -> dict:
    """measure()'s shape, rates {(function, entry): (per core, all cores)}."""
    scalar = {f: rates[f, e][0] for f, e in rates if e.startswith("scalar")}
    return {"model": model, "flags": "-O3 -march=native", "threads": threads, "lanes": list(lanes),
            "rows": [{"function": f, "entry": e, "threads": threads if "thread" in e else 1, "per_core": p,
                      "all_cores": a, "vs_scalar": p / scalar[f]} for (f, e), (p, a) in rates.items()]}


def test_per_core_and_all_core_targets_are_judged_from_the_rates():
    planar = result("planar7", {("FD", "scalar loop"): (10e6, 10e6), ("FD", "vector W=4"): (31e6, 30e6),
                                ("FD", "vector W=8"): (49e6, 48e6)})
    panda = result("panda", {("FD", "scalar loop"): (5e6, 5e6), ("FD", "vector W=4"): (20e6, 20e6),
                             ("FD", "vector W=8"): (35e6, 35e6), ("FD", "vector + 2 threads"): (34e6, 60e6),
                             ("FD", "Pinocchio abaInParallel, 2 thread(s)"): (2e6, 4e6),
                             ("RK4 rollout", "scalar rk4 loop"): (1e6, 1e6),
                             ("RK4 rollout", "vector + 2 threads"): (3e6, 5e6),
                             ("RK4 rollout", "MuJoCo rollout, 2 thread(s)"): (0.2e6, 0.2e6)})
    rows = {row[0]: row[2:] for row in targets([planar, panda])}
    assert rows["planar7 FD per core, 4 lanes / scalar loop"] == ["3.10x", "≥ 3", "met"]
    assert rows["planar7 FD per core, 8 lanes / scalar loop"] == ["4.90x", "≥ 5", "**not met**"]
    assert rows["panda FD per core, 8 lanes / scalar loop"] == ["7.00x", "≥ 5", "met"]
    assert rows["panda FD all cores (2 threads) / Pinocchio abaInParallel, 2 thread(s)"] == ["15.00x", "≥ 10", "met"]
    assert rows["panda RK4 rollout all cores (2 threads) / MuJoCo rollout, 2 thread(s)"] == ["25.00x", "≥ 20", "met"]


def test_a_missing_reference_is_no_verdict():
    panda = result("panda", {("FD", "scalar loop"): (5e6, 5e6), ("FD", "vector + 2 threads"): (34e6, 60e6),
                             ("RK4 rollout", "scalar rk4 loop"): (1e6, 1e6)}, lanes=(2,))
    rows = {row[0]: row[2:] for row in targets([panda])}
    assert rows == {"panda FD all cores (2 threads) / Pinocchio abaInParallel, 2 thread(s)": ["–", "≥ 10", "–"],
                    "panda RK4 rollout all cores (2 threads) / MuJoCo rollout, 2 thread(s)": ["–", "≥ 20", "–"]}


def test_the_table_rows_carry_model_and_flags():
    planar = result("planar7", {("FD", "scalar loop"): (10e6, 12e6), ("FD", "vector W=4"): (31e6, 30e6)})
    assert table_rows(planar, model_column=True) == [
        ["planar7", "`-O3 -march=native`", "FD", "scalar loop", "1", "10.000", "12.000", "1.00x"],
        ["planar7", "`-O3 -march=native`", "FD", "vector W=4", "1", "31.000", "30.000", "3.10x"]]
