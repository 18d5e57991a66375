"""Render the C files of a model through the Jinja templates (written by output.write_files)."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import jinja2

from . import __version__
from .api import STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK
from .c_functions import CFunction, build_functions
from .c_printer import DynamicsCPrinter
from .model import RobotModel
from .options import GenerationOptions
from .output import write_files



@dataclass(frozen=True)
class GeneratedFiles:
    model: RobotModel
    options: GenerationOptions
    functions: list[CFunction]
    files: dict[str, str]          # file name -> text

    def write(self, out_dir: str | Path) -> list[Path]:
        return write_files(self.files, out_dir)


def generation_stamp(model, options: GenerationOptions) -> str:
    """32 bits of SHA-256 over the generator version, the model and every option: the files
    of one generation share it, and <NAME>_GENERATION lets the .c refuse another's header."""
    text = json.dumps({"generator": __version__, "model": model.digest(), "options": options.stamp()},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def stamp_context(model, options: GenerationOptions) -> dict:
    """What templates/banner.j2 and templates/generation_check.j2 print."""
    return dict(version=__version__, digest=model.digest(), generation=generation_stamp(model, options),
                option_text=", ".join(f"{k.replace('_', ' ')} {v}" for k, v in options.stamp().items()))


def environment(options: GenerationOptions) -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(options.template_dir),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["literal"] = DynamicsCPrinter(options.precision).literal
    return env


def default_params(model: RobotModel) -> list[tuple[str, list[float]]]:
    """The <prefix>_params fields in struct order, with the model's values."""
    per_link = ["length", "mass", "com", "inertia", "armature", "viscous_friction",
                "coulomb_friction", "coulomb_smoothing"]
    fields = [(name, [getattr(link, name) for link in model.links]) for name in per_link]
    return fields + [("gravity", list(model.gravity))]


def generate(model: RobotModel, options: GenerationOptions = GenerationOptions(),
             progress=None) -> GeneratedFiles:
    functions = build_functions(model, options, progress)
    precision = options.precision
    env = environment(options)
    prefix = model.name
    files = {
        "header": (f"{prefix}.h", "header.h.j2", "dynamics API (firmware)"),
        "source": (f"{prefix}.c", "source.c.j2", "dynamics implementation (firmware)"),
        "sim": (f"{prefix}_sim.c", "sim.c.j2", "host-only RK4 simulation of the paper's case"),
    }
    context = dict(
        model=model, n=model.n, prefix=prefix, PREFIX=prefix.upper(), **stamp_context(model, options),
        precision=precision, real=precision, functions=functions,
        gravity_text=", ".join(repr(g) for g in model.gravity),
        status=dict(ok=STATUS_OK, not_finite=STATUS_NOT_FINITE, not_pd=STATUS_NOT_POSITIVE_DEFINITE),
        firmware_files=[files["header"][0], files["source"][0]], host_files=[files["sim"][0]],
        runtime_params=options.runtime_params, default_params=default_params(model), trig=options.trig,
    )
    rendered = {
        filename: env.get_template(template).render(context, filename=filename, what=what)
        for filename, template, what in files.values()
    }
    return GeneratedFiles(model, options, functions, rendered)
