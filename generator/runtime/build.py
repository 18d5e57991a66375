"""Compile generated C with the host compiler (the harness layer's only contact with gcc)."""
from __future__ import annotations

import functools
import os
import shlex
import subprocess
from pathlib import Path

STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


class BuildError(RuntimeError):
    pass


class HarnessError(RuntimeError):
    """The harness ran and failed, e.g. an RK4 step of a stiff model was not finite."""


def compiler() -> list[str]:
    return shlex.split(os.environ.get("CC", "gcc"))


# the widest vector the compiler targets, by the macro it predefines
_VECTORS = (("__AVX512F__", 64), ("__AVX__", 32))


@functools.cache
def vector_bytes(flags: tuple[str, ...] = ("-march=native",)) -> int:
    """The bytes of the widest SIMD vector the host compiler targets with `flags` (by default
    the build machine's, -march=native): 64 with AVX-512F, 32 with AVX (AVX2), else 16 (SSE2,
    NEON), also where the compiler refuses the flags."""
    result = subprocess.run([*compiler(), *flags, "-dM", "-E", "-x", "c", os.devnull],
                            capture_output=True, text=True)
    macros = set(line.split()[1] for line in result.stdout.splitlines() if line.startswith("#define "))
    return next((size for macro, size in _VECTORS if macro in macros), 16)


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
    """The harness's command line for one run of `case`, a generator.verification.paper_case.PaperCase
    (templates/sim.c.j2)."""
    return [str(harness), "--amplitude", repr(float(case.amplitude)), "--frequency",
            repr(float(case.frequency)), "--duration", repr(float(case.duration)),
            "--step", repr(float(case.step)), "--csv", str(csv)]


def csv_stamp(prefix: str, generation: str, case) -> str:
    """The first line the harness writes into its CSV (templates/sim.c.j2), without the newline."""
    return (f"# {prefix} generation 0x{generation}, amplitude {case.amplitude:.17g}, "
            f"frequency {case.frequency:.17g}, duration {case.duration:.17g}, step {case.step:.17g}")


def run_case(harness: str | Path, csv: str | Path, case) -> str:
    """Run the harness once for `case`; its output, or HarnessError with its one-line complaint."""
    result = subprocess.run(harness_command(harness, csv, case), capture_output=True, text=True)
    if result.returncode != 0:
        lines = result.stderr.strip().splitlines() or [f"exit status {result.returncode}"]
        raise HarnessError(f"the harness {Path(harness).name} failed: {lines[-1]}")
    return result.stdout
