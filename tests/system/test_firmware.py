"""Issue 4: the firmware set on a Cortex-M4F and the on-target self-test.

Cross-builds with arm-none-eabi-gcc, runs images on qemu-system-arm -M mps2-an386, and
compiles with gcc and clang at the contract's flags. `make test` installs the toolchain
(make firmware-deps); under CI a missing tool fails these tests instead of skipping them.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from generator.emission.options import GenerationOptions
from generator.model.loaders import load_any_model
from generator.tools import firmware as fw
from generator.runtime.build import STRICT_FLAGS
from generator.verification.engines import PinocchioArm
from generator.model.planar import uniform_model
from generator.emission.render import generate
from generator.verification.selftest import TOLERANCE, generate_selftest
from conftest import ROOT, friction_model
from floating_models import SOLO


FLOAT_FLAGS = [*STRICT_FLAGS, "-Wdouble-promotion", "-Wconversion"]

pytestmark = pytest.mark.slow


def need(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        message = f"{', '.join(missing)} missing: run `make firmware-deps`"
        if os.environ.get("CI"):
            pytest.fail(message + " (CI must run these tests)")
        pytest.skip(message)


def arm():
    need("arm-none-eabi-gcc", "arm-none-eabi-readelf")


# -- the firmware set on Cortex-M4F ----------------------------------------------------------

def test_planar7_float_firmware_set_meets_contract_and_targets(tmp_path):
    arm()
    build = fw.build_model(uniform_model(7), tmp_path)
    for opt, report in build.reports.items():
        assert report.problems == [], (opt, report.problems)
        # only libm's float functions (and, at -Os, GCC's freestanding memset)
        assert set(report.undefined) <= {"sinf", "cosf", "memset"}, report.undefined
        assert {"sinf", "cosf"} <= set(report.undefined)
        for f in report.functions.values():
            assert f.name.startswith("planar7_")
            assert f.data == f.bss == 0 and f.stack_kind == "static"
            if f.name.removeprefix("planar7_") not in fw.DERIVATIVE_FUNCTIONS:
                assert f.stack <= fw.TARGET_STACK, (opt, f.name, f.stack)
        # the only static data: the two RK4 steps' static const tables
        assert {f.name: f.rodata for f in report.functions.values() if f.rodata} == {
            "planar7_rk4_step": 32, "planar7_rk4_step_linearized": 32}
        pair = sum(build.function(opt, f).text for f in fw.TARGET_FUNCTIONS)
        assert pair <= fw.TARGET_TEXT, (opt, pair)
        # a chain of 1-DOF joints: each target's .text is its pair's alone (no integrate)
        for target in fw.SIZE_TARGETS:
            assert [f.name for f in build.target_code(opt, target)] == [f"planar7_{f}" for f in target.functions]
        assert report.chain("planar7_rk4_step") == (build.function(opt, "rk4_step").stack
                                                    + build.function(opt, "forward_dynamics").stack)
        # the linearised step: within its .text target; its stack is its own frame (the 9 n^2
        # floats of K and the stage's derivatives, and a little more) plus the derivatives'
        linearized = sum(build.function(opt, f).text for f in fw.DERIVATIVE_FUNCTIONS)
        assert linearized <= fw.DERIVATIVE_TARGET_TEXT, (opt, linearized)
        own = build.function(opt, "rk4_step_linearized").stack
        assert 9 * 49 * 4 <= own <= 9 * 49 * 4 + 512, (opt, own)
        assert report.chain("planar7_rk4_step_linearized") == own + build.function(opt, "forward_dynamics_derivatives").stack
    assert build.target_problems() == []
    table = fw.format_table(build)
    assert "forward_dynamics + rk4_step" in table and "-Os" in table
    assert "forward_dynamics_derivatives + rk4_step_linearized" in table
    lines = [line for line, met in build.size_checks()]
    assert len(lines) == 2 * len(build.reports) and all(line.endswith(": met)") for line in lines), lines


def _compile_snippet(tmp_path, name, code, extra=()):
    src = tmp_path / f"{name}.c"
    src.write_text(code)
    obj = tmp_path / f"{name}.o"
    su = fw.compile_object(src, obj, "O2", contract=False, extra_flags=["-Wno-error", *extra])
    return fw.analyse_object(obj, su)


@pytest.mark.parametrize("name, code, expected", [
    ("double_math", "float f(float x) { return (float)((double)x * 1.1); }",
     "__aeabi_dmul: a double-precision helper"),
    ("malloc", "#include <stdlib.h>\nvoid *f(void) { return malloc(4); }", "malloc: heap allocation"),
    ("printf", "#include <stdio.h>\nvoid f(void) { printf(\"%d\", 1); }", "I/O"),
    ("counter", "static int n; int f(void) { return ++n; }", "writable static data"),
    ("table", "int t[4] = {1, 2, 3, 4}; int f(int i) { return t[i]; }", "writable static data"),
    ("vla", "float f(int n, const float *x) { float t[n]; int i; float s = 0;"
            " for (i = 0; i < n; ++i) t[i] = x[i] * x[i]; for (i = 0; i < n; ++i) s += t[i];"
            " return s; }", "dynamic"),
])
def test_check_refuses_what_the_contract_forbids(tmp_path, name, code, expected):
    arm()
    report = _compile_snippet(tmp_path, name, code)
    assert any(expected in p for p in report.problems), report.problems


def test_check_accepts_float_libm_and_const_tables(tmp_path):
    arm()
    report = _compile_snippet(tmp_path, "ok", "#include <math.h>\n"
                              "static const float w[4] = {1.0F, 2.0F, 2.0F, 1.0F};\n"
                              "float f(float x, int i) { return sinf(x) * w[i & 3] + sqrtf(x); }\n")
    assert report.problems == []
    assert report.functions["f"].rodata == 16


def test_strict_mode_also_refuses_gccs_freestanding_runtime(tmp_path):
    arm()
    report = _compile_snippet(tmp_path, "zero", "void f(float *x) { int i;"
                              " for (i = 0; i < 64; ++i) x[i] = 0.0F; }")
    assert "memset" in report.undefined and report.problems == []
    strict = fw.analyse_object(tmp_path / "zero.o", tmp_path / "zero.su",
                               allowed_undefined=fw.LIBM_FLOAT)
    assert any("memset" in p for p in strict.problems)


def test_size_targets_follow_one_rule_for_every_size_and_kind():
    """A 7-joint planar arm's numbers, twice them for a spatial chain, grown above 7 joints."""
    import dataclasses
    from generator.model.planar_loader import as_chain
    planar = lambda n: as_chain(uniform_model(n))
    spatial = lambda n: dataclasses.replace(planar(n), plane=False)     # the same arm given as a URDF
    fd, linearized = fw.SIZE_TARGETS
    for n in (1, 3, 7):
        assert fd.limits(planar(n)) == (8 * 1024, 512)
        assert linearized.limits(planar(n)) == (24 * 1024, 3 * 1024)
        assert fd.limits(spatial(n)) == (16 * 1024, 1024)
    assert fd.limits(planar(14)) == (16 * 1024, 1024)
    assert linearized.limits(planar(14)) == (48 * 1024, 12 * 1024)     # its stack: 9 n^2 floats
    assert linearized.limits(spatial(14)) == (96 * 1024, 24 * 1024)


