"""The Cortex-M4F cross toolchain (Debian's arm-none-eabi-gcc, qemu-system-arm): finding the
tools, running them, and the compile line of the firmware contract."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from ...runtime.build import STRICT_FLAGS

CROSS_PREFIX = os.environ.get("CROSS_COMPILE", "arm-none-eabi-")
CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
FLOAT_FLAGS = ("-Wdouble-promotion", "-Wconversion")
SECTION_FLAGS = ("-ffunction-sections", "-fdata-sections", "-fstack-usage")
OPT_LEVELS = ("O2", "Os")


class FirmwareError(RuntimeError):
    """A failed build, check or run; the message says what and how to fix it."""


def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise FirmwareError(f"{name} not found: install the firmware toolchain with "
                            "`make firmware-deps` (Debian: gcc-arm-none-eabi "
                            "libnewlib-arm-none-eabi qemu-system-arm)")
    return path


def cross(name: str) -> str:
    return tool(CROSS_PREFIX + name)


def run(cmd, what: str, **kw) -> subprocess.CompletedProcess:
    result = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if result.returncode != 0:
        raise FirmwareError(f"{what} failed ({result.returncode}): {' '.join(map(str, cmd))}\n"
                            f"{result.stdout}{result.stderr}")
    return result


def toolchain_available() -> bool:
    try:
        cross("gcc")
        tool("qemu-system-arm")
    except FirmwareError:
        return False
    return True


def compile_object(source: Path, obj: Path, opt: str, include_dirs=(), extra_flags=(),
                   contract: bool = True) -> Path:
    """Cross-compile one file; returns the .su path (stack usage)."""
    obj.parent.mkdir(parents=True, exist_ok=True)
    flags = [*STRICT_FLAGS, *FLOAT_FLAGS] if contract else ["-std=gnu99", "-Wall", "-Wextra", "-Werror"]
    cmd = [cross("gcc"), *CPU_FLAGS, *flags, *SECTION_FLAGS, f"-{opt}",
           *(f"-I{d}" for d in include_dirs), *extra_flags, "-c", source, "-o", obj]
    run(cmd, f"arm-none-eabi-gcc -{opt} {source.name}")
    return obj.with_suffix(".su")
