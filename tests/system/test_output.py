"""The output set is replaced whole or not at all (generator/emission/output.py), and a mixed set
cannot be compiled (<NAME>_GENERATION)."""
from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from generator.emission import output
from generator.runtime.build import STRICT_FLAGS, compiler
from generator.cli import main
from generator.model.planar import uniform_model
from generator.model.planar_loader import as_chain
from generator.emission.options import GenerationOptions
from generator.emission.render import generate, generation_stamp

# Runs the command line with a signal sent to itself at the Nth rename(2), as
# `strace -e inject=rename:signal=SIG:when=N` would, without needing strace.
SIGNAL_AT_RENAME = """
import os, signal, sys
from generator.cli import main
sig, when, calls, real = getattr(signal, sys.argv[1]), int(sys.argv[2]), [0], os.replace
def replace(src, dst):
    calls[0] += 1
    if calls[0] == when:
        os.kill(os.getpid(), sig)
    real(src, dst)
os.replace = replace
sys.exit(main(sys.argv[3:]))
"""


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "generator", *args], capture_output=True, text=True)


def _signal_at_rename(sig: str, when: int, *args):
    return subprocess.run([sys.executable, "-c", SIGNAL_AT_RENAME, sig, str(when), *args],
                          capture_output=True, text=True)


def _precisions(out: Path) -> dict[str, str]:
    """Which generation each file of planar3's set is from, by its typedef/literals."""
    header = (out / "planar3.h").read_text()
    source = (out / "planar3.c").read_text()
    return {"h": "float" if "typedef float" in header else "double",
            "c": "float" if "precision float" in source else "double"}


def _compiles(out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([*compiler(), *STRICT_FLAGS, "-c", str(out / "planar3.c"), "-o", os.devnull],
                          capture_output=True, text=True)


def _leftovers(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir() if p.name.startswith(".robot-codegen"))


def test_ctrl_c_between_renames_still_replaces_the_whole_set(tmp_path):
    assert _cli("generate", "--links", "3", "--out", str(tmp_path)).returncode == 0
    r = _signal_at_rename("SIGINT", 2, "generate", "--links", "3", "--precision", "float",
                          "--out", str(tmp_path))
    assert r.returncode == 130 and r.stderr.strip() == "robot-codegen: interrupted", r.stderr
    assert _precisions(tmp_path) == {"h": "float", "c": "float"}
    assert _compiles(tmp_path).returncode == 0
    assert _leftovers(tmp_path) == []


def test_sigkill_between_renames_cannot_compile_and_is_finished_by_the_next_run(tmp_path):
    assert _cli("generate", "--links", "3", "--out", str(tmp_path)).returncode == 0
    # renames: the journal, planar3.h, then killed before planar3.c
    r = _signal_at_rename("SIGKILL", 3, "generate", "--links", "3", "--precision", "float",
                          "--out", str(tmp_path))
    assert r.returncode == -signal.SIGKILL
    assert _precisions(tmp_path) == {"h": "float", "c": "double"}        # mixed on disk ...
    build = _compiles(tmp_path)
    assert build.returncode != 0 and "not from the generation" in build.stderr   # ... but refused
    # the next run into the directory, of any model, finishes the interrupted set first
    assert _cli("generate", "--links", "2", "--out", str(tmp_path)).returncode == 0
    assert _precisions(tmp_path) == {"h": "float", "c": "float"}
    assert _compiles(tmp_path).returncode == 0
    assert _leftovers(tmp_path) == []


def test_a_target_that_is_a_directory_changes_nothing(tmp_path, capsys):
    assert main(["generate", "--links", "3", "--out", str(tmp_path)]) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    (tmp_path / "planar3_sim.c").unlink()
    (tmp_path / "planar3_sim.c").mkdir()
    capsys.readouterr()
    assert main(["generate", "--links", "3", "--precision", "float", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is not a regular file; nothing was written" in err and len(err.strip().splitlines()) == 1
    for name in ("planar3.h", "planar3.c"):
        assert (tmp_path / name).read_bytes() == before[name]
    assert _leftovers(tmp_path) == []


def test_a_failed_rename_restores_the_previous_set(tmp_path, monkeypatch):
    old = {"a.h": "old a", "b.c": "old b"}
    output.write_files(old, tmp_path)
    real, calls = os.replace, []

    def failing(src, dst):
        calls.append(dst)
        if len(calls) == 3:                      # journal, a.h, then b.c fails
            raise OSError(5, "Input/output error")
        real(src, dst)

    monkeypatch.setattr(os, "replace", failing)
    with pytest.raises(output.OutputError, match="previous files were restored") as failure:
        output.write_files({"a.h": "new a", "b.c": "new b", "c.c": "new c"}, tmp_path)
    assert f"cannot replace {tmp_path / 'b.c'}:" in str(failure.value)      # the one that failed
    monkeypatch.setattr(os, "replace", real)
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == old


def test_concurrent_runs_into_one_directory_serialise(tmp_path):
    fd = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)           # another run holds the directory
        child = subprocess.Popen([sys.executable, "-m", "generator", "generate", "--links", "2",
                                  "--out", str(tmp_path)], stderr=subprocess.PIPE, text=True)
        time.sleep(2.0)
        assert child.poll() is None and not list(tmp_path.glob("planar2*"))
    finally:
        os.close(fd)                              # releases the lock
    assert child.wait(timeout=60) == 0, child.stderr.read()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar2.c", "planar2.h", "planar2_base_parameters.csv",
                                                          "planar2_parameters.csv", "planar2_parameters.md",
                                                          "planar2_sim.c"]


def test_names_differing_only_in_case_are_refused(tmp_path):
    assert _cli("generate", "--links", "2", "--name", "ARM", "--out", str(tmp_path)).returncode == 0
    r = _cli("generate", "--links", "2", "--name", "arm", "--out", str(tmp_path))
    assert r.returncode == 2 and "differs from arm.h only in case" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ARM.c", "ARM.h", "ARM_base_parameters.csv",
                                                          "ARM_parameters.csv", "ARM_parameters.md", "ARM_sim.c"]


