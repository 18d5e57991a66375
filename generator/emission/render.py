"""Render the C files of a model through the Jinja templates (written by output.write_files)."""
from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path

import jinja2

from .. import __version__, progress
from .api import (QUATERNION_TOLERANCE, contact_rows, REGRESSOR_MAX_DOF, STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE,
                  STATUS_NOT_UNIT_QUATERNION, STATUS_OK, has_quaternions, has_tip)
from ..derivation.base_parameters import base_parameters, standard_csv
from .c_functions import CFunction, build_functions
from ..model.standard_parameters import standard_values
from .c_printer import CText, DynamicsCPrinter, c_string_literal
from ..model.chain import ChainModel
from ..model.faces import PLANAR, SPATIAL
from ..model.joint_types import JOINT_TYPES, joint_types_of, neutral_configuration
from ..derivation.parameters import runtime_layout as planar_layout
from ..derivation.planar_view import planar_arm
from ..derivation.spatial.frames import runtime_layout as spatial_layout
from .options import GenerationOptions
from .output import write_files
from ..verification.paper_case import default_case
from ..model.planar_loader import as_chain
from .statements import NODE_TESTS


# The runtime struct's fields, and the planar arm the header describes, by the model's face.
RUNTIME_LAYOUTS = {PLANAR: lambda model: planar_layout(planar_arm(model)), SPATIAL: spatial_layout}
ARMS = {PLANAR: planar_arm, SPATIAL: lambda model: None}

@dataclass(frozen=True)
class GeneratedFiles:
    model: ChainModel
    options: GenerationOptions
    functions: list[CFunction]
    files: dict[str, str]          # file name -> text

    def write(self, out_dir: str | Path) -> list[Path]:
        return write_files(self.files, out_dir)


