"""Write a set of generated files into a directory: the whole set replaces the old one, or
nothing changes.

The guarantee, precisely (README, "Output files"):

1. Nothing in the output directory changes until every file of the set is complete on disk
   (written and fsynced in a staging directory inside it, so every rename stays on one
   filesystem). A failure up to then (a full disk, a target name that is a directory)
   leaves the directory as it was.
2. The renames happen under an exclusive lock on the directory (flock), so concurrent runs
   into one directory serialise; a run that cannot get the lock within LOCK_TIMEOUT fails
   with a sentence saying so. Ctrl-C, SIGTERM and SIGHUP arriving during the renames are
   held back until the set is complete, then act as usual.
3. Before the first rename a journal records the set (the commit point). If the process
   dies between renames anyway (SIGKILL, power loss), the next run into that directory
   finishes the interrupted set before it does anything else; stale staging directories
   are removed then too, so no temporary file outlives the next run. Only a journal as this
   module writes it is followed (_journal_record): a planted one moves nothing.
4. If a rename fails (an I/O error), the files already replaced are restored from hard
   links taken before the first rename, and the run fails: the old set stays whole.
5. Until such a recovery, and for a reader in the microseconds of the renames, a mixed set
   cannot be built: every generated .c checks <NAME>_GENERATION of the header it includes
   (templates/generation_check.j2) and stops the compiler with #error on a mismatch.
6. A file whose name differs from one of the set's only in case is refused (on a
   case-insensitive filesystem it is the same file; in C, `arm` and `ARM` share macros).
"""
from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import re
import shutil
import signal
import stat
import tempfile
import threading
import time
from pathlib import Path

STAGING_PREFIX = ".robot-codegen-staging-"
JOURNAL = ".robot-codegen-journal"
BACKUP_SUFFIX = ".previous"
LOCK_TIMEOUT = 60.0          # s: a generation holds the lock for milliseconds
DEFERRED_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
_STAGING_NAME = re.compile(re.escape(STAGING_PREFIX) + r"[A-Za-z0-9_]+")   # tempfile.mkdtemp's


class OutputError(Exception):
    """The set could not be written; the message says why and that nothing changed."""


def check_output_dir(path, option: str = "--out") -> Path:
    """Refuse, before any work, a directory that cannot be created or written: '' (which
    would mean the current directory by accident), an existing non-directory, a path under
    a file, an unwritable parent."""
    text = str(path)
    if not text.strip():
        raise OutputError(f"{option} must name a directory, got {text!r}")
    path = Path(text)
    probe = path
    while not probe.exists():
        if probe.is_symlink():
            raise OutputError(f"{option} {text!r}: {str(probe)!r} is a dangling symbolic link")
        probe = probe.parent
    if not probe.is_dir():
        where = "is" if probe == path else f"is under {str(probe)!r}, which is"
        raise OutputError(f"{option} {text!r} {where} a file, not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{option} {text!r}: {str(probe)!r} is not writable")
    return path


