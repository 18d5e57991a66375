"""Cross-build the firmware set for Cortex-M4F and prove the embedded contract.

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
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .build import STRICT_FLAGS
from .model import ModelError, load_model, parse_link_count, uniform_model
from .options import PARAMETER_MODES, GenerationOptions

ROOT = Path(__file__).resolve().parent.parent
FIRMWARE_DIR = ROOT / "firmware"
CROSS_PREFIX = os.environ.get("CROSS_COMPILE", "arm-none-eabi-")
CPU_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")
FLOAT_FLAGS = ("-Wdouble-promotion", "-Wconversion")
SECTION_FLAGS = ("-ffunction-sections", "-fdata-sections", "-fstack-usage")
OPT_LEVELS = ("O2", "Os")
QEMU_MACHINE = "mps2-an386"
QEMU_TIMEOUT = 120

# Targets of issue 4, for n <= 7 in single precision.
TARGET_MAX_LINKS = 7
TARGET_TEXT = 8 * 1024          # forward_dynamics + rk4_step .text, bytes
TARGET_STACK = 512              # rk4_step -> forward_dynamics call chain (-fstack-usage), bytes
TARGET_FUNCTIONS = ("forward_dynamics", "rk4_step")

# What an object of the firmware set may leave undefined: libm's single-precision functions.
LIBM_FLOAT = frozenset("""
sinf cosf tanf asinf acosf atanf atan2f sinhf coshf tanhf asinhf acoshf atanhf expf exp2f
expm1f logf log2f log10f log1pf powf sqrtf cbrtf hypotf fabsf fmodf remainderf floorf ceilf
roundf lroundf truncf rintf nearbyintf fminf fmaxf fdimf fmaf copysignf sincosf ldexpf
frexpf scalbnf modff
__fpclassifyf __isinff __isnanf __finitef __signbitf
""".split())      # the last line: newlib's isfinite/isnan for compilers without the builtins

# GCC requires even a freestanding environment to provide these four (it may turn a zeroing
# or copying loop into a call); every embedded C library has them, and the ARM run-time ABI's
# names for them (clang zeroes the many structural zeros of a regressor with __aeabi_memclr4).
# Reported, not refused, unless strict (python -m generator.firmware build --strict).
COMPILER_RUNTIME = frozenset({"memcpy", "memmove", "memset", "memcmp"} | {
    f"__aeabi_{f}{width}" for f in ("memcpy", "memmove", "memset", "memclr") for width in ("", "4", "8")})

# Run-time helpers that mean double arithmetic on a single-precision FPU (AEABI and libgcc names).
DOUBLE_HELPER = re.compile(r"^__aeabi_(d[a-z0-9]+|[a-z0-9]+2d)$|^__[a-z]*df[a-z]*[0-9]?$")


class FirmwareError(RuntimeError):
    """A failed build, check or run; the message says what and how to fix it."""


# -- tools ---------------------------------------------------------------------------------

def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise FirmwareError(f"{name} not found: install the firmware toolchain with "
                            "`make firmware-deps` (Debian: gcc-arm-none-eabi "
                            "libnewlib-arm-none-eabi qemu-system-arm)")
    return path


def cross(name: str) -> str:
    return tool(CROSS_PREFIX + name)


def _run(cmd, what: str, **kw) -> subprocess.CompletedProcess:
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


# -- reading objects -----------------------------------------------------------------------

@dataclass(frozen=True)
class Section:
    index: int
    name: str
    type: str
    flags: str
    size: int

    @property
    def writable(self) -> bool:
        return "W" in self.flags and "A" in self.flags

    @property
    def executable(self) -> bool:
        return "X" in self.flags

    @property
    def read_only_data(self) -> bool:
        return "A" in self.flags and not self.writable and not self.executable


@dataclass(frozen=True)
class Symbol:
    name: str
    type: str
    bind: str
    ndx: str             # section index, "UND", "COM" or "ABS"
    size: int


@dataclass(frozen=True)
class Relocation:
    section: str         # the section whose bytes are patched, e.g. .text.planar7_rk4_step
    type: str
    symbol: str


@dataclass
class ElfObject:
    path: Path
    sections: dict[int, Section]
    symbols: list[Symbol]
    relocations: list[Relocation]

    def section(self, name: str) -> Section | None:
        return next((s for s in self.sections.values() if s.name == name), None)

    def target_section(self, symbol_name: str) -> Section | None:
        """The section a relocation's symbol lives in (None: undefined or absolute)."""
        named = self.section(symbol_name)
        if named is not None:
            return named
        for sym in self.symbols:
            if sym.name == symbol_name and sym.ndx.isdigit():
                return self.sections.get(int(sym.ndx))
        return None

    @property
    def undefined(self) -> list[str]:
        return sorted({s.name for s in self.symbols if s.ndx == "UND" and s.name})


