"""Cross-build the firmware set for Cortex-M4F and prove the embedded contract (the command line).

    python -m generator.firmware build [--links N ... | --model F.toml ...] [--opt O2 Os]
    python -m generator.firmware test  [--links N ... | --model F.toml ...] [--opt O2]
    python -m generator.firmware check OBJECT.o ...

``build`` generates the firmware set (<prefix>.h, <prefix>.c) in single precision, compiles
it with Debian's arm-none-eabi-gcc for a Cortex-M4F (-mcpu=cortex-m4 -mthumb
-mfpu=fpv4-sp-d16 -mfloat-abi=hard) at each optimisation level with the contract's warning
flags as errors, and prints .text/.rodata/.data/.bss and the stack (-fstack-usage) of every
function. It fails when an object

* references a symbol outside libm's float functions (a double helper __aeabi_d*, malloc,
  free, printf, memcpy, ... are all refused),
* has writable static data (.data, .bss or COMMON), or code that addresses any,
* has a function whose stack is not static (a VLA or alloca), or
* misses the size targets (n <= 7: forward_dynamics + rk4_step .text <= 8 KiB, the
  rk4_step -> forward_dynamics stack <= 512 B); ``--no-targets`` reports without enforcing.

``test`` also generates each model's <prefix>_selftest.c (generator.selftest, references by
Pinocchio), links every model given into one image for QEMU's mps2-an386 (Cortex-M4 with
FPU) with firmware/startup.c, firmware/main.c and firmware/mps2_an386.ld, runs it under
qemu-system-arm with semihosting and fails unless every model's self-test returns 0. The
image also measures the stack each entry point really uses (libm included) by painting.

The toolchain comes from Debian (gcc-arm-none-eabi, libnewlib-arm-none-eabi,
qemu-system-arm): ``make firmware-deps`` installs it.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..loaders import load_any_model
from ..model import ModelError, parse_link_count, uniform_model
from ..options import PARAMETER_MODES
from .contract import COMPILER_RUNTIME, analyse_object, build_model, format_table
from .qemu import QEMU_MACHINE, QEMU_TIMEOUT, build_image, run_qemu
from .toolchain import OPT_LEVELS, FirmwareError


def _models(args) -> list:
    try:
        models = [load_any_model(p) for p in args.model or []]
        models += [uniform_model(parse_link_count(n)) for n in args.links or []]
    except ModelError as exc:
        raise FirmwareError(str(exc)) from None
    return models or [uniform_model(7)]


def cmd_build(args) -> int:
    out = Path(args.out)
    failures = []
    for model in _models(args):
        build = build_model(model, out, args.opt, args.params, args.strict)
        print(format_table(build))
        print()
        for opt, report in build.reports.items():
            failures += [f"{model.name} -{opt}: {p}" for p in report.problems]
            print(f"{model.name} -{opt}: undefined symbols: {', '.join(report.undefined) or 'none'}")
            for f in report.functions.values():
                runtime = sorted(f.external & COMPILER_RUNTIME)
                if runtime and not args.strict:
                    print(f"  note: {f.name} calls {', '.join(runtime)}: GCC turned a loop into "
                          "a call of its freestanding runtime (allowed; --strict refuses it)")
        if not args.no_targets:
            failures += build.target_problems()
        print()
    if failures:
        for f in failures:
            print(f"FAIL: {f}", file=sys.stderr)
        return 1
    print("firmware: every object passed the symbol, static-data and stack checks"
          + ("" if args.no_targets else " and the size targets (n <= 7)"))
    return 0


def cmd_test(args) -> int:
    out = Path(args.out)
    models = _models(args)
    status = 0
    for opt in args.opt:
        elf = build_image(models, out, opt, args.params)
        run = run_qemu(elf, args.timeout)
        print(run.output.rstrip())
        if not run.passed:
            print(f"FAIL: the self-test image {elf} failed on {QEMU_MACHINE} "
                  f"(exit status {run.returncode})", file=sys.stderr)
            status = 1
    return status


def cmd_check(args) -> int:
    status = 0
    for obj in args.objects:
        su = Path(obj).with_suffix(".su")
        report = analyse_object(obj, su if su.exists() else None)
        for p in report.problems:
            print(f"{obj}: {p}")
        status |= bool(report.problems)
    return status


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="python -m generator.firmware",
                                  description=__doc__.splitlines()[0])
    sub = top.add_subparsers(dest="command", required=True)

    def common(p, opts):
        p.add_argument("--links", nargs="+", action="extend", help="uniform arms of N links")
        p.add_argument("--model", nargs="+", action="extend", help="TOML model files")
        p.add_argument("--out", default="build/firmware", help="build directory")
        p.add_argument("--opt", nargs="+", choices=("O0", "O1", "O2", "O3", "Os", "Oz"),
                       default=list(opts), help=f"optimisation levels (default {' '.join(opts)})")
        p.add_argument("--params", choices=PARAMETER_MODES, default="baked")

    b = sub.add_parser("build", help="cross-compile the float firmware set, report and check")
    common(b, OPT_LEVELS)
    b.add_argument("--no-targets", action="store_true", help="report the size targets only")
    b.add_argument("--strict", action="store_true",
                   help="refuse memset/memcpy/memmove/memcmp too (only libm's float functions)")
    b.set_defaults(run=cmd_build)
    t = sub.add_parser("test", help=f"run the self-test on qemu-system-arm -M {QEMU_MACHINE}")
    common(t, ("O2",))
    t.add_argument("--timeout", type=float, default=QEMU_TIMEOUT)
    t.set_defaults(run=cmd_test)
    c = sub.add_parser("check", help="symbol and static-data check of object files")
    c.add_argument("objects", nargs="+")
    c.set_defaults(run=cmd_check)
    return top


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except FirmwareError as exc:
        print(f"firmware: error: {exc}", file=sys.stderr)
        return 2