def test_firmware_build_lines_and_summary_agree(tmp_path, monkeypatch, capsys):
    """Every size line says met or NOT MET, and the last line says the same; enforced unless --no-targets."""
    import dataclasses
    from generator.tools.firmware import cli, contract
    arm()
    model, options = uniform_model(2), GenerationOptions()
    assert cli.cmd_build([model], tmp_path, ["O2"], options, False, True) == 0
    out = capsys.readouterr().out
    assert out.count(": met), stack chain") == 2 and "NOT MET" not in out
    assert out.rstrip().endswith("every size target above is met")
    tight = (dataclasses.replace(contract.SIZE_TARGETS[0], text=100), contract.SIZE_TARGETS[1])
    monkeypatch.setattr(contract, "SIZE_TARGETS", tight)
    assert cli.cmd_build([model], tmp_path, ["O2"], options, False, False) == 0
    out = capsys.readouterr().out
    assert out.count("(target <= 100: NOT MET)") == 1
    assert out.rstrip().endswith("1 size target line(s) above NOT MET (--no-targets: reported, not enforced)")
    assert cli.cmd_build([model], tmp_path, ["O2"], options, False, True) == 1
    captured = capsys.readouterr()
    assert "every size target" not in captured.out and "FAIL: planar2 -O2: forward_dynamics + rk4_step" in captured.err