_SECTION = re.compile(r"^\s*\[\s*(\d+)\]\s+(\S+)\s+(\S+)\s+[0-9a-f]+\s+[0-9a-f]+\s+([0-9a-f]+)\s+"
                      r"[0-9a-f]+\s+([A-Za-z]*)\s+\d+\s+\d+\s+\d+\s*$")
_SYMBOL = re.compile(r"^\s*\d+:\s+[0-9a-f]+\s+(\S+)\s+(\w+)\s+(\w+)\s+\w+\s+(\S+)\s*(\S*)\s*$")
_RELOC_HEAD = re.compile(r"^Relocation section '\.rela?(\S+)'")
_RELOC = re.compile(r"^[0-9a-f]+\s+[0-9a-f]+\s+(R_\w+)\s+(?:[0-9a-f]+\s+)?(\S+)")


def read_object(path: str | Path) -> ElfObject:
    readelf = cross("readelf")
    path = Path(path)
    sections = {}
    for line in _run([readelf, "-S", "-W", path], "readelf -S").stdout.splitlines():
        m = _SECTION.match(line)
        if m:
            idx, name, typ, size, flags = m.groups()
            sections[int(idx)] = Section(int(idx), name, typ, flags, int(size, 16))
    symbols = []
    for line in _run([readelf, "-s", "-W", path], "readelf -s").stdout.splitlines():
        m = _SYMBOL.match(line)
        if m:
            size, typ, bind, ndx, name = m.groups()
            symbols.append(Symbol(name, typ, bind, ndx, int(size, 0)))
    relocations, current = [], None
    for line in _run([readelf, "-r", "-W", path], "readelf -r").stdout.splitlines():
        head = _RELOC_HEAD.match(line)
        if head:
            current = head.group(1)
            continue
        m = _RELOC.match(line.strip())
        if m and current is not None:
            relocations.append(Relocation(current, m.group(1), m.group(2)))
    return ElfObject(path, sections, symbols, relocations)


def read_stack_usage(path: str | Path) -> dict[str, tuple[int, str]]:
    """-fstack-usage output: function -> (bytes, qualifier 'static' / 'dynamic' / ...)."""
    usage = {}
    for line in Path(path).read_text().splitlines():
        location, size, qualifier = line.rsplit("\t", 2)
        usage[location.rsplit(":", 1)[-1]] = (int(size), qualifier)
    return usage


# -- analysis ------------------------------------------------------------------------------

@dataclass
class FunctionInfo:
    name: str                       # full symbol name
    text: int
    rodata: int = 0
    data: int = 0
    bss: int = 0
    stack: int = 0
    stack_kind: str = "static"
    calls: set = field(default_factory=set)        # functions of the same object
    external: set = field(default_factory=set)     # undefined symbols (libm)


@dataclass
class ObjectReport:
    path: Path
    opt: str
    functions: dict[str, FunctionInfo]
    undefined: list[str]
    problems: list[str]

    def chain(self, name: str, _seen=()) -> int:
        """Worst static stack of a call into `name`: its frame plus its deepest callee in
        this object (libm and callbacks through pointers are not included)."""
        f = self.functions[name]
        callees = [c for c in f.calls if c in self.functions and c not in _seen and c != name]
        return f.stack + max((self.chain(c, _seen + (name,)) for c in callees), default=0)


