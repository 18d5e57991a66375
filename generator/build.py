"""Compile generated C with the host compiler (the harness layer's only contact with gcc)."""
from __future__ import annotations

import os
import shlex
import subprocess
from pathlib import Path

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


class BuildError(RuntimeError):
    pass


def compiler() -> list[str]:
    return shlex.split(os.environ.get("CC", "gcc"))


def compile_c(sources, output: str | Path, *, shared: bool = False, optimise: str = "-O2",
              extra_flags=()) -> Path:
    """Compile `sources` with warnings as errors into an executable or shared library."""
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    include_dirs = sorted({f"-I{Path(s).parent}" for s in sources})
    cmd = [*compiler(), *STRICT_FLAGS, optimise, *include_dirs, *extra_flags]
    if shared:
        cmd += ["-shared", "-fPIC"]
    cmd += [str(s) for s in sources] + ["-o", str(output), "-lm"]
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        raise BuildError(f"compilation failed: {' '.join(cmd)}\n{result.stderr}")
    return output
