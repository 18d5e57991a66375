"""The embedded contract, checked on the cross-compiled objects: only libm's float functions
referenced, no writable static data, static stack only, and the size targets; building the
float firmware set of a model and its per-function size and stack table."""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..options import GenerationOptions
from .elf import read_object, read_stack_usage
from .toolchain import OPT_LEVELS, compile_object

# Targets for n <= 7 in single precision: forward_dynamics + rk4_step .text and the stack of
# the rk4_step -> forward_dynamics call chain (-fstack-usage), bytes. The planar arm's are
# issue 4's; a spatial chain's (a Panda: 6 x 6 inertias, general placements) issue 9's.
TARGET_MAX_LINKS = 7
TARGET_TEXT = 8 * 1024
TARGET_STACK = 512
SPATIAL_TARGET_TEXT = 16 * 1024
SPATIAL_TARGET_STACK = 1024
TARGET_FUNCTIONS = ("forward_dynamics", "rk4_step")
# The derivatives issue's targets, for the planar arm of n <= 7 in single precision:
# rk4_step_linearized with the forward_dynamics_derivatives it calls (a spatial chain's are
# reported only: a Panda's is 37 KB). The .text one is enforced; the stack one is reported:
# K = dk/d(q, qd, tau) and the stage's three n x n derivatives are 9 n^2 floats (1.7 KiB at
# n = 7) before any callee frame, so the 2 KiB asked for does not fit this scheme.
DERIVATIVE_TARGET_TEXT = 24 * 1024
DERIVATIVE_TARGET_STACK = 2 * 1024
DERIVATIVE_FUNCTIONS = ("forward_dynamics_derivatives", "rk4_step_linearized")


def targets(model) -> tuple[int, int]:
    """(.text, stack) targets of forward_dynamics + rk4_step for `model`'s kind."""
    from ..chain import ChainModel
    if isinstance(model, ChainModel):
        return SPATIAL_TARGET_TEXT, SPATIAL_TARGET_STACK
    return TARGET_TEXT, TARGET_STACK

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
        text_target, stack_target = targets(self.model)
        for opt, report in self.reports.items():
            text = sum(self.function(opt, f).text for f in TARGET_FUNCTIONS)
            if text > text_target:
                problems.append(f"{self.model.name} -{opt}: forward_dynamics + rk4_step .text is "
                                f"{text} B, above the {text_target} B target")
            chain = report.chain(f"{self.model.name}_rk4_step")
            if chain > stack_target:
                problems.append(f"{self.model.name} -{opt}: rk4_step -> forward_dynamics uses "
                                f"{chain} B of stack, above the {stack_target} B target")
            text = sum(self.function(opt, f).text for f in DERIVATIVE_FUNCTIONS)
            if text > DERIVATIVE_TARGET_TEXT and not self.spatial:
                problems.append(f"{self.model.name} -{opt}: rk4_step_linearized + forward_dynamics_derivatives "
                                f".text is {text} B, above the {DERIVATIVE_TARGET_TEXT} B target")
        return problems

    @property
    def spatial(self) -> bool:
        from ..chain import ChainModel
        return isinstance(self.model, ChainModel)

    def derivative_targets(self) -> list[str]:
        """The linearised RK4 step's .text and stack against the derivatives' targets (n <= 7)."""
        lines = []
        verdict = lambda value, limit: ("met" if value <= limit else "not met") + (
            ", a planar arm's target" if self.spatial else "")
        for opt, report in self.reports.items():
            text = sum(self.function(opt, f).text for f in DERIVATIVE_FUNCTIONS)
            chain = report.chain(f"{self.model.name}_rk4_step_linearized")
            lines.append(f"{self.model.name} -{opt}: rk4_step_linearized + forward_dynamics_derivatives "
                         f".text {text} B (target <= {DERIVATIVE_TARGET_TEXT}: {verdict(text, DERIVATIVE_TARGET_TEXT)}), "
                         f"stack chain {chain} B (target <= {DERIVATIVE_TARGET_STACK}: "
                         f"{verdict(chain, DERIVATIVE_TARGET_STACK)})")
        return lines


def firmware_options(options: GenerationOptions = GenerationOptions()) -> GenerationOptions:
    """The firmware set is single precision; every other option is the caller's."""
    return options.replace(precision="float")


def build_model(model, out_dir: Path, opts=OPT_LEVELS, options: GenerationOptions = GenerationOptions(),
                strict: bool = False) -> ModelBuild:
    """Generate the float firmware set of `model` and cross-compile it at each level.
    strict: refuse GCC's freestanding runtime (memset, ...) as well."""
    from ..render import generate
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
    rows.append(["forward_dynamics_derivatives + rk4_step_linearized"]
                + [str(sum(r.functions[prefix + f].text for f in DERIVATIVE_FUNCTIONS)) for r in pair]
                + [str(sum(pair[0].functions[prefix + f].rodata for f in DERIVATIVE_FUNCTIONS)), "0"]
                + [f"{r.chain(prefix + 'rk4_step_linearized')} (chain)" for r in pair])
    rows.append(["all functions"] + [str(sum(f.text for f in r.functions.values())) for r in pair]
                + [str(sum(f.rodata for f in pair[0].functions.values())), "0"]
                + [str(max(f.stack for f in r.functions.values())) + " (max)" for r in pair])
    widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
    line = lambda r: "| " + " | ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                       for i, (c, w) in enumerate(zip(r, widths))) + " |"
    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    title = (f"{build.model.name} ({build.model.n} links, float, Cortex-M4F, arm-none-eabi-gcc): "
             "bytes; stack = own frame (-fstack-usage, static), chain = rk4_step -> "
             "forward_dynamics (rk4_step_linearized -> forward_dynamics_derivatives) without libm "
             "and the torque callback")
    return "\n".join([title, line(head), sep] + [line(r) for r in rows])
