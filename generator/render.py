"""Render the C files of a model through the Jinja templates and write them atomically."""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import jinja2

from . import __version__
from .api import REGRESSOR_MAX_DOF, STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK
from .base_parameters import base_parameters, standard_csv
from .c_functions import CFunction, build_functions
from .standard_parameters import standard_values
from .c_printer import DynamicsCPrinter
from .model import RobotModel
from .derivation.parameters import runtime_layout as planar_layout
from .derivation.spatial.frames import runtime_layout as spatial_layout
from .options import GenerationOptions
from .paper_case import default_case

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"


@dataclass(frozen=True)
class GeneratedFiles:
    model: RobotModel
    options: GenerationOptions
    functions: list[CFunction]
    files: dict[str, str]          # file name -> text

    def write(self, out_dir: str | Path) -> list[Path]:
        return write_files(self.files, out_dir)


def write_files(files: dict[str, str], out_dir: str | Path) -> list[Path]:
    """Write every file or none: each goes to a temp file first, then all are renamed."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"cannot create output directory {str(out_dir)!r}: {exc.strerror}") from None
    staged = []
    try:
        for name, text in files.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out_dir)
            staged.append((tmp, out_dir / name))
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text)
    except OSError as exc:
        for tmp, _ in staged:
            Path(tmp).unlink(missing_ok=True)
        raise OSError(f"cannot write to output directory {str(out_dir)!r}: {exc.strerror}") from None
    for tmp, final in staged:
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    return [final for _, final in staged]


def environment(precision: str) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATE_DIR),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["literal"] = DynamicsCPrinter(precision).literal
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
    if isinstance(model, RobotModel):
        return planar_layout(model)
    return spatial_layout(model)


def default_params(model, options: GenerationOptions = GenerationOptions()) -> list[tuple[str, float]]:
    """(lvalue after p->, value) for <prefix>_default_params, in struct order."""
    out = []
    for name, shape, values, _ in parameter_layout(model, options):
        for k, v in enumerate(values):
            index = f"[{k}]" if len(shape) == 1 else f"[{k // shape[1]}][{k % shape[1]}]"
            out.append((name + index, v))
    return out


def q_unit(model) -> str:
    """How the harness labels q: rad, unless the chain has prismatic joints."""
    if isinstance(model, RobotModel) or all(j.type == "revolute" for j in model.joints):
        return "rad"
    return "(rad for revolute, m for prismatic joints)"


def params_struct(model, prefix: str, options: GenerationOptions = GenerationOptions()) -> list[tuple[str, str]]:
    """(declaration, comment) of each <prefix>_params field, declarations padded to one width."""
    decls = [(f"{prefix}_real {name}" + "".join(f"[{d}]" for d in shape) + ";", comment)
             for name, shape, _, comment in parameter_layout(model, options)]
    width = max(len(d) for d, _ in decls)
    return [(d.ljust(width), c) for d, c in decls]


def generate(model: RobotModel, options: GenerationOptions = GenerationOptions(),
             progress=None) -> GeneratedFiles:
    functions = build_functions(model, options, progress)
    precision = options.precision
    env = environment(precision)
    prefix = model.name
    files = {
        "header": (f"{prefix}.h", "header.h.j2", "dynamics API (firmware)"),
        "source": (f"{prefix}.c", "source.c.j2", "dynamics implementation (firmware)"),
        "sim": (f"{prefix}_sim.c", "sim.c.j2", "host-only RK4 simulation of the paper's case"),
    }
    basis = base_parameters(model) if model.n <= REGRESSOR_MAX_DOF else None
    context = dict(
        model=model, n=model.n, prefix=prefix, PREFIX=prefix.upper(), version=__version__,
        digest=model.digest(), precision=precision, real=precision, functions=functions,
        gravity_text=", ".join(repr(g) for g in model.gravity),
        status=dict(ok=STATUS_OK, not_finite=STATUS_NOT_FINITE, not_pd=STATUS_NOT_POSITIVE_DEFINITE),
        firmware_files=[files["header"][0], files["source"][0]], host_files=[files["sim"][0]],
        runtime_params=options.runtime_params, default_params=default_params(model, options), trig=options.trig,
        params_struct=params_struct(model, prefix, options), paper=default_case(model),
        kind="planar" if isinstance(model, RobotModel) else "spatial", q_unit=q_unit(model),
        params_mode=options.params, options=options, basis=basis, standard=basis.standard if basis else (),
        base_expressions=[basis.expression(j) for j in range(basis.b)] if basis else [],
    )
    rendered = {
        filename: env.get_template(template).render(context, filename=filename, what=what)
        for filename, template, what in files.values()
    }
    if basis is not None:     # the parameter tables, for people and for tools
        stamp = (f"Generated by planar-dynamics-codegen {__version__} from model \"{model.name}\" "
                 f"(model sha256 {model.digest()}). Do not edit: regenerate instead.")
        rendered[f"{prefix}_parameters.md"] = f"<!-- {stamp} -->\n" + basis.markdown(model)
        rendered[f"{prefix}_parameters.csv"] = f"# {stamp}\n" + standard_csv(model)
        rendered[f"{prefix}_base_parameters.csv"] = f"# {stamp}\n" + basis.csv(model)
    return GeneratedFiles(model, options, functions, rendered)
