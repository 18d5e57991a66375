"""xacro files (ROS's XML macro language, `robot.urdf.xacro`) expanded to the URDF they stand for.

The xacro package (a dependency: pure Python, no ROS needed) expands properties, macros,
conditionals, arithmetic and includes exactly as `xacro robot.urdf.xacro > robot.urdf` does;
the URDF reader (generator.model.urdf) then reads the result like any URDF file. The file itself
goes through generator.model.source_file first (regular file, size cap); the expansion is held to
the same size cap. xacro's banner comment (which names the file's path) is dropped, so the same
file gives the same URDF, and the same digest, wherever it lies.

A xacro file is a program: its `${...}` expressions are Python evaluated by xacro (without
builtins), and it may include other files or read YAML. `$(find PKG)` needs a ROS workspace
and fails here with xacro's own message. Every failure is one ModelError naming the file.
"""
from __future__ import annotations

from pathlib import Path

from .planar import ModelError
from .source_file import LIMIT_HINT, read_bytes

XACRO_SUFFIX = ".xacro"


def is_xacro(path) -> bool:
    return Path(path).suffix.lower() == XACRO_SUFFIX


def expand_xacro(path, *, max_bytes: int) -> bytes:
    """The URDF (UTF-8 bytes) the xacro file at `path` expands to."""
    path = Path(path)
    read_bytes(path, what="xacro file", kind="xacro", max_bytes=max_bytes)
    import xacro                      # imported here: only xacro files need it
    try:
        document = xacro.process_file(str(path))
    except Exception as exc:          # xacro's own errors, and the XML parser's under it
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ModelError(f"{path}: xacro cannot expand the file: {reason}") from None
    for node in list(document.childNodes):       # xacro's banner, before the root element
        if node.nodeType == node.COMMENT_NODE:
            document.removeChild(node)
    data = document.toxml(encoding="utf-8")
    if len(data) > max_bytes:
        raise ModelError(f"{path}: the URDF the xacro file expands to is larger than the {max_bytes}-byte "
                         f"limit; {LIMIT_HINT} if it really is this large")
    return data