def test_a_header_of_another_generation_stops_the_build(tmp_path):
    model = uniform_model(3)
    generate(model, GenerationOptions(precision="float")).write(tmp_path)
    (tmp_path / "planar3.c").write_text(generate(model).files["planar3.c"])
    build = _compiles(tmp_path)
    assert build.returncode != 0 and "#error" in build.stderr


def test_the_generation_stamp_covers_model_every_option_and_the_templates(tmp_path):
    model, base = as_chain(uniform_model(3)), GenerationOptions()
    stamps = {generation_stamp(model, base), generation_stamp(as_chain(uniform_model(3, mass=2.5)), base)}
    for change in (dict(precision="float"), dict(params="runtime"), dict(trig="libm"),
                   dict(forward_dynamics="aba")):
        stamps.add(generation_stamp(model, base.replace(**change)))
    templates = tmp_path / "templates"
    templates.mkdir()
    for path in base.template_dir.glob("*.j2"):
        (templates / path.name).write_text(path.read_text())
    copy = base.replace(templates=str(templates))
    assert generation_stamp(model, copy) == generation_stamp(model, base)    # same text, same code
    with open(templates / "source.c.j2", "a") as fh:
        fh.write("/* edited */\n")
    stamps.add(generation_stamp(model, copy))
    assert len(stamps) == 7
    files = generate(model, base.replace(precision="float")).files
    stamp = generation_stamp(model, base.replace(precision="float"))
    assert f"#define PLANAR3_GENERATION 0x{stamp}UL" in files["planar3.h"]
    assert all(f"generation 0x{stamp}" in text for text in files.values())


def test_stale_staging_directories_are_removed_by_the_next_run(tmp_path):
    stale = tmp_path / (output.STAGING_PREFIX + "killed")
    stale.mkdir()
    (stale / "planar2.h").write_text("half")
    output.write_files({"x.h": "x"}, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.h"]


def _plant(out: Path, staging: str, files: list[str]) -> None:
    out.mkdir(exist_ok=True)
    (out / output.JOURNAL).write_text(__import__("json").dumps({"staging": staging, "files": files}))


def _planted_cases(tmp_path):
    """(journal's staging, files) a hostile journal may name; each would move a file of
    `elsewhere` into --out if recovery trusted it."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "secret.h").write_text("secret")
    inside = output.STAGING_PREFIX + "abc123_x"
    return elsewhere, [
        (str(elsewhere), ["secret.h"]),                                # an absolute path replaces --out
        ("../elsewhere", ["secret.h"]),
        (inside, ["../../elsewhere/secret.h"]),
        (inside, [str(elsewhere / "secret.h")]),
        (inside, ["link.h"]),                                          # a symbolic link staged
        ("not-a-staging-dir", ["secret.h"]),
    ]


def test_a_planted_journal_moves_nothing_into_out(tmp_path):
    elsewhere, cases = _planted_cases(tmp_path)
    for k, (staging, files) in enumerate(cases):
        out = tmp_path / f"out{k}"
        _plant(out, staging, files)
        (out / (output.STAGING_PREFIX + "abc123_x")).mkdir()
        (out / (output.STAGING_PREFIX + "abc123_x") / "link.h").symlink_to(elsewhere / "secret.h")
        (out / "not-a-staging-dir").symlink_to(elsewhere)
        with pytest.raises(output.OutputError, match="does not describe a set this program staged"):
            output.write_files({"x.h": "x"}, out)
        assert (elsewhere / "secret.h").read_text() == "secret", (staging, files)
        assert not (out / "secret.h").exists() and not (out / "x.h").exists() and not (out / "link.h").exists()


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a directory to another user needs root")
def test_a_journal_naming_another_users_staging_directory_is_refused(tmp_path):
    out = tmp_path / "out"
    staging = out / (output.STAGING_PREFIX + "abc123_x")
    staging.mkdir(parents=True)
    (staging / "planar2.h").write_text("theirs")
    os.chown(staging, 65534, 65534)
    _plant(out, staging.name, ["planar2.h"])
    with pytest.raises(output.OutputError, match="does not describe"):
        output.write_files({"x.h": "x"}, out)
    assert not (out / "planar2.h").exists()


def test_a_planted_journal_is_one_line_exit_2_on_the_command_line(tmp_path):
    elsewhere, _ = _planted_cases(tmp_path)
    out = tmp_path / "out"
    _plant(out, str(elsewhere), ["secret.h"])
    result = _cli("generate", "--links", "2", "--out", str(out))
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("robot-codegen: error: ") and result.stderr.count("\n") == 1, result.stderr
    assert (elsewhere / "secret.h").exists() and not (out / "secret.h").exists()
