"""The command line refuses bad input with one sentence, exit status 2 and no output written."""
from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from generator.runtime.build import compile_c
from generator.cli import main
from generator.model.planar import ModelError, RobotModel, load_model, model_from_dict
from conftest import ROOT

GOOD_LINK = "[[link]]\nlength = 1.0\nmass = 2.0\n"


def model_file(tmp_path, text, name="m.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def bytes_file(tmp_path, data):
    path = tmp_path / "m.toml"
    path.write_bytes(data)
    return str(path)


# (case, argv builder, fragment the message must contain)
SOLO12_FLOATING = ("--model", "erd:solo_description/robots/solo12.urdf", "--floating-base")
BAD_INPUTS = [
    ("LINKS=0", lambda t: ["--links", "0"], "at least 1"),
    ("LINKS=-1", lambda t: ["--links", "-1"], "at least 1"),
    ("LINKS=1.5", lambda t: ["--links", "1.5"], "whole number"),
    ("LINKS=abc", lambda t: ["--links", "abc"], "whole number"),
    ("LINKS empty", lambda t: ["--links", ""], "whole number"),
    ("LINKS huge", lambda t: ["--links", "100000"], "above the limit"),
    ("LINKS 30 digits", lambda t: ["--links", "9" * 30], "above the limit"),
    ("links and model", lambda t: ["--links", "3", "--model", model_file(t, 'name="a"\n' + GOOD_LINK)], "not both"),
    ("model missing", lambda t: ["--model", str(t / "nope.toml")], "does not exist"),
    ("model is a directory", lambda t: ["--model", str(t)], "is a directory"),
    ("model not UTF-8", lambda t: ["--model", bytes_file(t, b"name = '\xff'")], "not UTF-8"),
    ("model not TOML", lambda t: ["--model", model_file(t, "name = [unclosed\n")], "not valid TOML"),
    ("unknown top key", lambda t: ["--model", model_file(t, 'name="a"\ngravty=[0,-9.81,0]\n' + GOOD_LINK)], "did you mean 'gravity'"),
    ("unknown link key", lambda t: ["--model", model_file(t, 'name="a"\n' + GOOD_LINK + "lenght = 2\n")], "did you mean 'length'"),
    ("missing name", lambda t: ["--model", model_file(t, GOOD_LINK)], "missing required key 'name'"),
    ("missing links", lambda t: ["--model", model_file(t, 'name = "a"\n')], "[[link]]"),
    ("missing mass", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = 1.0\n')], "'mass'"),
    ("length not a number", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = "1"\nmass = 1\n')], "must be a number"),
    ("gravity wrong shape", lambda t: ["--model", model_file(t, 'name="a"\ngravity = [0, 1]\n' + GOOD_LINK)], "3 numbers"),
    ("link not a table", lambda t: ["--model", model_file(t, 'name="a"\nlink = 3\n')], "array of tables"),
    ("zero length", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = 0.0\nmass = 1\n')], "length must be > 0"),
    ("negative length", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = -1.0\nmass = 1\n')], "length must be > 0"),
    ("zero mass", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = 1.0\nmass = 0\n')], "mass must be > 0"),
    ("negative inertia", lambda t: ["--model", model_file(t, 'name="a"\n' + GOOD_LINK + "inertia = -0.1\n")], "inertia must be >= 0"),
    ("NaN mass", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = 1.0\nmass = nan\n')], "finite"),
    ("inf com", lambda t: ["--model", model_file(t, 'name="a"\n' + GOOD_LINK + "com = inf\n")], "finite"),
    ("NaN gravity", lambda t: ["--model", model_file(t, 'name="a"\ngravity = [0, nan, 0]\n' + GOOD_LINK)], "finite"),
    ("absurd magnitude", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = 1e30\nmass = 1\n')], "beyond"),
    ("singular last link", lambda t: ["--model", model_file(t, 'name="a"\n' + GOOD_LINK + "com = 0\ninertia = 0\n")], "singular"),
    ("name not identifier", lambda t: ["--model", model_file(t, 'name="my arm"\n' + GOOD_LINK)], "not a valid C identifier"),
    ("name C keyword", lambda t: ["--model", model_file(t, 'name="double"\n' + GOOD_LINK)], "C keyword"),
    ("--name keyword", lambda t: ["--links", "2", "--name", "while"], "C keyword"),
    ("out under a file", lambda t: ["--links", "2", "--out", "/proc/version/x"], "not a directory"),
    ("negative gear", lambda t: ["--model", model_file(t, 'name="a"\n' + GOOD_LINK + "gear_ratio = 0\n")], "gear_ratio"),
    *((f"name {h}", lambda t, h=h: ["--links", "2", "--name", h], "shadows")
      for h in ("math", "stdio", "stddef", "stdlib", "Math")),
    ("name of another's harness", lambda t: ["--links", "7", "--name", "planar7_sim"], "host harness of a model named 'planar7'"),
    ("name of another's self-test", lambda t: ["--links", "7", "--name", "planar7_selftest"], "self-test"),
    ("name too long", lambda t: ["--links", "2", "--name", "a" * 300], "characters long"),
    ("400-digit integer", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = 1\nmass = ' + "9" * 400 + "\n")], "beyond"),
    ("arrays nested 500 deep", lambda t: ["--model", model_file(t, 'name="a"\nx = ' + "[" * 500 + "]" * 500 + "\n" + GOOD_LINK)], "too deeply"),
    ("subnormal mass", lambda t: ["--model", model_file(t, 'name="a"\n[[link]]\nlength = 1.0\nmass = 1e-310\n')], "link 1 mass = 1e-310 is below"),
    ("non-ASCII digit", lambda t: ["--links", "\u0667"], "whole number"),
    ("--max-links non-ASCII", lambda t: ["--links", "2", "--max-links", "\u0667"], "not a whole number"),
    ("--out empty", lambda t: ["--links", "2", "--out", ""], "must name a directory"),
    ("--templates not templates", lambda t: ["--links", "2", "--templates", str(t)], "not a directory of templates"),
    ("5000-digit integer", lambda t: ["--model", model_file(t, 'name="a"\nx = ' + "9" * 5000 + "\n" + GOOD_LINK)],
     "cannot be read as TOML"),
    ("subnormal --gravity", lambda t: ["--links", "2", "--gravity", "0,-9.81,1e-310"], "1e-310 is below 1e-12"),
    ("tiny --gravity", lambda t: ["--links", "2", "--gravity", "0,-9.81,1e-13"], "is below 1e-12"),
    ("--gravity 1_000", lambda t: ["--links", "2", "--gravity", "0,-1_000,0"], "'-1_000' is not a number"),
    ("--gravity Arabic-Indic", lambda t: ["--links", "2", "--gravity", "0,-\u0669,0"], "is not a number"),
    ("unknown contact", lambda t: [*SOLO12_FLOATING, "--contacts", "FL_FOOT,HR_FOTO"],
     "contact 'HR_FOTO' is not a frame of the model; did you mean 'HR_FOOT'?"),
    ("contact kind", lambda t: [*SOLO12_FLOATING, "--contacts", "FL_FOOT:2d"], "its kind is 3d or 6d"),
    ("contact twice", lambda t: [*SOLO12_FLOATING, "--contacts", "FL_FOOT,FL_FOOT"], "is given twice"),
    ("negative contact damping", lambda t: [*SOLO12_FLOATING, "--contacts", "FL_FOOT", "--contact-damping", "-1"],
     "contact damping is a number >= 0"),
    ("contacts without a model", lambda t: ["--links", "2", "--contacts", "FL_FOOT"], "give --model too"),
]


@pytest.mark.parametrize("case,argv,fragment", BAD_INPUTS, ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_is_refused_cleanly(tmp_path, capsys, case, argv, fragment):
    out = tmp_path / "out"
    out.mkdir()
    sentinel = out / "keep.h"
    sentinel.write_text("untouched")
    args = argv(tmp_path)
    if "--out" not in args:
        args += ["--out", str(out)]
    assert main(["generate", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robot-codegen: error: ") and "\n" not in err, err
    assert fragment in err, err
    assert sorted(p.name for p in out.iterdir()) == ["keep.h"] and sentinel.read_text() == "untouched"


@pytest.mark.parametrize("option", ["--step=0", "--step=-1e-3", "--duration=nan", "--amplitude=inf",
                                    "--step=1e-12", "--duration=1_0", "--amplitude=\u0662"])
def test_simulate_refuses_bad_numbers_before_generating(tmp_path, capsys, option):
    out = tmp_path / "out"
    assert main(["simulate", "--links", "2", "--out", str(out), "--build", str(tmp_path), option]) == 2
    assert "robot-codegen: error: " in capsys.readouterr().err
    assert not out.exists()


def test_max_links_override_is_explicit(tmp_path):
    assert main(["generate", "--links", "3", "--max-links", "2", "--out", str(tmp_path)]) == 2
    assert main(["generate", "--links", "3", "--max-links", "3", "--out", str(tmp_path)]) == 0


def test_console_script_and_module_agree(tmp_path):
    bin_dir = Path(sys.executable).parent
    for cmd in ([sys.executable, "-m", "generator"], [str(bin_dir / "robot-codegen")],
                [str(bin_dir / "planar-codegen")]):
        r = subprocess.run([*cmd, "generate", "--links", "abc", "--out", str(tmp_path)],
                           capture_output=True, text=True)
        assert r.returncode == 2 and "whole number" in r.stderr
        r = subprocess.run([*cmd, "generate", "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "--precision" in r.stdout and "--params" in r.stdout


def test_every_model_key_is_accepted(tmp_path):
    text = '''name = "full"
gravity = [0.5, -9.81, 0.0]
[[link]]
length = 1.0
mass = 2.0
com = 0.4
inertia = 0.2
rotor_inertia = 1e-4
gear_ratio = 100
viscous_friction = 0.1
coulomb_friction = 0.5
coulomb_smoothing = 0.01
'''
    model = load_model(model_file(tmp_path, text))
    link = model.links[0]
    assert (link.com, link.inertia, link.armature) == (0.4, 0.2, pytest.approx(1.0))
    assert model.gravity == (0.5, -9.81, 0.0)


def test_defaults_are_uniform_rods(tmp_path):
    model = load_model(model_file(tmp_path, 'name = "rods"\n' + GOOD_LINK + GOOD_LINK))
    assert model.links[1].com == 0.5 and model.links[1].inertia == pytest.approx(2.0 / 12)


# --- property-based: the loader either loads or raises ModelError, never anything else ---

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text(max_size=6), inner, max_size=4)),
                      max_leaves=12)
link_tables = st.dictionaries(
    st.sampled_from(["length", "mass", "com", "inertia", "rotor_inertia", "gear_ratio",
                     "viscous_friction", "coulomb_friction", "coulomb_smoothing", "lenght", "x"]),
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-5, 5), values), max_size=6)
model_dicts = st.fixed_dictionaries(
    {}, optional={"name": st.one_of(st.sampled_from(["arm", "int", "_x", "a b", "ok_1"]), values),
                  "gravity": st.one_of(st.lists(st.floats(allow_nan=True), max_size=4), values),
                  "link": st.one_of(st.lists(link_tables, max_size=4), values),
                  "extra": values})


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model_dicts)
def test_loader_loads_or_raises_model_error(data):
    try:
        model = model_from_dict(data)
    except ModelError as exc:
        assert str(exc)
    else:
        assert isinstance(model, RobotModel) and model.n >= 1
        assert all(math.isfinite(v) for link in model.links for v in vars(link).values())


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=200) | st.text(max_size=200).map(str.encode))
def test_loader_on_arbitrary_file_bytes(tmp_path, blob):
    path = tmp_path / "random.toml"
    path.write_bytes(blob)
    try:
        load_model(path)
    except ModelError:
        pass
    else:
        tomllib.loads(blob.decode())      # it only loads what is valid TOML


@pytest.mark.parametrize("extra", [[], ["--params", "runtime"], ["--precision", "float"]])
def test_generate_selftest_runs_on_the_host(tmp_path, extra):
    """generate --selftest: the self-test files, built with the model, pass on the host."""
    assert main(["generate", "--links", "3", "--selftest", "--out", str(tmp_path), *extra]) == 0
    main_c = tmp_path / "main.c"
    main_c.write_text('#include "planar3_selftest.h"\nint main(void) { return planar3_selftest(); }\n')
    exe = compile_c([tmp_path / "planar3.c", tmp_path / "planar3_selftest.c", main_c], tmp_path / "st")
    assert subprocess.run([str(exe)]).returncode == 0


@pytest.mark.parametrize("params", ["baked", "runtime"])
def test_a_trees_selftest_runs_on_the_host(tmp_path, params):
    """A branched tree's self-test checks every function the registry offers it against
    Pinocchio (forward_kinematics' joint origins; no tip_jacobian, which it does not have) and
    the RK4 step, and passes on the host."""
    from generator.emission.api import Build, functions_for
    from generator.emission.options import GenerationOptions
    from generator.emission.render import generate
    from generator.verification.engines.references import REFERENCES
    from generator.verification.selftest import generate_selftest
    from conftest import tree_model
    model = tree_model((-1, 0, 1, 0), 4)
    options = GenerationOptions(params=params)
    generated = generate(model, options)
    generated.write(tmp_path)
    selftest = generate_selftest(model, options, generated.functions)
    selftest.write(tmp_path)
    offered = [f.name for f in functions_for(model, Build(params)) if f.name in REFERENCES]
    assert "forward_kinematics" in offered and "tip_jacobian" not in offered
    assert selftest.checks_per_state == len(offered) + 1 and not selftest.skipped
    main_c = tmp_path / "main.c"
    main_c.write_text('#include "tree4_selftest.h"\nint main(void) { return tree4_selftest(); }\n')
    exe = compile_c([tmp_path / "tree4.c", tmp_path / "tree4_selftest.c", main_c], tmp_path / "st")
    assert subprocess.run([str(exe)]).returncode == 0


def test_a_trees_header_has_the_centroidal_functions(tmp_path):
    """A fixed-base URDF tree (whose leaves are its frames by default) has the centroidal momentum
    matrix and its drift, status functions of q, and of q and qd; the planar arm has neither."""
    from generator.model.random_chain import random_tree
    urdf = tmp_path / "tree.urdf"
    urdf.write_text(random_tree(4, 3).urdf)
    assert main(["generate", "--model", str(urdf), "--name", "tree", "--out", str(tmp_path / "tree")]) == 0
    assert main(["generate", "--links", "2", "--out", str(tmp_path / "planar")]) == 0
    header = (tmp_path / "tree" / "tree.h").read_text()
    assert re.search(r"int tree_centroidal_momentum_matrix\(const tree_real q\[\d+\], tree_real A\[\d+\]\);", header)
    assert re.search(r"int tree_centroidal_momentum_drift\(const tree_real q\[\d+\], const tree_real qd\[\d+\], "
                     r"tree_real dh\[6\]\);", header)
    assert "centroidal" not in (tmp_path / "planar" / "planar2.h").read_text()


def test_a_trees_whole_body_selftest_runs_on_the_host(tmp_path):
    """A fixed-base URDF tree's self-test checks its whole-body functions (frames, centre of mass,
    centroidal momentum matrix and drift) against Pinocchio too, and passes on the host."""
    from generator.emission.options import GenerationOptions
    from generator.emission.render import generate
    from generator.model.loaders import load_any_model
    from generator.model.random_chain import random_tree
    from generator.verification.selftest import generate_selftest
    (tmp_path / "tree.urdf").write_text(random_tree(4, 3).urdf)
    model = load_any_model(tmp_path / "tree.urdf", name="tree")
    generated = generate(model, GenerationOptions())
    generated.write(tmp_path)
    assert {"frame_placements", "centroidal_momentum_matrix", "centroidal_momentum_drift"} <= \
        {f.name for f in generated.functions}
    selftest = generate_selftest(model, GenerationOptions(), generated.functions)
    selftest.write(tmp_path)
    assert not selftest.skipped
    main_c = tmp_path / "main.c"
    main_c.write_text('#include "tree_selftest.h"\nint main(void) { return tree_selftest(); }\n')
    exe = compile_c([tmp_path / "tree.c", tmp_path / "tree_selftest.c", main_c], tmp_path / "st")
    assert subprocess.run([str(exe)]).returncode == 0


# --- checks that come before any work, and failures that are one line ---

def _run(*args, env=None, **kw):
    """python -m generator with `args`; env adds to the environment."""
    return subprocess.run([sys.executable, "-m", "generator", *map(str, args)], capture_output=True, text=True,
                          env={**os.environ, **(env or {})}, **kw)


def _one_error_line(r, fragment, status=2):
    lines = r.stderr.strip().splitlines()
    assert r.returncode == status and lines and lines[-1].startswith("robot-codegen: error: "), r.stderr
    assert fragment in lines[-1] and "Traceback" not in r.stderr, r.stderr


def test_simulate_bounds_the_csv_before_generating(tmp_path):
    r = _run("simulate", "--links", "2", "--duration", "1e5", "--out", str(tmp_path / "out"),
             "--build", str(tmp_path / "build"))
    _one_error_line(r, "GB of CSV")
    assert not list(tmp_path.iterdir())
    r = _run("simulate", "--links", "2", "--duration", "0.05", "--max-csv-mb", "0.001",
             "--out", str(tmp_path / "out"), "--build", str(tmp_path / "build"))
    _one_error_line(r, "--max-csv-mb")


def test_simulate_refuses_to_overwrite_generated_files_before_generating(tmp_path):
    out = tmp_path / "out"
    assert main(["generate", "--links", "2", "--out", str(out)]) == 0
    header = (out / "planar2.h").read_bytes()
    for csv, fragment in ((out / "planar2.h", "is a generated C file"),
                          (out / "planar3_sim.c", "is one of the generated files"),
                          (tmp_path, "is a directory")):
        r = _run("simulate", "--links", "3", "--out", str(out), "--build", str(tmp_path / "build"),
                 "--csv", str(csv))
        _one_error_line(r, fragment)
    assert (out / "planar2.h").read_bytes() == header
    assert sorted(p.name for p in out.iterdir()) == ["planar2.c", "planar2.h", "planar2_base_parameters.csv",
                                                     "planar2_parameters.csv", "planar2_parameters.md",
                                                     "planar2_sim.c"]
    assert not (tmp_path / "build").exists()


def test_build_that_is_a_file_is_refused_before_generating(tmp_path):
    (tmp_path / "build").write_text("a file")
    r = _run("simulate", "--links", "2", "--out", str(tmp_path / "out"), "--build", str(tmp_path / "build"))
    _one_error_line(r, "--build")
    assert not (tmp_path / "out").exists()


def test_a_harness_that_fails_is_one_line(tmp_path):
    """A step far too large for the arm: the RK4 state overflows; the harness says which step."""
    r = _run("simulate", "--links", "2", "--step", "50", "--duration", "5000", "--out", str(tmp_path / "o"),
             "--build", str(tmp_path / "b"))
    _one_error_line(r, "the harness planar2_sim failed", status=1)
    assert "no longer finite" in r.stderr
    r = _run("plots", "--links", "2", "--step", "50", "--duration", "5000", "--build", str(tmp_path / "p"))
    _one_error_line(r, "the harness planar2_sim failed", status=1)


def test_gravity_along_the_joint_axes_warns(tmp_path):
    path = model_file(tmp_path, 'name = "paper"\ngravity = [0.0, 0.0, -9.81]\n' + GOOD_LINK)
    r = _run("generate", "--model", path, "--out", str(tmp_path / "out"))
    assert r.returncode == 0
    assert "robot-codegen: warning: paper's gravity [0.0, 0.0, -9.81] lies along the joint axes" in r.stderr
    r = _run("generate", "--links", "2", "--out", str(tmp_path / "out"))
    assert "warning" not in r.stderr


def test_ctrl_c_exits_130_with_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    child = subprocess.Popen([sys.executable, "-m", "generator", "generate", "--links", "60", "--out", str(out),
                              "--progress", "always"], stderr=subprocess.PIPE, text=True)
    first = child.stderr.readline()               # the derivation has started (progress line)
    assert "deriving the dynamics of planar60" in first, first
    child.send_signal(signal.SIGINT)
    rest = child.stderr.read()
    assert child.wait(timeout=60) == 130
    assert rest.strip().splitlines()[-1] == "robot-codegen: interrupted" and "Traceback" not in rest, rest
    assert not out.exists() or not list(out.iterdir())


# SIGINT at a chosen moment, deterministically: when generator.cli's imports reach jinja2, or
# from an atexit callback, i.e. during the interpreter's shutdown after the command finished.
SIGINT_AT = """
import atexit, builtins, os, signal, sys, time
from generator.entry import main
if sys.argv[1] == "import":
    real = builtins.__import__
    def hooked(name, *args, **kwargs):
        if name == "jinja2":
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)
        return real(name, *args, **kwargs)
    builtins.__import__ = hooked
else:
    atexit.register(lambda: (os.kill(os.getpid(), signal.SIGINT), time.sleep(0.2)))
sys.argv[0] = "robot-codegen"
sys.exit(main(["--version"]))
"""


@pytest.mark.parametrize("moment", ["import", "shutdown"])
def test_ctrl_c_during_start_up_imports_or_shutdown_exits_130_with_one_line(moment):
    run = subprocess.run([sys.executable, "-c", SIGINT_AT, moment], capture_output=True, text=True, timeout=120)
    assert run.returncode == 130, run.stderr
    assert run.stderr == "robot-codegen: interrupted\n"
    if moment == "shutdown":          # what the finished command printed is kept
        assert run.stdout.startswith("robot-codegen ")


def test_every_tool_is_a_subcommand_with_help(capsys):
    for command in (["generate"], ["simulate"], ["compare"], ["plots"], ["selftest"], ["equations"], ["firmware", "build"],
                    ["firmware", "test"], ["firmware", "check"], ["reference-data"]):
        assert main([*command, "--help"]) == 0
        assert "usage: robot-codegen " + " ".join(command) in capsys.readouterr().out
    assert main(["bench", "--help"]) == 0         # bench/run_bench.py's own help
    out = capsys.readouterr().out
    assert "--ns" in out and "--cflags" in out
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for command in ("generate", "simulate", "compare", "plots", "selftest", "firmware", "reference-data", "bench"):
        assert command in out


def test_options_that_do_not_apply_say_so():
    r = _run("firmware", "build", "--links", "2", "--precision", "double")
    _one_error_line(r, "--precision does not apply to firmware build: the firmware set is always single precision")


def test_selftest_subcommand_writes_the_selftest(tmp_path):
    assert main(["selftest", "--links", "2", "--precision", "float", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar2_selftest.c", "planar2_selftest.h"]


def test_templates_option_renders_with_the_users_copy(tmp_path):
    from generator.emission.options import PACKAGED_TEMPLATES
    mine = tmp_path / "templates"
    mine.mkdir()
    for path in PACKAGED_TEMPLATES.glob("*.j2"):
        (mine / path.name).write_text(path.read_text())
    with open(mine / "header.h.j2", "a") as fh:
        fh.write("/* my addition */\n")
    out = tmp_path / "out"
    assert main(["generate", "--links", "2", "--templates", str(mine), "--out", str(out)]) == 0
    assert (out / "planar2.h").read_text().endswith("/* my addition */\n")
    exe = compile_c([out / "planar2.c", out / "planar2_sim.c"], tmp_path / "sim")
    assert subprocess.run([str(exe), "--duration", "0.01", "--csv", str(tmp_path / "c.csv")]).returncode == 0


def test_a_fifo_or_huge_file_among_the_templates_is_refused_unread(tmp_path):
    from generator.emission.options import PACKAGED_TEMPLATES
    mine = tmp_path / "templates"
    mine.mkdir()
    for path in PACKAGED_TEMPLATES.glob("*.j2"):
        (mine / path.name).write_text(path.read_text())
    os.mkfifo(mine / "extra.j2")
    r = subprocess.run([sys.executable, "-m", "generator", "generate", "--links", "2", "--templates", str(mine),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    _one_error_line(r, "is not a regular file")
    (mine / "extra.j2").unlink()
    with open(mine / "extra.j2", "wb") as fh:
        fh.truncate(2 << 20)
    r = subprocess.run([sys.executable, "-m", "generator", "generate", "--links", "2", "--templates", str(mine),
                        "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    _one_error_line(r, "template")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("case", ["identify", "excite", "simulate", "generate", "compare", "plots", "symlink"])
def test_an_output_that_is_an_input_is_refused(tmp_path, case):
    """identify --data log.csv --out log.csv would replace the measured log by its result."""
    model = tmp_path / ("q.c" if case == "generate" else "m.json" if case == "compare" else "m.toml")
    model.write_text('name = "q"\n' + GOOD_LINK)
    log = tmp_path / ("q_joint_angles.png" if case == "plots" else "log.csv")
    log.write_text("t,q1,qd1\n0,0,0\n0.1,0,0\n")
    argv = {
        "identify": ["identify", "--model", model, "--data", log, "--out", log],
        "symlink": ["identify", "--model", model, "--data", log, "--out", tmp_path / "link.toml"],
        "excite": ["excite", "--model", model, "--out", model],
        "simulate": ["simulate", "--model", model, "--trajectory", log, "--csv", log, "--build", tmp_path / "b"],
        "generate": ["generate", "--model", model, "--out", tmp_path],
        "compare": ["compare", "--model", model, "--json", model, "--build", tmp_path / "b"],
        "plots": ["plots", "--model", model, "--csv", log, "--png-dir", tmp_path, "--build", tmp_path / "b"],
    }[case]
    if case == "symlink":
        (tmp_path / "link.toml").symlink_to(log)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    r = subprocess.run([sys.executable, "-m", "generator", *map(str, argv)], capture_output=True, text=True,
                       timeout=300)
    _one_error_line(r, "is one of this command's input files")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == before


def test_make_help_lists_the_targets():
    r = subprocess.run(["make", "-s", "-C", str(ROOT), "help"], capture_output=True, text=True)
    assert r.returncode == 0
    for target in ("make check", "make test", "make compare", "make plots", "make firmware", "make bench"):
        assert target in r.stdout, target


# -- example-robot-data paths, per-model options of firmware, the names (issue 17) --------------

UR5 = "erd:ur_description/urdf/ur5_robot.urdf"


def _make_command(*make_args, target="generate") -> list[str]:
    """The robot-codegen arguments `make <target> ...` would pass (make -n: nothing is run)."""
    import shlex
    r = subprocess.run(["make", "-n", "-s", "-C", str(ROOT), target, *make_args],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    line, = [l for l in r.stdout.splitlines() if f"robot-codegen {target} " in l]
    return shlex.split(line.split("robot-codegen ", 1)[1])


def test_the_readmes_make_model_lines_generate(tmp_path, monkeypatch):
    """Every `make MODEL=...` line of the README, as make passes it, from another directory."""
    import re
    lines = re.findall(r"^    make (MODEL=.*?)(?:\s+#.*)?$", (ROOT / "README.md").read_text(), re.M)
    assert any(UR5 in line for line in lines), lines
    monkeypatch.chdir(tmp_path)
    for k, line in enumerate(lines):
        argv = _make_command(*line.split())
        argv[argv.index("--out") + 1] = str(tmp_path / f"out{k}")
        if "models/" in argv[argv.index("--model") + 1]:
            argv[argv.index("--model") + 1] = str(ROOT / argv[argv.index("--model") + 1])
        assert main(argv) == 0, line
        name = argv[argv.index("--name") + 1] if "--name" in argv else None
        assert name is None or (tmp_path / f"out{k}" / f"{name}.h").is_file(), line


def test_a_bare_urdf_name_is_pointed_to_its_erd_path(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["generate", "--model", "ur5_robot.urdf", "--tip", "tool0", "--out", "out"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "does not exist" in err and f"example-robot-data has {UR5}" in err, err
    assert not (tmp_path / "out").exists()


def test_make_robots_says_where_the_robots_are():
    from generator.model.robots import where_robots_are
    text = where_robots_are()
    directory = Path(text.splitlines()[0].rsplit(" are in ", 1)[1])
    assert (directory / UR5.removeprefix("erd:")).is_file() and UR5 in text
    robots = (ROOT / "Makefile").read_text().split("\nrobots:", 1)[1].split("\n\n", 1)[0]
    assert "where_robots_are()" in robots


def test_firmware_takes_name_base_tip_gravity_for_one_model(capsys):
    from generator.cli import _models_from_args, parser
    argv = _make_command(f"MODEL={UR5}", "TIP=tool0", "NAME=ur5", "GRAVITY=0,0,-9.8", target="firmware")
    assert argv[:2] == ["firmware", "build"]
    args = parser().parse_args(argv)
    model, = _models_from_args(args)
    assert (model.name, model.tip_link, model.gravity) == ("ur5", "tool0", (0.0, 0.0, -9.8))
    assert main(["firmware", "build", "--links", "3", "7", "--name", "arm", "--out", "unused"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--name apply to one model, and 2 are given" in err, err
    assert "set it in each model file" not in err


def test_make_floating_passes_the_floating_base():
    """FLOATING=1 and CONTACTS= as LOCK= and MIMIC= are passed (MODEL_ARGS: every model target,
    firmware's too: make firmware reports the contact solves' sizes)."""
    from generator.cli import parser
    solo = "erd:solo_description/robots/solo12.urdf"
    argv = _make_command(f"MODEL={solo}", "FLOATING=1", "MIMIC=independent", "CONTACTS=FL_FOOT,HR_FOOT:6d",
                         target="firmware")
    args = parser().parse_args(argv)
    assert args.floating_base and args.mimic == "independent" and args.contacts == "FL_FOOT,HR_FOOT:6d", argv
    plain = _make_command(f"MODEL={solo}", target="firmware")
    assert "--floating-base" not in plain and "--contacts" not in plain


def test_make_help_names_what_exists():
    r = subprocess.run(["make", "-s", "-C", str(ROOT), "help"], capture_output=True, text=True)
    import re
    for path in re.findall(r"models/[\w.]+", r.stdout):
        assert (ROOT / path).is_file(), path
    assert "make firmware LINKS=N | MODEL=F" in r.stdout and "make firmware-test LINKS=N | MODEL=F" in r.stdout


def test_the_old_name_is_only_an_alias(tmp_path, capsys):
    assert main(["generate", "--help"]) == 0
    assert "planar-codegen" not in capsys.readouterr().out
    assert main(["generate", "--links", "2", "--out", str(tmp_path)]) == 0
    assert not [p.name for p in tmp_path.iterdir() if "planar-codegen" in p.read_text()]


# -- progress (generator/progress.py): on a terminal, or when asked; silent otherwise -------------

def test_progress_is_silent_off_a_terminal_and_shown_when_asked(tmp_path):
    """stderr a pipe (as in tests and CI): only the one summary line; --progress always or the
    environment variable: a line per phase and the functions' bar up to n/n, before the summary."""
    quiet = _run("generate", "--links", "2", "--out", tmp_path / "a")
    assert quiet.returncode == 0 and quiet.stderr.count("\n") == 1 and quiet.stderr.startswith("generated ")
    for extra, env in ((["--progress", "always"], None), ([], {"ROBOT_CODEGEN_PROGRESS": "always"})):
        loud = _run("generate", "--links", "2", "--out", tmp_path / "b", *extra, env=env)
        assert loud.returncode == 0, loud.stderr
        lines = loud.stderr.splitlines()
        assert lines[-1].startswith("generated ") and all(l.startswith("robot-codegen: [") for l in lines[:-1])
        assert "deriving the dynamics of planar2" in lines[0] and "rendering the files of planar2" in lines[-2]
        bar = [l for l in lines if "deriving and printing the C functions [" in l]
        full = re.search(r"\[(#*)(\.*)\] (\d+)/(\d+) ", bar[-1])
        assert full[1] == "#" * 24 and full[2] == "" and full[3] == full[4] and int(full[4]) > 5
        assert (tmp_path / "a" / "planar2.c").read_bytes() == (tmp_path / "b" / "planar2.c").read_bytes()
    # --progress never wins over the environment, and a bad value is one sentence
    never = _run("generate", "--links", "2", "--out", tmp_path / "c", "--progress", "never",
                 env={"ROBOT_CODEGEN_PROGRESS": "always"})
    assert never.returncode == 0 and never.stderr.count("\n") == 1
    bad = _run("generate", "--links", "2", "--out", tmp_path / "d", env={"ROBOT_CODEGEN_PROGRESS": "loud"})
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "ROBOT_CODEGEN_PROGRESS" in bad.stderr
    assert not (tmp_path / "d").exists()


def test_excite_shows_its_iterations_when_asked(tmp_path):
    quiet = _run("excite", "--links", "2", "--out", tmp_path / "a.csv", "--iterations", "2")
    assert quiet.returncode == 0 and quiet.stderr == ""
    loud = _run("excite", "--links", "2", "--out", tmp_path / "b.csv", "--iterations", "2", "--progress", "always")
    assert loud.returncode == 0, loud.stderr
    last = [l for l in loud.stderr.splitlines() if "excite: minimising cond(Yb) [" in l][-1]
    assert "] 2/2 cond(Yb) = " in last or "converged" in last


class _Terminal:
    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_progress_on_a_terminal_redraws_the_bar_in_place(monkeypatch):
    from generator import progress
    monkeypatch.setenv(progress.ENVIRONMENT, "")
    off = _Terminal()
    off.isatty = lambda: False
    assert not progress.configure("auto", stream=off)
    progress.phase("nothing")
    progress.Task("loop", 3).update(3)
    assert off.text == ""
    tty = _Terminal()
    try:
        assert progress.configure("auto", stream=tty)
        monkeypatch.setattr(progress, "REDRAW", 0.0)
        bar = progress.Task("loop", 4)
        bar.update(1)
        progress.phase("a phase between")          # starts on a line of its own
        bar.update(2, "two")
        bar.finish("stopped")                       # ends the bar where it is, once
        bar.finish("again")
    finally:
        progress.configure("never")
    lines = tty.text.split("\n")
    assert lines[0].startswith("\rrobot-codegen: [") and lines[0].endswith("[######..................] 1/4\x1b[K")
    assert lines[1].endswith(" a phase between")
    assert lines[2].endswith("2/4 two\x1b[K\rrobot-codegen: [" + lines[2].split("\rrobot-codegen: [")[-1])
    assert lines[2].endswith("[############............] 2/4 stopped\x1b[K") and lines[3] == ""
    with pytest.raises(ValueError, match="always"):
        progress.configure("loud")


# --- the auxiliary commands: bad input and missing engines are one line, exit 2 ---

def _only_error_line(r, fragment):
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("robot-codegen: error: ") and fragment in r.stderr, r.stderr


def _broken_templates(tmp_path, name, line):
    from generator.emission.options import PACKAGED_TEMPLATES
    mine = tmp_path / "templates"
    mine.mkdir()
    for path in PACKAGED_TEMPLATES.glob("*.j2"):
        (mine / path.name).write_text(path.read_text())
    with open(mine / name, "a") as fh:
        fh.write(line + "\n")
    return str(mine)


@pytest.mark.parametrize("name,line,fragment", [
    ("banner.j2", "{% if %}", "banner.j2 line "),
    ("header.h.j2", "{{ no_such_variable }}", "'no_such_variable' is undefined"),
    ("banner.j2", "{% include '../../../../etc/passwd' %}", "'../../../../etc/passwd' is not a file of"),
    ("selftest.c.j2", "{{ no_such_variable }}", "selftest.c.j2 line "),
])
def test_a_broken_template_is_one_line(tmp_path, name, line, fragment):
    out = tmp_path / "out"
    r = _run("generate", "--links", "2", "--selftest", "--templates", _broken_templates(tmp_path, name, line),
             "--out", str(out))
    _only_error_line(r, fragment)
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("content,fragment", [
    (b"not an object\n", "Magic number"),
    (b"\x7fELF\x02\x01\x01" + bytes(13), "is not a readable ELF object"),     # cut inside the header
    (None, "does not exist"),
])
def test_firmware_check_of_what_is_not_an_object_is_one_line(tmp_path, content, fragment):
    obj = tmp_path / "x.o"
    if content is not None:
        obj.write_bytes(content)
    _only_error_line(_run("firmware", "check", str(obj)), fragment)


def _without_engines(tmp_path):
    """PYTHONPATH under which `import pinocchio` and `import mujoco` fail as when not installed."""
    fake = tmp_path / "no_engines"
    fake.mkdir()
    for module in ("pinocchio", "mujoco"):
        message = f"No module named {module!r}"
        (fake / f"{module}.py").write_text(f"raise ModuleNotFoundError({message!r}, name={module!r})\n")
    return dict(__import__("os").environ, PYTHONPATH=str(fake))


@pytest.mark.parametrize("argv,fragment", [
    (["firmware", "test", "--links", "2"], "firmware test needs the reference engines (pinocchio is missing)"),
    (["bench", "--runs", "1"], "bench needs the reference engines"),
    (["reference-data", "--check"], "reference-data needs the reference engines"),
])
def test_commands_that_need_the_engines_say_so_in_one_line(tmp_path, argv, fragment):
    extra = ["--out", str(tmp_path / "out")] if argv[0] == "firmware" else []
    _only_error_line(_run(*argv, *extra, env=_without_engines(tmp_path)), fragment)


def _long_chain(tmp_path, kind, n):
    if kind == "dh":
        joint = "[[joint]]\na = 0.1\nalpha = 0.3\nmass = 1.0\ninertia = [0.01, 0, 0, 0.01, 0, 0.01]\n"
        text = 'name = "chain201"\nconvention = "dh"\n' + joint * n
        path = tmp_path / "long.toml"
    else:
        inertial = ('<inertial><origin xyz="0 0 0.05"/><mass value="1"/>'
                    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>')
        text = '<robot name="chain201"><link name="l0"/>' + "".join(
            f'<link name="l{i + 1}">{inertial}</link><joint name="j{i}" type="revolute"><parent link="l{i}"/>'
            f'<child link="l{i + 1}"/><origin xyz="0 0 0.1"/><axis xyz="{1 - i % 2} {i % 2} 0"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>' for i in range(n)) + "</robot>"
        path = tmp_path / "long_chain.urdf"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("kind", ["dh", "urdf"])
def test_a_chain_beyond_the_spatial_size_is_refused_in_one_line(tmp_path, kind):
    """--max-links 250 lets the file load; the chain's derivation has no loop form of H and the
    derivatives, so 201 joints is refused, quickly and before anything is written."""
    out = tmp_path / "out"
    r = _run("generate", "--model", _long_chain(tmp_path, kind, 201), "--max-links", "250", "--out", str(out),
             timeout=300)
    _only_error_line(r, "the chain has 201 joints; URDF and DH chains are generated up to 200")
    assert not out.exists()
