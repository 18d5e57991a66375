"""Cross-build the firmware set for Cortex-M4F and prove the embedded contract (the command line).

    robot-codegen firmware build [--links N ... | --model F.toml ...] [--opt O2 Os]
    robot-codegen firmware test  [--links N ... | --model F.toml ...] [--opt O2]
    robot-codegen firmware check OBJECT.o ...

(``python -m generator.tools.firmware ...`` is the same command; the options are parsed by
generator/cli.py, which shares the model and generation options with every subcommand.)

``build`` generates the firmware set (<prefix>.h, <prefix>.c) in single precision, compiles
it with Debian's arm-none-eabi-gcc for a Cortex-M4F (-mcpu=cortex-m4 -mthumb
-mfpu=fpv4-sp-d16 -mfloat-abi=hard) at each optimisation level with the contract's warning
flags as errors, and prints .text/.rodata/.data/.bss and the stack (-fstack-usage) of every
function. It fails when an object

* references a symbol outside libm's float functions (a double helper __aeabi_d*, malloc,
  free, printf, memcpy, ... are all refused),
* has writable static data (.data, .bss or COMMON), or code that addresses any,
* has a function whose stack is not static (a VLA or alloca), or
* misses a size target: forward_dynamics + rk4_step .text <= 8 KiB and the rk4_step ->
  forward_dynamics stack <= 512 B, rk4_step_linearized + forward_dynamics_derivatives .text
  <= 24 KiB and its stack chain <= 3 KiB, for a planar arm of up to 7 joints; twice that for
  a spatial chain; above 7 joints scaled with n / 7 ((n / 7)^2 for the linearised step's
  stack), as contract.SIZE_TARGETS says; a pair's .text includes every other function its
  entry calls (a model with quaternions: integrate and its helpers). Every model's lines say met or NOT MET;
  ``--no-targets`` prints them without failing. A model with contacts (--contacts) also gets a
  line per level for contact_dynamics and contact_impulse (.text with what each calls, and the
  stack chain), reported with no target.

``test`` also generates each model's <prefix>_selftest.c (generator.verification.selftest, references by
Pinocchio), links every model given into one image for QEMU's mps2-an386 (Cortex-M4 with
FPU) with firmware/startup.c, firmware/main.c and firmware/mps2_an386.ld, runs it under
qemu-system-arm with semihosting and fails unless every model's self-test returns 0. The
image also measures the stack each entry point really uses (libm included) by painting.

The toolchain comes from Debian (gcc-arm-none-eabi, libnewlib-arm-none-eabi,
qemu-system-arm): ``make firmware-deps`` installs it.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from elftools.common.exceptions import ELFError

from ...errors import UsageError
from ...emission.options import GenerationOptions
from .contract import COMPILER_RUNTIME, analyse_object, build_model, format_table
from .elf import read_object
from .qemu import QEMU_MACHINE, build_image, run_qemu


def cmd_build(models, out: Path, opts, options: GenerationOptions, strict: bool, targets: bool) -> int:
    failures, unmet = [], []
    for model in models:
        build = build_model(model, out, opts, options, strict)
        print(format_table(build))
        print()
        for opt, report in build.reports.items():
            failures += [f"{model.name} -{opt}: {p}" for p in report.problems]
            print(f"{model.name} -{opt}: undefined symbols: {', '.join(report.undefined) or 'none'}")
            for f in report.functions.values():
                runtime = sorted(f.external & COMPILER_RUNTIME)
                if runtime and not strict:
                    print(f"  note: {f.name} calls {', '.join(runtime)}: GCC turned a loop into "
                          "a call of its freestanding runtime (allowed; --strict refuses it)")
        checks = build.size_checks()
        print("\n".join([line for line, _ in checks] + build.reported_lines()))
        (failures if targets else unmet).extend(line for line, met in checks if not met)
        print()
    if failures:
        for f in failures:
            print(f"FAIL: {f}", file=sys.stderr)
        return 1
    print("firmware: every object passed the symbol, static-data and stack checks, and "
          + (f"{len(unmet)} size target line(s) above NOT MET (--no-targets: reported, not enforced)"
             if unmet else "every size target above is met"))
    return 0


def cmd_test(models, out: Path, opts, options: GenerationOptions, timeout: float) -> int:
    status = 0
    for opt in opts:
        try:
            elf = build_image(models, out, opt, options)
        except ImportError as exc:        # the self-tests' references come from Pinocchio
            raise UsageError(f"firmware test needs the reference engines ({exc.name} is missing): "
                             "pip install the package's [test] extra") from None
        run = run_qemu(elf, timeout)
        print(run.output.rstrip())
        if not run.passed:
            print(f"FAIL: the self-test image {elf} failed on {QEMU_MACHINE} "
                  f"(exit status {run.returncode})", file=sys.stderr)
            status = 1
    return status


def cmd_check(objects) -> int:
    for obj in objects:       # every object readable before any report
        if not Path(obj).is_file():
            raise UsageError(f"{obj} {'is not a regular file' if os.path.lexists(obj) else 'does not exist'}")
        try:
            read_object(obj)
        # what pyelftools raises on a file that is not ELF or is cut short or corrupt
        except (ELFError, OSError, AttributeError, TypeError, ValueError, IndexError, KeyError) as exc:
            raise UsageError(f"{obj} is not a readable ELF object ({exc})") from None
    status = 0
    for obj in objects:
        su = Path(obj).with_suffix(".su")
        report = analyse_object(obj, su if su.exists() else None)
        for p in report.problems:
            print(f"{obj}: {p}")
        status |= bool(report.problems)
    return status