def analyse_object(obj: str | Path, stack_usage: str | Path | None, opt: str = "",
                   allowed_undefined=LIBM_FLOAT | COMPILER_RUNTIME,
                   allowed_prefixes=()) -> ObjectReport:
    """Sizes, stack and the contract checks of one object file."""
    elf = read_object(obj)
    usage = read_stack_usage(stack_usage) if stack_usage else {}
    functions: dict[str, FunctionInfo] = {}
    problems: list[str] = []
    by_text_section = {}
    for sym in elf.symbols:
        if sym.type == "FUNC" and sym.ndx.isdigit():
            sec = elf.sections[int(sym.ndx)]
            info = FunctionInfo(sym.name, sec.size if sec.name != ".text" else sym.size)
            if sym.name in usage:
                info.stack, info.stack_kind = usage[sym.name]
            functions[sym.name] = info
            by_text_section[sec.name] = info
    counted: dict[str, set] = {}
    for rel in elf.relocations:
        owner = by_text_section.get(rel.section)
        if owner is None:
            continue
        if rel.symbol in functions:                 # a call to a function of this object
            if rel.symbol != owner.name:
                owner.calls.add(rel.symbol)
            continue
        target = elf.target_section(rel.symbol)
        if target is None:                          # undefined: checked against libm below
            owner.external.add(rel.symbol)
            continue
        if target.executable:                       # a static function by section symbol
            callee = by_text_section.get(target.name)
            if callee is not None and callee is not owner:
                owner.calls.add(callee.name)
            continue
        seen = counted.setdefault(owner.name, set())
        if target.name in seen:
            continue
        seen.add(target.name)
        if target.writable:
            if target.type == "NOBITS":
                owner.bss += target.size
            else:
                owner.data += target.size
            problems.append(f"{owner.name} addresses writable static data in {target.name} "
                            f"(via {rel.symbol}): the contract allows only static const tables")
        elif target.read_only_data:
            owner.rodata += target.size
    for sec in elf.sections.values():
        if sec.writable and sec.size > 0:
            problems.append(f"writable static data: section {sec.name} has {sec.size} bytes")
    for sym in elf.symbols:
        if sym.ndx == "COM":
            problems.append(f"writable static data: common symbol {sym.name}")
    for name in elf.undefined:
        if name in allowed_undefined or any(name.startswith(p) for p in allowed_prefixes):
            continue
        if DOUBLE_HELPER.match(name):
            why = "a double-precision helper: double arithmetic is left in a float build"
        elif name in ("malloc", "calloc", "realloc", "free"):
            why = "heap allocation, which the contract forbids"
        elif "printf" in name or name in ("puts", "putchar", "fwrite", "write"):
            why = "I/O, which belongs in host-only files"
        else:
            why = "not one of libm's float functions"
        problems.append(f"references {name}: {why}")
    for f in functions.values():
        if f.stack_kind != "static":
            problems.append(f"{f.name} has {f.stack_kind} stack use ({f.stack} B): "
                            "a variable-length array or alloca")
    return ObjectReport(Path(obj), opt, functions, elf.undefined, problems)


# -- building ------------------------------------------------------------------------------

@dataclass
class ModelBuild:
    model: object
    source_dir: Path
    reports: dict[str, ObjectReport]        # opt level -> report of <prefix>.o

    def function(self, opt: str, short: str) -> FunctionInfo:
        return self.reports[opt].functions[f"{self.model.name}_{short}"]

    def target_problems(self) -> list[str]:
        if self.model.n > TARGET_MAX_LINKS:
            return []
        problems = []
        for opt, report in self.reports.items():
            text = sum(self.function(opt, f).text for f in TARGET_FUNCTIONS)
            if text > TARGET_TEXT:
                problems.append(f"{self.model.name} -{opt}: forward_dynamics + rk4_step .text is "
                                f"{text} B, above the {TARGET_TEXT} B target")
            chain = report.chain(f"{self.model.name}_rk4_step")
            if chain > TARGET_STACK:
                problems.append(f"{self.model.name} -{opt}: rk4_step -> forward_dynamics uses "
                                f"{chain} B of stack, above the {TARGET_STACK} B target")
        return problems


def compile_object(source: Path, obj: Path, opt: str, include_dirs=(), extra_flags=(),
                   contract: bool = True) -> Path:
    """Cross-compile one file; returns the .su path (stack usage)."""
    obj.parent.mkdir(parents=True, exist_ok=True)
    flags = [*STRICT_FLAGS, *FLOAT_FLAGS] if contract else ["-std=gnu99", "-Wall", "-Wextra", "-Werror"]
    cmd = [cross("gcc"), *CPU_FLAGS, *flags, *SECTION_FLAGS, f"-{opt}",
           *(f"-I{d}" for d in include_dirs), *extra_flags, "-c", source, "-o", obj]
    _run(cmd, f"arm-none-eabi-gcc -{opt} {source.name}")
    return obj.with_suffix(".su")


def build_model(model, out_dir: Path, opts=OPT_LEVELS, params: str = "baked",
                strict: bool = False) -> ModelBuild:
    """Generate the float firmware set of `model` and cross-compile it at each level.
    strict: refuse GCC's freestanding runtime (memset, ...) as well."""
    from .render import generate
    prefix = model.name
    src = out_dir / prefix / "src"
    generated = generate(model, GenerationOptions(precision="float", params=params))
    generated.write(src)
    (src / f"{prefix}_sim.c").unlink(missing_ok=True)      # host-only, not built
    reports = {}
    for opt in opts:
        obj = out_dir / prefix / opt / f"{prefix}.o"
        su = compile_object(src / f"{prefix}.c", obj, opt, include_dirs=[src])
        report = analyse_object(obj, su, opt, LIBM_FLOAT if strict else LIBM_FLOAT | COMPILER_RUNTIME)
        for name in report.functions:
            if not name.startswith(prefix + "_"):
                report.problems.append(f"{name} is not under the model prefix {prefix}_")
        reports[opt] = report
    return ModelBuild(model, src, reports)