def write_files(files: dict[str, str | bytes], out_dir: str | Path) -> list[Path]:
    """Write every file (text or bytes) of the set into out_dir, or none (module docstring)."""
    out_dir = check_output_dir(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output directory {str(out_dir)!r}: {exc.strerror}") from None
    with _locked(out_dir):
        recover(out_dir)
        present = {entry.casefold(): entry for entry in os.listdir(out_dir)}
        for name in files:
            target = out_dir / name
            if (target.exists() or target.is_symlink()) and not target.is_file():
                raise OutputError(f"{target} exists and is not a regular file; nothing was written")
            other = present.get(name.casefold(), name)
            if other != name:
                # one file on a case-insensitive filesystem; for C, one header guard and one
                # set of macros (ARM_H, ARM_NDOF) for two models
                raise OutputError(f"{out_dir / other} differs from {name} only in case; choose "
                                  "another name or output directory; nothing was written")
        staging = _stage(files, out_dir)
        with _signals_deferred():       # a deferred SIGTERM kills at the end: clean up first
            try:
                _commit(out_dir, staging, list(files))
            finally:
                shutil.rmtree(staging, ignore_errors=True)
    return [out_dir / name for name in files]


def _stage(files, out_dir: Path) -> Path:
    try:
        staging = Path(tempfile.mkdtemp(prefix=STAGING_PREFIX, dir=out_dir))
    except OSError as exc:
        raise OutputError(f"cannot write to output directory {str(out_dir)!r}: {exc.strerror}; "
                          "nothing was written") from None
    try:
        for name, data in files.items():
            _write_synced(staging / name, data)
            target = out_dir / name
            if target.exists():
                _keep_previous(target, staging / (name + BACKUP_SUFFIX))
        _sync_dir(staging)
    except OSError as exc:
        shutil.rmtree(staging, ignore_errors=True)
        raise OutputError(f"cannot write to output directory {str(out_dir)!r}: {exc.strerror}; "
                          "nothing was written") from None
    return staging


def _commit(out_dir: Path, staging: Path, names: list[str]) -> None:
    journal = staging / (JOURNAL + ".new")
    try:
        _write_synced(journal, json.dumps({"staging": staging.name, "files": names}))
        os.replace(journal, out_dir / JOURNAL)
    except OSError as exc:
        raise OutputError(f"cannot write to output directory {str(out_dir)!r}: {exc.strerror}; "
                          "nothing was written") from None
    done = []
    try:
        for name in names:
            os.replace(staging / name, out_dir / name)
            done.append(name)
    except OSError as exc:
        for restored in done:        # (not `name`: the message names the file that failed)
            previous = staging / (restored + BACKUP_SUFFIX)
            if previous.exists():
                os.replace(previous, out_dir / restored)
            else:
                (out_dir / restored).unlink(missing_ok=True)
        (out_dir / JOURNAL).unlink(missing_ok=True)
        raise OutputError(f"cannot replace {out_dir / name}: {exc.strerror}; "
                          "the previous files were restored") from None
    (out_dir / JOURNAL).unlink()
    _sync_dir(out_dir)


def recover(out_dir: str | Path) -> None:
    """Finish a set whose renames were interrupted and remove stale staging directories.
    Call with the directory's lock held (write_files does)."""
    out_dir = Path(out_dir)
    journal = out_dir / JOURNAL
    if journal.exists():
        staging, names = _journal_record(out_dir, journal)
        for name in names:
            if (staging / name).exists():
                os.replace(staging / name, out_dir / name)
        journal.unlink()
        _sync_dir(out_dir)
    for entry in out_dir.iterdir():
        if entry.name.startswith(STAGING_PREFIX) and _owned(entry, stat.S_ISDIR):
            shutil.rmtree(entry, ignore_errors=True)


def _journal_record(out_dir: Path, journal: Path) -> tuple[Path, list[str]]:
    """(staging directory, file names) of a journal as _commit writes it. A planted one must
    not move files from elsewhere into out_dir: the staging directory is a directory of ours
    directly inside out_dir, named as _stage names them, and each name a plain file name
    whose staged file, if still there, is a regular file of ours (not a symbolic link)."""
    try:
        record = json.loads(journal.read_text(encoding="utf-8"))
        staging, names = record["staging"], list(record["files"])
    except (OSError, ValueError, KeyError, TypeError):
        raise OutputError(f"{journal} is damaged: check the files in {str(out_dir)!r}, "
                          "then delete it") from None
    valid = (isinstance(staging, str) and _STAGING_NAME.fullmatch(staging)
             and _owned(out_dir / staging, stat.S_ISDIR)
             and all(isinstance(n, str) and _plain_name(n) for n in names)
             and all(_owned(out_dir / staging / n, stat.S_ISREG)
                     for n in names if os.path.lexists(out_dir / staging / n)))
    if not valid:
        raise OutputError(f"{journal} does not describe a set this program staged in "
                          f"{str(out_dir)!r} (nothing was moved): check the directory, then delete it")
    return out_dir / staging, names


def _plain_name(name: str) -> bool:
    """A file name write_files can have been given for out_dir: one component, not hidden."""
    return bool(name) and name == os.path.basename(name) and not name.startswith(".") and "\0" not in name


def _owned(path: Path, is_kind) -> bool:
    """path is, itself (not through a symbolic link), of the kind and this user's."""
    try:
        info = os.lstat(path)
    except OSError:
        return False
    return is_kind(info.st_mode) and info.st_uid == os.geteuid()


@contextlib.contextmanager
def _locked(out_dir: Path):
    fd = os.open(out_dir, os.O_RDONLY | os.O_DIRECTORY)
    try:
        deadline = time.monotonic() + LOCK_TIMEOUT
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as exc:
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN):
                    raise
                if time.monotonic() > deadline:
                    raise OutputError(f"another run has been writing into {str(out_dir)!r} for "
                                      f"{LOCK_TIMEOUT:g} s; nothing was written") from None
                time.sleep(0.02)
        yield
    finally:
        os.close(fd)


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT/SIGTERM/SIGHUP until the block ends, then act on the first that came.
    Python runs handlers in the main thread only, so elsewhere this cannot intervene."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {s: signal.signal(s, lambda signum, frame: caught.append(signum))
                for s in DEFERRED_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, signal.SIG_DFL if handler is None else handler)   # None: set outside Python
        if caught:
            signal.raise_signal(caught[0])


def _write_synced(path: Path, data: str | bytes) -> None:
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    try:
        view = memoryview(raw)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    finally:
        os.close(fd)
    os.chmod(path, 0o644)        # not the umask's: generated files are meant to be shared


def _keep_previous(target: Path, backup: Path) -> None:
    try:
        os.link(target, backup)
    except OSError:              # a filesystem without hard links
        shutil.copy2(target, backup)


def _sync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
