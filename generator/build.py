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


def compile_harness(generated_paths, build_dir: str | Path, name: str, extra_flags=()) -> Path:
    """The host harness <build_dir>/<name>_sim from the generated .c files of one model."""
    sources = [Path(p) for p in generated_paths if Path(p).suffix == ".c"]
    return compile_c(sources, Path(build_dir) / f"{name}_sim", extra_flags=extra_flags)


def harness_command(harness: str | Path, csv: str | Path, case) -> list[str]:
    """The harness's command line for one run of `case`, a generator.paper_case.PaperCase
    (templates/sim.c.j2)."""
    return [str(harness), "--amplitude", repr(float(case.amplitude)), "--frequency",
            repr(float(case.frequency)), "--duration", repr(float(case.duration)),
            "--step", repr(float(case.step)), "--csv", str(csv)]
