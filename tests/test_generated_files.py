"""The generated files: committed copy up to date, deterministic, strict C99, API contract."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from generator.options import GenerationOptions
from generator import __version__
from generator.build import STRICT_FLAGS, compiler
from generator.model import uniform_model
from generator.render import generate

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "generated_c"


def test_committed_paper_model_output_is_current():
    generated = generate(uniform_model(7))
    for name, text in generated.files.items():
        committed = COMMITTED / name
        assert committed.exists(), f"{committed} missing: run `make generate LINKS=7`"
        assert committed.read_text() == text, f"{committed} is stale: run `make generate LINKS=7`"


def test_regeneration_is_byte_identical_across_processes(tmp_path):
    outputs = []
    for seed in ("1", "2"):
        out = tmp_path / seed
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-m", "generator", "generate", "--links", "4", "--out", str(out)],
                       check=True, env=env, capture_output=True)
        outputs.append({p.name: p.read_bytes() for p in sorted(out.iterdir())})
    assert outputs[0] == outputs[1]


def test_files_are_stamped_with_version_and_model_hash_not_time():
    model = uniform_model(3)
    for text in generate(model).files.values():
        assert f"planar-dynamics-codegen {__version__}" in text
        assert model.digest() in text
        assert not re.search(r"\b20\d\d-\d\d-\d\d\b|\d\d:\d\d:\d\d", text)


def test_model_hash_changes_with_any_parameter():
    a = uniform_model(3)
    b = uniform_model(3, mass=2.0000001)
    assert a.digest() != b.digest()


@pytest.mark.parametrize("n", [1, 2, 7])
def test_firmware_files_compile_freestanding_and_strict(tmp_path, n):
    """-ffreestanding with only <math.h>: no stdio, no malloc, no static mutable data."""
    generated = generate(uniform_model(n))
    paths = generated.write(tmp_path)
    source = tmp_path / f"planar{n}.c"
    obj = tmp_path / "fw.o"
    subprocess.run([*compiler(), *STRICT_FLAGS, "-O2", "-ffreestanding", "-c", str(source),
                    "-o", str(obj)], check=True)
    text = source.read_text()
    includes = re.findall(r"#include\s*[<\"]([^>\"]+)", text)
    assert set(includes) <= {f"planar{n}.h", "math.h", "stddef.h"}
    assert not re.search(r"\b(malloc|calloc|free|printf)\b", text)
    assert not re.search(r"^\s*static(?!\s+const)", text, re.M)
    nm = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
    # no writable data or bss symbols
    assert not re.search(r"^\S*\s+[bBdD]\s", nm, re.M), nm
    assert len(paths) == 6        # .h, .c, _sim.c and the parameter tables (.md, two .csv)


def test_header_declares_the_api_contract():
    text = generate(uniform_model(7)).files["planar7.h"]
    r = "planar7_real"
    expected = [
        "#define PLANAR7_NDOF 7",
        "typedef double planar7_real;",
        f"void planar7_mass_matrix(const {r} q[7], {r} H[49]);",
        f"void planar7_coriolis_matrix(const {r} q[7], const {r} qd[7], {r} C[49]);",
        f"void planar7_coriolis(const {r} q[7], const {r} qd[7], {r} c[7]);",
        f"void planar7_gravity(const {r} q[7], {r} G[7]);",
        f"void planar7_inverse_dynamics(const {r} q[7], const {r} qd[7], const {r} qdd[7], {r} tau[7]);",
        f"int planar7_forward_dynamics(const {r} q[7], const {r} qd[7], const {r} tau[7], {r} qdd[7]);",
        f"typedef void (*planar7_torque_fn)({r} t, const {r} q[7],",
        f"int planar7_rk4_step({r} t, {r} h, {r} q[7], {r} qd[7],",
        '#ifdef __cplusplus\nextern "C" {',
        "#ifndef PLANAR7_H",
    ]
    flat = re.sub(r"\s+", " ", text)
    for decl in expected:
        assert re.sub(r"\s+", " ", decl) in flat, decl


def test_header_compiles_as_cplusplus(tmp_path):
    generate(uniform_model(2)).write(tmp_path)
    main = tmp_path / "use.cpp"
    main.write_text('#include "planar2.h"\nint main() { planar2_real q[2] = {0, 0}, G[2];'
                    ' planar2_gravity(q, G); return G[0] > 0 ? 0 : 1; }\n')
    obj = tmp_path / "planar2.o"
    subprocess.run([*compiler(), *STRICT_FLAGS, "-c", str(tmp_path / "planar2.c"), "-o", str(obj)], check=True)
    subprocess.run(["g++", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I", str(tmp_path),
                    str(main), str(obj), "-lm", "-o", str(tmp_path / "use")], check=True)
    subprocess.run([str(tmp_path / "use")], check=True)


def test_generation_scales_as_n_squared_in_operations():
    """H has n^2/2 entries of O(1) ops each; c and tau are O(n) recursions."""
    ops = {n: {f.name: f.operations for f in generate(uniform_model(n)).functions} for n in (10, 20)}
    for name, power in (("mass_matrix", 2), ("coriolis", 1), ("inverse_dynamics", 1), ("gravity", 1)):
        ratio = ops[20][name] / ops[10][name]
        assert ratio <= 2 ** power * 1.15, (name, ratio)


def test_trig_calls_are_two_per_joint():
    for f in generate(uniform_model(7)).functions:
        assert f.trig_calls <= 14, (f.name, f.trig_calls)


@pytest.mark.parametrize("n,params", [(7, "runtime"), (22, "baked"), (22, "runtime")])
def test_float_builds_have_no_double_arithmetic(tmp_path, n, params):
    """Single precision, unrolled and loop-shaped, baked and runtime parameters."""
    generate(uniform_model(n), GenerationOptions(precision="float", params=params)).write(tmp_path)
    subprocess.run([*compiler(), *STRICT_FLAGS, "-Wdouble-promotion", "-Wconversion", "-Wfloat-conversion",
                    "-O1", "-c", str(tmp_path / f"planar{n}.c"), "-o", str(tmp_path / "f.o")], check=True)
    code = re.sub(r"/\*.*?\*/", "", (tmp_path / f"planar{n}.c").read_text(), flags=re.S)
    assert "typedef float" in (tmp_path / f"planar{n}.h").read_text()
    assert not re.search(r"\b(sin|cos|tanh|sqrt|fabs)\(", code)
    literals = re.findall(r"(?<![\w.])\d+\.\d*(?:e[-+]?\d+)?F?", code)
    assert literals and all(lit.endswith("F") for lit in literals), [l for l in literals if not l.endswith("F")][:5]
