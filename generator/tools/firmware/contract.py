"""The embedded contract, checked on the cross-compiled objects: only libm's float functions
referenced, no writable static data, static stack only, and the size targets; building the
float firmware set of a model and its per-function size and stack table."""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ...emission.api import Build, functions_for
from ...emission.options import GenerationOptions
from ...model.faces import PLANAR, SPATIAL
from .elf import read_object, read_stack_usage
from .toolchain import OPT_LEVELS, compile_object
from ...emission.render import generate

# The size targets, single precision, for two pairs of the registry's functions (generator/emission/api.py):
# the .text of the pair and the stack of its call chain (-fstack-usage), bytes. One rule for every model (docs/firmware.md):
# the numbers below are a 7-joint planar arm's; a spatial chain (6 x 6 inertias, general
# placements) gets twice them, and above 7 joints each grows as the code does: the .text and
# the forward dynamics' stack with n / 7, the linearised step's stack with (n / 7)^2.
# forward_dynamics + rk4_step: issue 4's 8 KiB and 512 B. rk4_step_linearized with the
# forward_dynamics_derivatives it calls: the derivatives issue's 24 KiB, and 3 KiB of stack rather
# than the 2 KiB asked for, which this scheme cannot meet: K = dk/d(q, qd, tau) and the stage's
# three n x n derivatives are 9 n^2 floats (1.7 KiB at n = 7) before the derivatives' own frame
# (about 1 KiB).
TARGET_LINKS = 7
SPATIAL_TARGET_FACTOR = 2
TARGET_FACTOR = {PLANAR: 1, SPATIAL: SPATIAL_TARGET_FACTOR}
TARGET_TEXT = 8 * 1024
TARGET_STACK = 512
TARGET_FUNCTIONS = ("forward_dynamics", "rk4_step")
DERIVATIVE_TARGET_TEXT = 24 * 1024
DERIVATIVE_TARGET_STACK = 3 * 1024
DERIVATIVE_FUNCTIONS = ("forward_dynamics_derivatives", "rk4_step_linearized")


@dataclass(frozen=True)
class SizeTarget:
    functions: tuple[str, ...]      # whose .text is summed, with every other function the entry calls
    entry: str                      # the call chain whose stack is counted
    text: int | None                # the 7-joint planar arm's targets, bytes (None: reported only)
    stack: int | None
    stack_growth: int = 1           # the stack target grows with (n / 7) ** stack_growth

    def limits(self, model) -> tuple[int, int]:
        """(.text, stack) targets for `model` (the rule above)."""
        kind = TARGET_FACTOR[model.face]
        scale = max(1.0, model.nv / TARGET_LINKS)      # by the degrees of freedom (a floating base's 6 too)
        return int(self.text * kind * scale), int(self.stack * kind * scale ** self.stack_growth)


SIZE_TARGETS = (SizeTarget(TARGET_FUNCTIONS, "rk4_step", TARGET_TEXT, TARGET_STACK, 1),
                SizeTarget(DERIVATIVE_FUNCTIONS, "rk4_step_linearized", DERIVATIVE_TARGET_TEXT,
                           DERIVATIVE_TARGET_STACK, 2))
# Sizes reported with no target (the whole-body control issue asks for them): the contact solves
# of a model with contacts (--contacts), each with what it calls.
REPORTED = tuple(SizeTarget((f,), f, None, None) for f in ("contact_dynamics", "contact_impulse"))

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
# Reported, not refused, unless strict (python -m generator.tools.firmware build --strict).
COMPILER_RUNTIME = frozenset({"memcpy", "memmove", "memset", "memcmp"} | {
    f"__aeabi_{f}{width}" for f in ("memcpy", "memmove", "memset", "memclr") for width in ("", "4", "8")})

# Run-time helpers that mean double arithmetic on a single-precision FPU (AEABI and libgcc names).
DOUBLE_HELPER = re.compile(r"^__aeabi_(d[a-z0-9]+|[a-z0-9]+2d)$|^__[a-z]*df[a-z]*[0-9]?$")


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

    def reach(self, name: str) -> list[str]:
        """`name` and every function of this object it calls, directly or not, in call order
        (a floating model's rk4_step also calls integrate and its static helpers)."""
        found, todo = [], [name]
        while todo:
            f = todo.pop(0)
            if f not in found:
                found.append(f)
                todo += sorted(c for c in self.functions[f].calls if c in self.functions)
        return found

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


