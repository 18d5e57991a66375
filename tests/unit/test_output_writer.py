"""The output writer (generator/emission/output.py) called directly, no compiler: a set is written
whole, a failure before the renames leaves the directory as it was with no half-written or
staging file, and what cannot be written is refused up front. (tests/system/test_output.py
covers signals, SIGKILL recovery and the command line.)"""
from __future__ import annotations

import errno
import fcntl
import os
import stat

import pytest

from generator.emission import output

OLD = {"arm.h": "old header\n", "arm.c": "old source\n"}
NEW = {"arm.h": "new header\n", "arm.c": "new source\n", "arm.bin": b"\x00\xff binary"}


def contents(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def as_bytes(files):
    return {name: data.encode() if isinstance(data, str) else data for name, data in sorted(files.items())}


def test_a_set_is_written_whole_text_and_bytes(tmp_path):
    out = tmp_path / "new" / "dir"                   # created, parents too
    assert output.write_files(NEW, out) == [out / name for name in NEW]
    assert contents(out) == as_bytes(NEW)
    assert {stat.S_IMODE(p.stat().st_mode) for p in out.iterdir()} == {0o644}


def test_a_new_set_replaces_the_old_and_leaves_other_files_alone(tmp_path):
    output.write_files(OLD, tmp_path)
    (tmp_path / "notes.txt").write_text("mine")
    output.write_files(NEW, tmp_path)
    assert contents(tmp_path) == {**as_bytes(NEW), "notes.txt": b"mine"}


@pytest.mark.parametrize("failing_call", [1, 2, 3])
def test_a_failed_write_changes_nothing_and_leaves_no_file(tmp_path, monkeypatch, failing_call):
    """A full disk at the first or a later staged file, or at the journal (the third
    _write_synced of a two-file set): nothing replaced, nothing half-written left behind."""
    output.write_files(OLD, tmp_path)
    before = contents(tmp_path)
    real, calls = output._write_synced, []

    def full_disk(path, data):
        calls.append(path)
        if len(calls) == failing_call:
            real(path, data[: len(data) // 2])       # half of it on disk, then the error
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, data)

    monkeypatch.setattr(output, "_write_synced", full_disk)
    with pytest.raises(output.OutputError, match="No space left on device; nothing was written"):
        output.write_files({"arm.h": "new header\n", "arm.c": "new source\n"}, tmp_path)
    assert contents(tmp_path) == before                # no staging directory, journal or part file


def test_a_held_lock_times_out_with_a_sentence(tmp_path, monkeypatch):
    monkeypatch.setattr(output, "LOCK_TIMEOUT", 0.1)
    fd = os.open(tmp_path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)                 # another run holds the directory
        with pytest.raises(output.OutputError, match="another run has been writing into .* nothing was written"):
            output.write_files(NEW, tmp_path)
    finally:
        os.close(fd)
    assert contents(tmp_path) == {}


def test_refusals_before_any_work(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    for path, message in [("", "--out must name a directory, got ''"), ("  ", "--out must name a directory"),
                          (afile, "is a file, not a directory"),
                          (afile / "sub", f"is under {str(afile)!r}, which is a file"),
                          (tmp_path / "dangling" / "sub", "is a dangling symbolic link")]:
        with pytest.raises(output.OutputError) as info:
            output.check_output_dir(path, "--build")
        assert message.replace("--out", "--build") in str(info.value)
        with pytest.raises(output.OutputError):
            output.write_files(NEW, path)
    assert output.check_output_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "dangling"]    # nothing created


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_an_unwritable_directory_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(output.OutputError, match="is not writable"):
        output.check_output_dir(locked / "out")


def test_a_directory_in_the_way_or_a_name_differing_in_case_is_refused(tmp_path):
    output.write_files(OLD, tmp_path)
    (tmp_path / "arm.bin").mkdir()
    with pytest.raises(output.OutputError, match="arm.bin exists and is not a regular file; nothing was written"):
        output.write_files(NEW, tmp_path)
    with pytest.raises(output.OutputError, match="arm.h differs from ARM.h only in case"):
        output.write_files({"ARM.h": "x"}, tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {"arm.h", "arm.c", "arm.bin"}
    assert (tmp_path / "arm.h").read_text() == OLD["arm.h"] and (tmp_path / "arm.c").read_text() == OLD["arm.c"]