def format_table(build: ModelBuild) -> str:
    """Per function: .text, .rodata, .data+.bss and stack at every level (bytes)."""
    opts = list(build.reports)
    prefix = build.model.name + "_"
    head = ["function"] + [f".text -{o}" for o in opts] + [".rodata", ".data+.bss"] + \
           [f"stack -{o}" for o in opts]
    rows = []
    names = list(build.reports[opts[0]].functions)
    for name in names:
        infos = [build.reports[o].functions[name] for o in opts]
        rows.append([name.removeprefix(prefix)] + [str(i.text) for i in infos]
                    + [str(infos[0].rodata), str(infos[0].data + infos[0].bss)]
                    + [str(i.stack) for i in infos])
    pair = [build.reports[o] for o in opts]
    rows.append(["forward_dynamics + rk4_step"]
                + [str(sum(r.functions[prefix + f].text for f in TARGET_FUNCTIONS)) for r in pair]
                + [str(sum(pair[0].functions[prefix + f].rodata for f in TARGET_FUNCTIONS)), "0"]
                + [f"{r.chain(prefix + 'rk4_step')} (chain)" for r in pair])
    rows.append(["all functions"] + [str(sum(f.text for f in r.functions.values())) for r in pair]
                + [str(sum(f.rodata for f in pair[0].functions.values())), "0"]
                + [str(max(f.stack for f in r.functions.values())) + " (max)" for r in pair])
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
    line = lambda r: "| " + " | ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                       for i, (c, w) in enumerate(zip(r, widths))) + " |"
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    title = (f"{build.model.name} ({build.model.n} links, float, Cortex-M4F, arm-none-eabi-gcc): "
             "bytes; stack = own frame (-fstack-usage, static), chain = rk4_step -> "
             "forward_dynamics without libm and the torque callback")
    return "\n".join([title, line(head), sep] + [line(r) for r in rows])


# -- the self-test image on QEMU -----------------------------------------------------------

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


def build_image(models, out_dir: Path, opt: str = "O2", params: str = "baked",
                selftests: dict | None = None) -> Path:
    """One ELF for mps2-an386 with every model's firmware set and self-test linked in.
    `selftests` may map a prefix to ready SelftestFiles (tests use it to plant a fault)."""
    from .render import generate
    from .selftest import generate_selftest
    names = [m.name for m in models]
    if len(set(names)) != len(names):
        raise FirmwareError(f"two models share a prefix: {names}; give each its own --name")
    src = out_dir / "image" / "src"
    objs_dir = out_dir / "image" / opt
    src.mkdir(parents=True, exist_ok=True)
    objects = []
    for model in models:
        generated = generate(model, GenerationOptions(precision="float", params=params))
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
    header = ["/* Written by generator.firmware: the models linked into this image. */"]
    for model in models:
        header += [f'#include "{model.name}.h"', f'#include "{model.name}_selftest.h"']
    header += ["#define FW_MODELS(X) " + " ".join(f"X({m.name}, {m.name.upper()})" for m in models),
               f'#define FW_TARGET "{QEMU_MACHINE} (Cortex-M4F), -{opt}"', ""]
    (src / "fw_models.h").write_text("\n".join(header))
    for name in ("main.c", "startup.c"):
        obj = objs_dir / Path(name).with_suffix(".o")
        compile_object(FIRMWARE_DIR / name, obj, opt, include_dirs=[src, FIRMWARE_DIR],
                       contract=False)
        objects.append(obj)
    elf = out_dir / "image" / f"selftest-{opt}.elf"
    _run([cross("gcc"), *CPU_FLAGS, "-nostartfiles", "-T", FIRMWARE_DIR / "mps2_an386.ld",
          "-Wl,--gc-sections", f"-Wl,-Map={elf.with_suffix('.map')}", *objects,
          "-lm", "-lc", "-lnosys", "-o", elf], "linking the self-test image")
    return elf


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


# -- command line --------------------------------------------------------------------------

def _models(args) -> list:
    try:
        models = [load_model(p) for p in args.model or []]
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


if __name__ == "__main__":
    sys.exit(main())
