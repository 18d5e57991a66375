"""Reading a model file safely: one reader for every loader (planar TOML, DH, URDF, overlay).

A model file must be a regular file (a FIFO or /dev/zero would block or never end), at most
`max_bytes` long (MAX_FILE_BYTES, 1 MiB, by default), and UTF-8; a leading UTF-8 byte
order mark is accepted and dropped. Every failure is one ModelError naming the file.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import ModelError

# Model files above this size are refused unless the caller raises it (max_bytes,
# --max-file-bytes): real descriptions are kilobytes, and a wrong path must not read gigabytes.
MAX_FILE_BYTES = 1 << 20
_BOM = b"\xef\xbb\xbf"


def _open(path: Path, what: str, kind: str) -> int:
    try:
        # O_NONBLOCK: opening a FIFO for reading must not wait for a writer.
        return os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise ModelError(f"{what} {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ModelError(f"{what} {str(path)!r} is a directory, not a {kind} file") from None
    except PermissionError:
        raise ModelError(f"{what} {str(path)!r} cannot be read (permission denied)") from None
    except OSError as exc:
        raise ModelError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None


LIMIT_HINT = "raise the limit (max_bytes=..., --max-file-bytes on the command line)"


def read_bytes(path: str | Path, *, what: str = "model file", kind: str = "TOML",
               max_bytes: int = MAX_FILE_BYTES, limit_hint: str = LIMIT_HINT) -> bytes:
    """The file's bytes, BOM removed, after the checks above. `what` names the file in
    messages ("model file", "URDF file"), `kind` is what a directory is not, `limit_hint`
    says how to raise the size limit."""
    path = Path(path)
    fd = _open(path, what, kind)
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise ModelError(f"{what} {str(path)!r} is a directory, not a {kind} file")
        if not stat.S_ISREG(info.st_mode):
            raise ModelError(f"{what} {str(path)!r} is not a regular file (a pipe, device or socket "
                             f"cannot be a {kind} file)")
        too_big = ModelError(f"{what} {str(path)!r} is larger than the {max_bytes}-byte limit; "
                             f"{limit_hint} if the file really is this large")
        if info.st_size > max_bytes:
            raise too_big
        chunks, size = [], 0
        while size <= max_bytes:             # a file growing while read still stops at the cap
            try:
                chunk = os.read(fd, max_bytes + 1 - size)
            except OSError as exc:
                raise ModelError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        if size > max_bytes:
            raise too_big
    finally:
        os.close(fd)
    data = b"".join(chunks)
    return data[len(_BOM):] if data.startswith(_BOM) else data


def read_text(path: str | Path, *, what: str = "model file", kind: str = "TOML",
              max_bytes: int = MAX_FILE_BYTES, limit_hint: str = LIMIT_HINT) -> str:
    """read_bytes decoded as UTF-8 (a ModelError if it is not)."""
    data = read_bytes(path, what=what, kind=kind, max_bytes=max_bytes, limit_hint=limit_hint)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ModelError(f"{what} {str(path)!r} is not UTF-8 text") from None


def read_start(path: str | Path, size: int) -> bytes | None:
    """Up to `size` first bytes of a regular file, None for anything else or an unreadable file
    (a FIFO where a stamp or banner is looked for must not block)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        return os.read(fd, size) if stat.S_ISREG(os.fstat(fd).st_mode) else None
    except OSError:
        return None
    finally:
        os.close(fd)