@dataclass
class ModelBuild:
    model: object
    source_dir: Path
    reports: dict[str, ObjectReport]        # opt level -> report of <prefix>.o

    def function(self, opt: str, short: str) -> FunctionInfo:
        return self.reports[opt].functions[f"{self.model.name}_{short}"]

    def target_code(self, opt: str, target: SizeTarget) -> list[FunctionInfo]:
        """What the target's .text counts: its pair and every other function the entry reaches
        (integrate and its helpers for a model with quaternions; none for a chain of 1-DOF joints)."""
        report, prefix = self.reports[opt], self.model.name + "_"
        pair = [prefix + f for f in target.functions]
        return [report.functions[f] for f in pair + [f for f in report.reach(prefix + target.entry) if f not in pair]]

    def target_callees(self, target: SizeTarget) -> list[str]:
        """The functions other than the pair that the entry reaches at any level."""
        prefix = self.model.name + "_"
        callees = {f.name.removeprefix(prefix) for opt in self.reports for f in self.target_code(opt, target)}
        return sorted(callees - set(target.functions))

    def target_label(self, target: SizeTarget, names: bool = True) -> str:
        """The pair, and the other functions its entry calls (by name, or how many)."""
        others = self.target_callees(target)
        listed = ", ".join(others) if names else f"{len(others)} more it calls"
        return " + ".join(target.functions) + (f" (+ {listed})" if others else "")

    def size_checks(self) -> list[tuple[str, bool]]:
        """(line, met) per level and target: the .text of each pair with what its entry calls,
        and its stack chain, against its targets."""
        checks = []
        verdict = lambda value, limit: "met" if value <= limit else "NOT MET"
        for opt, report in self.reports.items():
            for target in SIZE_TARGETS:
                text_limit, stack_limit = target.limits(self.model)
                text = sum(f.text for f in self.target_code(opt, target))
                chain = report.chain(f"{self.model.name}_{target.entry}")
                met = text <= text_limit and chain <= stack_limit
                checks.append((f"{self.model.name} -{opt}: {self.target_label(target)} .text {text} B "
                               f"(target <= {text_limit}: {verdict(text, text_limit)}), stack chain {chain} B "
                               f"(target <= {stack_limit}: {verdict(chain, stack_limit)})", met))
        return checks

    def reported(self) -> list[SizeTarget]:
        """The REPORTED entries this model's object has (a model with contacts: both)."""
        return [r for r in REPORTED if all(f"{self.model.name}_{r.entry}" in report.functions
                                           for report in self.reports.values())]

    def reported_lines(self) -> list[str]:
        """Per level and reported entry: its .text with what it calls, and its stack chain."""
        return [f"{self.model.name} -{opt}: {self.target_label(r)} .text "
                f"{sum(f.text for f in self.target_code(opt, r))} B, stack chain "
                f"{report.chain(f'{self.model.name}_{r.entry}')} B (reported, no target)"
                for opt, report in self.reports.items() for r in self.reported()]

    def target_problems(self) -> list[str]:
        return [line for line, met in self.size_checks() if not met]


def firmware_options(options: GenerationOptions = GenerationOptions()) -> GenerationOptions:
    """The firmware set is single precision; every other option is the caller's."""
    return options.replace(precision="float")


def build_model(model, out_dir: Path, opts=OPT_LEVELS, options: GenerationOptions = GenerationOptions(),
                strict: bool = False) -> ModelBuild:
    """Generate the float firmware set of `model` and cross-compile it at each level.
    strict: refuse GCC's freestanding runtime (memset, ...) as well."""
    prefix = model.name
    src = out_dir / prefix / "src"
    generated = generate(model, firmware_options(options))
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
        for entry in functions_for(generated.model, Build(options.params)):
            if f"{prefix}_{entry.name}" not in report.functions:
                report.problems.append(f"{prefix}_{entry.name}, a function of the C API (generator/emission/api.py), "
                                       "is not in the object")
        reports[opt] = report
    return ModelBuild(generated.model, src, reports)      # the one model (a planar arm's chain)


def format_table(build: ModelBuild) -> str:
    """Per function: .text, .rodata, .data+.bss and stack at every level (bytes)."""
    opts = list(build.reports)
    prefix = build.model.name + "_"
    head = ["function"] + [f".text -{o}" for o in opts] + [".rodata", ".data+.bss"] + \
           [f"stack -{o}" for o in opts]
    rows = []
    # every level's functions: GCC inlines a static helper at one level and not at another ("-")
    names = list(dict.fromkeys(name for o in opts for name in build.reports[o].functions))
    for name in names:
        infos = [build.reports[o].functions.get(name) for o in opts]
        first = next(i for i in infos if i is not None)
        rows.append([name.removeprefix(prefix)] + [str(i.text) if i else "-" for i in infos]
                    + [str(first.rodata), str(first.data + first.bss)]
                    + [str(i.stack) if i else "-" for i in infos])
    pair = [build.reports[o] for o in opts]
    for target in (*SIZE_TARGETS, *build.reported()):
        rows.append([build.target_label(target, names=False)]
                    + [str(sum(f.text for f in build.target_code(o, target))) for o in opts]
                    + [str(sum(f.rodata for f in build.target_code(opts[0], target))), "0"]
                    + [f"{r.chain(prefix + target.entry)} (chain)" for r in pair])
    rows.append(["all functions"] + [str(sum(f.text for f in r.functions.values())) for r in pair]
                + [str(sum(f.rodata for f in pair[0].functions.values())), "0"]
                + [str(max(f.stack for f in r.functions.values())) + " (max)" for r in pair])
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
    line = lambda r: "| " + " | ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                       for i, (c, w) in enumerate(zip(r, widths))) + " |"
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    first, *others = (f"{t.entry} -> {' + '.join(f for f in t.functions if f != t.entry)}" for t in SIZE_TARGETS)
    title = (f"{build.model.name} ({build.model.n} links, float, Cortex-M4F, arm-none-eabi-gcc): "
             f"bytes; stack = own frame (-fstack-usage, static), chain = {first} "
             f"{''.join(f'({o}) ' for o in others)}without libm and the torque callback")
    return "\n".join([title, line(head), sep] + [line(r) for r in rows])