def generation_stamp(model, options: GenerationOptions) -> str:
    """32 bits of SHA-256 over the generator version, the model and every option: the files
    of one generation share it, and <NAME>_GENERATION lets the .c refuse another's header."""
    text = json.dumps({"generator": __version__, "model": model.digest(), "options": options.code_stamp()},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def stamp_context(model, options: GenerationOptions) -> dict:
    """What templates/banner.j2 and templates/generation_check.j2 print."""
    return dict(version=__version__, digest=model.digest(), generation=generation_stamp(model, options),
                option_text=", ".join(f"{k.replace('_', ' ')} {v}" for k, v in options.code_stamp().items()))


# What could end or open a C comment (*/, /*) or form a trigraph (??/ is a line splice under
# -std=c99): a space goes between the two characters. None of them occurs in C code outside
# comments and strings, so the generated code itself never changes.
_COMMENT_BREAKERS = re.compile(r"\*(?=/)|/(?=\*)|\?(?=\?)")


def comment_safe(value) -> str:
    """Every {{ }} of every template passes here (the Environment's finalize): a model's text
    (URDF link and joint names, DH names, file paths) must never become C. The result is
    printable ASCII on one line: a control, bidi or other non-ASCII character becomes <U+XXXX>
    (a U+202E would fail -Werror=bidi-chars, a newline would leave the comment's layout), and
    comment delimiters and trigraphs are split."""
    if isinstance(value, CText):
        return value
    text = str(value)
    if not (text.isascii() and text.isprintable()):
        text = "".join(c if " " <= c <= "~" else f"<U+{ord(c):04X}>" for c in text)
    return _COMMENT_BREAKERS.sub(lambda m: m.group() + " ", text)


class TemplateError(ValueError):
    """A template (--templates) that does not parse, uses an undefined name or includes what is
    not a template of its directory: one line naming the template and its line."""


def _template_error(exc: jinja2.TemplateError, template_dir: Path) -> TemplateError:
    if isinstance(exc, jinja2.TemplateNotFound):
        return TemplateError(f"template {exc.name!r} is not a file of {template_dir} (a template "
                             "may include only the templates beside it)")
    if isinstance(exc, jinja2.TemplateSyntaxError):
        where = f"{exc.filename or exc.name} line {exc.lineno}"
    else:     # Jinja puts the template's own frames (its file, its line) into a render error's traceback
        frames = [tb for tb in _traceback(exc.__traceback__) if tb.tb_frame.f_code.co_filename.endswith(".j2")]
        where = f"{frames[-1].tb_frame.f_code.co_filename} line {frames[-1].tb_lineno}" if frames else str(template_dir)
    return TemplateError(f"template {where}: {' '.join(str(exc.message).split())}")


def _traceback(tb):
    while tb is not None:
        yield tb
        tb = tb.tb_next


class _Template(jinja2.Template):
    def render(self, *args, **kwargs):
        try:
            return super().render(*args, **kwargs)
        except jinja2.TemplateError as exc:
            raise _template_error(exc, self.environment.loader.searchpath[0]) from None


class _Environment(jinja2.Environment):
    template_class = _Template

    def get_template(self, *args, **kwargs):
        try:
            return super().get_template(*args, **kwargs)
        except jinja2.TemplateError as exc:
            raise _template_error(exc, self.loader.searchpath[0]) from None


def environment(options: GenerationOptions) -> jinja2.Environment:
    env = _Environment(
        loader=jinja2.FileSystemLoader(options.template_dir),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
        finalize=comment_safe,
    )
    # what macros and {% call %}/{% set %} blocks return: their {{ }} pieces passed comment_safe
    env.concat = lambda parts: CText("".join(parts))
    printer = DynamicsCPrinter(options.precision)
    env.filters["literal"] = printer.literal
    env.filters["c"] = printer.print_expression          # {{ expr | c }}
    env.filters["statement"] = printer.statement         # {{ node | statement(prefix) }}
    # `s is sin_cos`, `s is kernel_call`, ...: what a template does depends on the node's type
    env.tests.update({name: (lambda s, cls=cls: isinstance(s, cls)) for name, cls in NODE_TESTS.items()})
    return env


def parameter_layout(model, options: GenerationOptions = GenerationOptions()):
    """The <prefix>_params fields: (name, shape, flat default values, comment). With --params
    base the one field is the base parameter vector: options.base_values, or the model's."""
    if options.params == "base":
        basis = base_parameters(model)
        values = list(options.base_values) if options.base_values else list(basis.values(standard_values(model)))
        if len(values) != basis.b:
            raise ValueError(f"the model has {basis.b} base parameters, {len(values)} values were given")
        return [("base", (basis.b,), values, "the base parameters theta_b, in the order of the table above")]
    return RUNTIME_LAYOUTS[model.face](model)


def default_params(model, options: GenerationOptions = GenerationOptions()) -> list[tuple[str, float]]:
    """(lvalue after p->, value) for <prefix>_default_params, in struct order."""
    out = []
    for name, shape, values, _ in parameter_layout(model, options):
        for k, v in enumerate(values):
            index = f"[{k}]" if len(shape) == 1 else f"[{k // shape[1]}][{k % shape[1]}]"
            out.append((name + index, v))
    return out


def params_checks(model, options: GenerationOptions = GenerationOptions()) -> list[tuple[tuple, list[str]]]:
    """The <prefix>_params fields grouped by shape: one finiteness loop per shape."""
    groups: dict[tuple, list[str]] = {}
    for name, shape, _, _ in parameter_layout(model, options):
        groups.setdefault(tuple(shape), []).append(name)
    return list(groups.items())


def q_unit(model) -> str:
    """How the harness labels q: its joints' unit, or each type's when they differ."""
    kinds = list(dict.fromkeys(joint_types_of(model)))
    if len(kinds) == 1:
        return kinds[0].position_unit
    return f"({', '.join(f'{k.position_unit} for {k.name}' for k in JOINT_TYPES.values() if k in kinds)} joints)"


def params_struct(model, prefix: str, options: GenerationOptions = GenerationOptions()) -> list[tuple[str, str]]:
    """(declaration, comment) of each <prefix>_params field, declarations padded to one width."""
    decls = [(f"{prefix}_real {name}" + "".join(f"[{d}]" for d in shape) + ";", comment)
             for name, shape, _, comment in parameter_layout(model, options)]
    width = max(len(d) for d, _ in decls)
    return [(d.ljust(width), c) for d, c in decls]


# A brace initializer longer than this goes on continuation lines, one item more per line
# while it fits (a 50-joint robot's names would be one line of 1500 characters).
INITIALIZER_WIDTH = 100


def initializer(items) -> CText:
    """A C brace initializer of `items` (C text), for a #define: `{ a, b }`, or continued over
    lines with backslashes when long."""
    text = "{ " + ", ".join(items) + " }"
    if len(text) <= INITIALIZER_WIDTH:
        return CText(text)
    lines, line = [], "{"
    for k, item in enumerate(items):
        piece = f" {item}" + ("," if k < len(items) - 1 else "")
        if len(line) + len(piece) > INITIALIZER_WIDTH and line.strip() not in ("", "{"):
            lines.append(line)
            line = "   "
        line += piece
    lines.append(line + " }")
    return CText(" \\\n".join(lines))


def topology_context(model) -> dict:
    """What the header says of the model's joints and their tree: the name and parent
    initializers, whether it ends in one tip, its leaf bodies, where each joint is attached;
    the frames of the whole-body frame functions (name, the body they are on) and their names'
    initializer."""
    parents = model.parents
    body = lambda i: "the base's frame" if i < 0 else f"the frame of body {i + 1} ({model.bodies[i]})"
    return dict(joint_names_initializer=initializer([c_string_literal(j.name) for j in model.joints]),
                parents_initializer=initializer([str(p) for p in parents]), tip=has_tip(model),
                leaves=[model.bodies[i] for i in range(model.n) if i not in parents],
                attached=[body(p) for p in parents],
                frames=[(f.name, "the base" if f.body < 0 else model.bodies[f.body])
                        for f in getattr(model, "generated_frames", ())],
                frame_names_initializer=initializer([c_string_literal(f.name)
                                                     for f in getattr(model, "generated_frames", ())]),
                contacts=model.contacts, contact_rows=contact_rows(model),
                contact_names_initializer=initializer([c_string_literal(c.name) for c in model.contacts]),
                contact_dimensions_initializer=initializer([str(c.dimension) for c in model.contacts]))


# How templates/source.c.j2's integrate moves each joint's slice of q: by the sizes of its
# configuration and velocity (Pinocchio's Lie groups), (nq, nv) -> group.
LIE_GROUPS = {(1, 1): "vector", (4, 3): "so3", (7, 6): "se3"}


def configuration_context(model) -> dict:
    """What the templates need of q's layout: n is nv (the degrees of freedom: qd, qdd, tau and
    every joint-space array), nq the length of q, joints the number of joints; for a model with
    quaternions, where they are (q[a..a+3], w last) and each joint's group, q offset and v
    offset for integrate (none without: that model's files are as before)."""
    context = dict(n=model.nv, nq=model.nq, joints=model.n, quaternions=[], lie_groups=[])
    if has_quaternions(model):
        kinds = joint_types_of(model)
        groups = [LIE_GROUPS[(k.nq, k.nv)] for k in kinds]
        context.update(
            quaternions=[a + k.nq - 4 for a, k, g in zip(model.idx_q, kinds, groups) if g != "vector"],
            lie_groups=list(zip(groups, model.idx_q, model.idx_v)),
            quaternion_tolerance=QUATERNION_TOLERANCE,
            neutral_q=[float(x) for x in neutral_configuration(model)])
    return context


def generate(model, options: GenerationOptions = GenerationOptions()) -> GeneratedFiles:
    """The files of `model` (a ChainModel, or the planar arm's RobotModel: as_chain)."""
    model = as_chain(model)
    functions = build_functions(model, options)
    precision = options.precision
    env = environment(options)
    prefix = model.name
    files = {
        "header": (f"{prefix}.h", "header.h.j2", "dynamics API (firmware)"),
        "source": (f"{prefix}.c", "source.c.j2", "dynamics implementation (firmware)"),
        "sim": (f"{prefix}_sim.c", "sim.c.j2", "host-only RK4 simulation of the paper's case"),
    }
    basis = base_parameters(model) if model.n <= REGRESSOR_MAX_DOF else None
    context = dict(
        model=model, **configuration_context(model), prefix=prefix, PREFIX=prefix.upper(),
        **stamp_context(model, options), precision=precision, real=precision, functions=functions,
        gravity_text=", ".join(repr(g) for g in model.gravity),
        status=dict(ok=STATUS_OK, not_finite=STATUS_NOT_FINITE, not_pd=STATUS_NOT_POSITIVE_DEFINITE,
                    not_unit_quaternion=STATUS_NOT_UNIT_QUATERNION),
        firmware_files=[files["header"][0], files["source"][0]], host_files=[files["sim"][0]],
        runtime_params=options.runtime_params, default_params=default_params(model, options), trig=options.trig,
        params_struct=params_struct(model, prefix, options), params_checks=params_checks(model, options),
        paper=default_case(model), kind=model.kind, arm=ARMS[model.face](model), **topology_context(model),
        q_unit=q_unit(model), params_mode=options.params, options=options, basis=basis,
        standard=basis.standard if basis else (),
        base_expressions=[basis.expression(j) for j in range(basis.b)] if basis else [],
    )
    progress.phase(f"rendering the files of {prefix}")
    rendered = {
        filename: env.get_template(template).render(context, filename=filename, what=what)
        for filename, template, what in files.values()
    }
    if basis is not None:     # the parameter tables, for people and for tools
        stamp = (f"Generated by robot-dynamics-codegen {__version__} from model \"{model.name}\" "
                 f"(model sha256 {model.digest()}), generation 0x{generation_stamp(model, options)}. "
                 "Do not edit: regenerate instead.")
        rendered[f"{prefix}_parameters.md"] = f"<!-- {stamp} -->\n" + basis.markdown(model)
        rendered[f"{prefix}_parameters.csv"] = f"# {stamp}\n" + standard_csv(model)
        rendered[f"{prefix}_base_parameters.csv"] = f"# {stamp}\n" + basis.csv(model)
    return GeneratedFiles(model, options, functions, rendered)
