"""The on-target self-test: every model's firmware set and <prefix>_selftest.c linked into one
image for QEMU's mps2-an386 (Cortex-M4 with FPU), run under qemu-system-arm with semihosting."""
from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path

from ...emission.options import GenerationOptions
from .contract import analyse_object, firmware_options
from .toolchain import CPU_FLAGS, FirmwareError, compile_object, cross, run, tool
from ...paths import FIRMWARE_SOURCES
from ...emission.render import generate
from ...model.joint_types import joint_types_of
from ...verification.selftest import generate_selftest

# startup, main, linker script: firmware/, shipped as package data (generator/firmware_sources)
FIRMWARE_DIR = FIRMWARE_SOURCES
QEMU_MACHINE = "mps2-an386"
QEMU_TIMEOUT = 120


@dataclass
class QemuRun:
    returncode: int
    output: str
    results: dict[str, dict]            # prefix -> {"selftest": 0, "stack_rk4_step": ..., "pass": bool}

    @property
    def passed(self) -> bool:
        return self.returncode == 0 and bool(self.results) and all(
            r["pass"] for r in self.results.values()) and "RESULT PASS" in self.output


_RESULT_LINE = re.compile(r"^(\w+)((?: \w+=-?\d+)+) (PASS|FAIL)$")


def parse_qemu_output(text: str) -> dict[str, dict]:
    results = {}
    for line in text.splitlines():
        m = _RESULT_LINE.match(line.strip())
        if m:
            values = {k: int(v) for k, v in (kv.split("=") for kv in m.group(2).split())}
            values["pass"] = m.group(3) == "PASS"
            results[m.group(1)] = values
    return results


def build_image(models, out_dir: Path, opt: str = "O2", options: GenerationOptions = GenerationOptions(),
                selftests: dict | None = None) -> Path:
    """One ELF for mps2-an386 with every model's firmware set and self-test linked in.
    `selftests` may map a prefix to ready SelftestFiles (tests use it to plant a fault)."""
    names = [m.name for m in models]
    if len(set(names)) != len(names):
        raise FirmwareError(f"two models share a prefix: {names}; give each its own --name")
    src = out_dir / "image" / "src"
    objs_dir = out_dir / "image" / opt
    src.mkdir(parents=True, exist_ok=True)
    objects, layouts = [], []
    for model in models:
        generated = generate(model, firmware_options(options))
        chain = generated.model           # a planar arm's chain: its nq and joints
        layouts += [f"#define {model.name.upper()}_FW_NQ {chain.nq}",
                    f"#define {model.name.upper()}_FW_QUATERNIONS "
                    + ", ".join(map(str, [*quaternion_starts(chain), -1])),
                    f"#define {model.name.upper()}_FW_ANGLES " + ", ".join(map(str, angle_entries(chain)))]
        generated.write(src)
        (src / f"{model.name}_sim.c").unlink(missing_ok=True)
        selftest = (selftests or {}).get(model.name) or generate_selftest(
            model, generated.options, generated.functions)
        selftest.write(src)
        for name in (f"{model.name}.c", f"{model.name}_selftest.c"):
            obj = objs_dir / Path(name).with_suffix(".o")
            su = compile_object(src / name, obj, opt, include_dirs=[src])
            report = analyse_object(obj, su, opt, allowed_prefixes=(f"{model.name}_",))
            if report.problems:
                raise FirmwareError(f"{name}: " + "; ".join(report.problems))
            objects.append(obj)
    header = ["/* Written by generator.tools.firmware: the models linked into this image, with the",
              " * harness's q layout of each: its length, where its quaternions start (-1 ends) and which",
              " * entries are angles. */"]
    for model in models:
        header += [f'#include "{model.name}.h"', f'#include "{model.name}_selftest.h"']
    header += layouts
    header += ["#define FW_MODELS(X) " + " ".join(f"X({m.name}, {m.name.upper()})" for m in models),
               f'#define FW_TARGET "{QEMU_MACHINE} (Cortex-M4F), -{opt}"', ""]
    (src / "fw_models.h").write_text("\n".join(header))
    for name in ("main.c", "startup.c"):
        obj = objs_dir / Path(name).with_suffix(".o")
        compile_object(FIRMWARE_DIR / name, obj, opt, include_dirs=[src, FIRMWARE_DIR],
                       contract=False)
        objects.append(obj)
    elf = out_dir / "image" / f"selftest-{opt}.elf"
    run([cross("gcc"), *CPU_FLAGS, "-nostartfiles", "-T", FIRMWARE_DIR / "mps2_an386.ld",
          "-Wl,--gc-sections", f"-Wl,-Map={elf.with_suffix('.map')}", *objects,
          "-lm", "-lc", "-lnosys", "-o", elf], "linking the self-test image")
    return elf


def quaternion_starts(model) -> list[int]:
    """The index in q of each joint's quaternion (the last 4 of a joint with nq > nv)."""
    return [at + kind.nq - 4 for at, kind in zip(model.idx_q, joint_types_of(model)) if kind.nq != kind.nv]


def angle_entries(model) -> list[int]:
    """Per entry of q: 1 for a 1-DOF joint's angle (the harness scales those up to reach libm's
    slow argument reduction), 0 for a length or a quaternion's component (kept ordinary, or H
    of a body slid kilometres away is singular in float)."""
    return [int(kind.nq == 1 and kind.position_unit == "rad") for kind in joint_types_of(model)
            for _ in range(kind.nq)]


def run_qemu(elf: Path, timeout: float = QEMU_TIMEOUT) -> QemuRun:
    cmd = [tool("qemu-system-arm"), "-machine", QEMU_MACHINE, "-cpu", "cortex-m4",
           "-nographic", "-monitor", "none", "-serial", "none",
           "-semihosting-config", "enable=on,target=native", "-kernel", str(elf)]
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"").decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        raise FirmwareError(f"qemu-system-arm did not finish in {timeout} s "
                            f"(a fault loop or a missing semihosting exit?):\n{out}") from None
    output = result.stdout + result.stderr
    return QemuRun(result.returncode, output, parse_qemu_output(output))
