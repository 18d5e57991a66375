"""Compile generated C into a shared library for the Python API, tests, compare and bench:
the model's C and its batch shim (generator/emission/batch.py, which embeds the library's description),
compiled with warnings as errors, recorded in a manifest and loaded as a CompiledArm
(generator/runtime/compiled.py). This is the heavy path (sympy, jinja2, a compiler); loading a built
library again is compiled.load_manifest's and needs none of them."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..emission.batch import render_batch
from .build import compile_c
from .compiled import MODEL_KIND, CompiledArm, Signature, _json, manifest_name
from ..emission.options import GenerationOptions
from ..emission.output import write_files
from ..model.planar_loader import as_chain
from ..emission.render import generate, parameter_layout


def describe(generated) -> dict:
    """What the library of `generated` holds, as embedded in it (batch.py) and repeated in
    its manifest: the model, the options, the <prefix>_params fields and every function's
    arguments."""
    model, options = generated.model, generated.options
    layout = parameter_layout(model, options) if options.runtime_params else []
    return _json({"kind": MODEL_KIND,
                  "model": model.to_dict(), "model_sha256": model.digest(), "options": options.stamp(),
                  "params": [[name, list(shape)] for name, shape, _, _ in layout],
                  "functions": [Signature.of(f).to_dict() for f in generated.functions]})


def compile_model(model, build_dir: str | Path,
                  options: GenerationOptions = GenerationOptions(), extra_flags=()) -> CompiledArm:
    """Generate `model` (a ChainModel, or the planar arm's RobotModel: as_chain), compile it
    with warnings as errors into build_dir, and load it."""
    build_dir = Path(build_dir)
    generated = generate(as_chain(model), options)
    paths = generated.write(build_dir)
    return load_library(generated, paths, build_dir, extra_flags)


def load_library(generated, paths, build_dir: str | Path, extra_flags=()) -> CompiledArm:
    """Compile the written files of `generated` and its batch shim into a shared library in
    build_dir, record it in <name>_python.json (for load_manifest) and load it."""
    name, build_dir = generated.model.name, Path(build_dir)
    source = next(p for p in paths if p.name == f"{name}.c")
    description = describe(generated)
    batch = write_files(render_batch(generated, description), source.parent)
    library = compile_c([source, *batch], build_dir / f"lib{name}.so", shared=True,
                        extra_flags=extra_flags)
    manifest = {**description, "library": library.name,
                "library_sha256": hashlib.sha256(library.read_bytes()).hexdigest()}
    write_files({manifest_name(name): json.dumps(manifest, indent=1) + "\n"}, build_dir)
    return CompiledArm(generated.model, library, generated.functions, generated.options, paths)