def test_firmware_build_cli_prints_the_table(tmp_path):
    arm()
    result = subprocess.run([sys.executable, "-m", "generator", "firmware", "build", "--links", "3",
                             "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert "| rk4_step" in result.stdout and "stack -Os" in result.stdout
    assert "planar3 -O2: undefined symbols: cosf, sinf" in result.stdout


# -- host compilers at the contract's flags --------------------------------------------------

@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("params", ["baked", "runtime"])
def test_float_build_is_warning_clean_with_gcc_and_clang(tmp_path, cc, params):
    need(cc)
    for model in (uniform_model(1), uniform_model(7), friction_model()):
        generated = generate(model, GenerationOptions(precision="float", params=params))
        generated.write(tmp_path)
        generate_selftest(model, generated.options, generated.functions).write(tmp_path)
        for name in (f"{model.name}.c", f"{model.name}_selftest.c", f"{model.name}_sim.c"):
            subprocess.run([cc, *FLOAT_FLAGS, "-O2", "-c", str(tmp_path / name),
                            "-o", str(tmp_path / "x.o")], check=True)


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_double_selftest_is_warning_clean(tmp_path, cc):
    need(cc)
    model = uniform_model(3)
    generated = generate(model, GenerationOptions(precision="double"))
    generated.write(tmp_path)
    generate_selftest(model, generated.options, generated.functions).write(tmp_path)
    subprocess.run([cc, *STRICT_FLAGS, "-Wconversion", "-O2", "-c",
                    str(tmp_path / "planar3_selftest.c"), "-o", str(tmp_path / "x.o")], check=True)


def test_clang_cross_compiles_the_float_set_for_cortex_m4f(tmp_path):
    """The other compiler for the target, against newlib's headers."""
    arm()
    need("clang")
    sysroot = Path("/usr/lib/arm-none-eabi/include")
    if not sysroot.exists():
        pytest.skip("newlib headers not at /usr/lib/arm-none-eabi/include")
    model = uniform_model(7)
    generated = generate(model, GenerationOptions(precision="float"))
    generated.write(tmp_path)
    generate_selftest(model, generated.options, generated.functions).write(tmp_path)
    for name in ("planar7.c", "planar7_selftest.c"):
        obj = tmp_path / Path(name).with_suffix(".o")
        subprocess.run(["clang", "--target=thumbv7em-none-eabihf", *fw.CPU_FLAGS, "-isystem",
                        str(sysroot), *FLOAT_FLAGS, "-O2", "-ffunction-sections",
                        "-fdata-sections", "-c", str(tmp_path / name), "-o", str(obj)], check=True)
        report = fw.analyse_object(obj, None, allowed_prefixes=("planar7_",))
        assert report.problems == [], report.problems


def test_two_models_link_into_one_host_program(tmp_path):
    need("gcc")
    for n in (3, 7):
        generate(uniform_model(n), GenerationOptions(precision="float")).write(tmp_path)
    (tmp_path / "main.c").write_text(
        '#include "planar3.h"\n#include "planar7.h"\n'
        "int main(void) { planar3_real q3[3] = {0}, g3[3]; planar7_real q7[7] = {0}, g7[7];\n"
        "  planar3_gravity(q3, g3); planar7_gravity(q7, g7);\n"
        "  return (g3[0] > 0.0F && g7[0] > 0.0F) ? 0 : 1; }\n")
    exe = tmp_path / "both"
    subprocess.run(["gcc", *FLOAT_FLAGS, "-O2", str(tmp_path / "main.c"), str(tmp_path / "planar3.c"),
                    str(tmp_path / "planar7.c"), "-lm", "-o", str(exe)], check=True)
    subprocess.run([str(exe)], check=True)


# -- the self-test -----------------------------------------------------------------------------

def _host_selftest(tmp_path, model, precision, params="baked", selftest_model=None):
    """Compile <prefix>.c (of `model`) with a self-test whose references are `selftest_model`'s
    (of the same generation, or the .c would refuse the build)."""
    generated = generate(model, GenerationOptions(precision=precision, params=params))
    generated.write(tmp_path)
    selftest = generate_selftest(model, generated.options, generated.functions,
                                 engine=PinocchioArm(selftest_model or model))
    selftest.write(tmp_path)
    p = model.name
    (tmp_path / "main.c").write_text(
        f'#include <stdio.h>\n#include "{p}_selftest.h"\n'
        f"int main(void) {{ {p}_real w; int r = {p}_selftest_worst(&w);\n"
        f'  printf("%d %.9g\\n", r, (double)w); return 0; }}\n')
    exe = tmp_path / "selftest"
    subprocess.run(["gcc", "-O2", str(tmp_path / "main.c"), str(tmp_path / f"{p}_selftest.c"),
                    str(tmp_path / f"{p}.c"), "-lm", "-o", str(exe)], check=True)
    code, worst = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    return int(code), float(worst), selftest


@pytest.mark.parametrize("precision", ["float", "double"])
@pytest.mark.parametrize("params", ["baked", "runtime", "base"])
def test_selftest_passes_on_host_with_margin(tmp_path, precision, params):
    need("gcc")
    for model in (uniform_model(7), friction_model()):
        code, worst, selftest = _host_selftest(tmp_path / model.name, model, precision, params)
        assert code == 0
        # every output is far inside its bound: the tolerance is not what makes it pass
        assert worst < 0.1, worst
        assert selftest.skipped == ()
        # every registry function of the build (a runtime build has no base regressor), then the
        # RK4 step, at 4 states
        functions = generate(model, GenerationOptions(precision=precision, params=params)).functions
        assert selftest.checks_per_state == len(functions) + 1 and selftest.states == 4


def test_fixed_solo12_selftest_judges_a_near_zero_derivative_on_its_physical_scale(tmp_path):
    """The fixed-base Solo12 released from rest moves (t = 0.25 s, state 1) mainly joints whose
    motion couples to nothing: dtau/dqd peaks at 2e-6 with |H| |qd| 1e-2, and its rounding
    (7e-18) is 3 tolerances of the block's own largest entry but far inside the tolerance of
    |H| |qd| (magnitudes.py), which the check is judged against. (Double: in float the RK4 step
    at the last random state fails apart from this, its qd moving 8e4 rad/s in the 10 ms step:
    20 N m on joints of 1e-4 kg m^2. The worst output here, 0.11 of its bound, is that step's.)"""
    need("gcc")
    code, worst, selftest = _host_selftest(tmp_path, load_any_model(SOLO), "double")
    assert code == 0, (code, worst)
    assert selftest.skipped == ()


@pytest.mark.parametrize("precision", ["float", "double"])
def test_selftest_catches_a_wrong_parameter(tmp_path, precision):
    """Code generated for a mass off by 10 tolerances fails check 1 (mass matrix, state 0)."""
    need("gcc")
    model = uniform_model(3)
    wrong = uniform_model(3, mass=2.0 * (1 + 10 * TOLERANCE[precision]))
    code, worst, selftest = _host_selftest(tmp_path, wrong, precision, selftest_model=model)
    assert code == 1, code
    assert worst > 1


def test_selftest_files_follow_the_contract_and_are_deterministic():
    model = uniform_model(3)
    functions = generate(model, GenerationOptions(precision="float")).functions
    a = generate_selftest(model, GenerationOptions(precision="float"), functions)
    b = generate_selftest(model, GenerationOptions(precision="float"), functions)
    assert a.files == b.files
    source = a.files["planar3_selftest.c"]
    assert set(re.findall(r'#include\s*[<"]([^>"]+)', source)) == {"planar3_selftest.h", "stddef.h"}
    assert not re.search(r"\b(malloc|calloc|free|printf|double)\b", source)
    assert not re.search(r"^\s*static(?!\s+const|\s+int|\s+void)", source, re.M)
    header = a.files["planar3_selftest.h"]
    assert "int planar3_selftest(void);" in header and '#ifdef __cplusplus\nextern "C" {' in header


# -- on the emulated Cortex-M4F ----------------------------------------------------------------

def test_two_models_in_one_image_pass_their_selftests_on_qemu_mps2_an386(tmp_path):
    arm()
    need("qemu-system-arm")
    models = [uniform_model(3), uniform_model(7)]
    elf = fw.build_image(models, tmp_path, "O2")
    nm = subprocess.run(["arm-none-eabi-nm", "--defined-only", str(elf)], capture_output=True,
                        text=True, check=True).stdout
    for p in ("planar3", "planar7"):
        for f in ("mass_matrix", "forward_dynamics", "rk4_step", "selftest_worst"):
            assert re.search(rf"\s[Tt] {p}_{f}$", nm, re.M), (p, f)
    run = fw.run_qemu(elf)
    assert run.passed, run.output
    assert set(run.results) == {"planar3", "planar7"}
    checks = 4 * (len(generate(uniform_model(3)).functions) + 1)
    for p, r in run.results.items():
        assert r["selftest"] == 0 and r["checks"] == checks
        assert r["worst_of_tolerance_ppm"] < 100_000, (p, r)           # < 10 % of the bound
        assert 0 < r["stack_forward_dynamics"] <= r["stack_rk4_step"] < 4096, (p, r)
        assert r["stack_rk4_step"] <= r["stack_rk4_step_large_angles"]


def test_a_failing_selftest_fails_the_qemu_run(tmp_path):
    """Reference data for another mass: the image must report FAIL and exit non-zero."""
    arm()
    need("qemu-system-arm")
    model = uniform_model(3)
    other = uniform_model(3, mass=2.5)
    options = GenerationOptions(precision="float")
    planted = generate_selftest(model, options, generate(model, options).functions,
                                engine=PinocchioArm(other))
    elf = fw.build_image([model], tmp_path, "Os", selftests={"planar3": planted})
    run = fw.run_qemu(elf)
    assert not run.passed
    assert run.returncode == 1
    assert run.results["planar3"]["selftest"] == 1 and not run.results["planar3"]["pass"]
    assert "RESULT FAIL" in run.output


def test_firmware_test_cli_runs_on_qemu(tmp_path):
    arm()
    need("qemu-system-arm")
    result = subprocess.run([sys.executable, "-m", "generator", "firmware", "test", "--links", "2",
                             "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "planar2 selftest=0" in result.stdout and "RESULT PASS" in result.stdout
    assert "parts per million of its tolerance" in result.stdout      # not a 1e-6 relative error


# -- a spatial chain: the Panda of example-robot-data -----------------------------------------

def _panda():
    from generator.model.loaders import load_any_model
    return load_any_model(ROOT / "models" / "panda_overlay.toml")


def test_panda_float_firmware_set_meets_the_spatial_targets(tmp_path):
    """Issue 9: forward dynamics + RK4 step within 16 KiB of .text and 1 KiB of stack."""
    arm()
    build = fw.build_model(_panda(), tmp_path)
    text_target, stack_target = fw.SIZE_TARGETS[0].limits(build.model)
    assert (text_target, stack_target) == (16 * 1024, 1024)
    assert fw.SIZE_TARGETS[1].limits(build.model) == (48 * 1024, 6 * 1024)
    for opt, report in build.reports.items():
        assert report.problems == [], (opt, report.problems)
        assert set(report.undefined) <= fw.LIBM_FLOAT | {"memset", "memcpy"}, report.undefined
        pair = sum(build.function(opt, f).text for f in fw.TARGET_FUNCTIONS)
        assert pair <= text_target, (opt, pair)
        assert report.chain("panda_rk4_step") <= stack_target, opt
    assert build.target_problems() == []


def test_panda_selftest_passes_on_qemu_mps2_an386(tmp_path):
    arm()
    need("qemu-system-arm")
    elf = fw.build_image([_panda()], tmp_path, "O2")
    run = fw.run_qemu(elf)
    assert run.passed, run.output
    r = run.results["panda"]
    assert r["selftest"] == 0 and r["checks"] == 4 * (len(generate(_panda()).functions) + 1)
    assert r["worst_of_tolerance_ppm"] < 100_000, r                       # < 10 % of the bound
    assert 0 < r["stack_forward_dynamics"] <= r["stack_rk4_step"] <= 1024, r


# -- quaternions in q: a floating base with a ball joint ---------------------------------------

TINY_FLOATING = """<mujoco model="tiny">
  <worldbody>
    <body name="trunk">
      <freejoint name="root"/>
      <inertial pos="0.01 0 0" mass="2" diaginertia="0.02 0.03 0.04"/>
      <body name="shoulder" pos="0.1 0.05 0">
        <joint name="ball" type="ball"/>
        <inertial pos="0 0 -0.1" mass="0.5" diaginertia="0.004 0.005 0.002"/>
        <body name="forearm" pos="0 0 -0.2">
          <joint name="elbow" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 -0.1" mass="0.3" diaginertia="0.003 0.003 0.001"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_floating_model_with_a_ball_joint_builds_and_passes_on_qemu(tmp_path):
    """q of nq = 12 (two quaternions), v of nv = 10: the set meets the contract, the RK4 step's
    .text counts integrate (it moves q on the manifold), and the image's harness, which gives the
    entry points unit quaternions, and the self-test pass on target."""
    arm()
    need("qemu-system-arm")
    from generator.model.loaders import load_any_model
    path = tmp_path / "tiny.xml"
    path.write_text(TINY_FLOATING)
    model = load_any_model(path, name="tiny")
    assert (model.nq, model.nv) == (12, 10)
    build = fw.build_model(model, tmp_path, ("O2",))
    report = build.reports["O2"]
    assert report.problems == [], report.problems
    code = [f.name for f in build.target_code("O2", fw.SIZE_TARGETS[0])]
    assert code[:2] == ["tiny_forward_dynamics", "tiny_rk4_step"] and "tiny_integrate" in code
    assert set(code) == set(report.reach("tiny_rk4_step")) | {"tiny_forward_dynamics"}
    assert report.chain("tiny_rk4_step") >= build.function("O2", "rk4_step").stack + build.function(
        "O2", "forward_dynamics").stack
    assert build.target_problems() == []
    run = fw.run_qemu(fw.build_image([model], tmp_path, "O2"))
    assert run.passed, run.output
    r = run.results["tiny"]
    assert r["selftest"] == 0 and r["fd_status"] == 0 and r["rk4_status"] == 0, r
    assert r["checks"] == 4 * (len(generate(model).functions) + 1), r
    assert r["worst_of_tolerance_ppm"] < 100_000, r                       # < 10 % of the bound
    assert 0 < r["stack_forward_dynamics"] <= r["stack_rk4_step"] < 4096, r


def test_contact_solves_are_reported_and_checked_on_qemu(tmp_path):
    """A tree of two 3-joint legs with a point contact at each foot: the build reports
    contact_dynamics' and contact_impulse's .text (with what each calls) and stack chain, with no
    target, and the image's self-test, which checks both against Pinocchio at masks of its
    states, passes on target."""
    arm()
    need("qemu-system-arm")
    import dataclasses
    from conftest import tree_model
    from generator.model.chain import Contact, Frame, Transform
    legs = tree_model((-1, 0, 1, -1, 3, 4), seed=5)
    feet = tuple(Frame(f"foot{k}", body, Transform(translation=(0.0, 0.0, -0.2))) for k, body in enumerate((2, 5)))
    model = dataclasses.replace(legs, name="legs", frames=legs.frames + feet,
                                contacts=tuple(Contact(frame=f) for f in feet))
    build = fw.build_model(model, tmp_path, ("O2",))
    report = build.reports["O2"]
    assert report.problems == [] and build.target_problems() == [], report.problems
    assert [r.entry for r in build.reported()] == ["contact_dynamics", "contact_impulse"]
    for line, r in zip(build.reported_lines(), build.reported()):
        text = sum(f.text for f in build.target_code("O2", r))
        assert text >= build.function("O2", r.entry).text > 0
        assert line.endswith(f".text {text} B, stack chain {report.chain('legs_' + r.entry)} B "
                             "(reported, no target)"), line
    assert "contact_dynamics" in fw.format_table(build)
    run = fw.run_qemu(fw.build_image([model], tmp_path, "O2"))
    assert run.passed, run.output
    r = run.results["legs"]
    # every function, the contact solves included, and the RK4 step, at 4 states
    assert r["selftest"] == 0 and r["checks"] == 4 * (len(generate(model).functions) + 1), r
    assert r["worst_of_tolerance_ppm"] < 100_000, r
