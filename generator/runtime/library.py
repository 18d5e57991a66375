"""Compile generated C into a shared library for the Python API, tests, compare and bench:
the model's C, its batch shim (generator/emission/batch.py, which embeds the library's description),
its vector shim (generator/emission/simd.py, W states at a time, which the batches use) and its
threaded shim (generator/emission/parallel.py: the batches over threads=, and the rollouts),
compiled with warnings as errors, recorded in a manifest and loaded as a CompiledArm
(generator/runtime/compiled.py). This is the heavy path (sympy, jinja2, a compiler); loading a built
library again is compiled.load_manifest's and needs none of them."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..emission.batch import render_batch
from ..emission.parallel import LINK_FLAGS, has_parallel_templates, render_parallel
from ..emission.simd import has_simd_templates, lanes_for, render_simd
from .build import compile_c, vector_bytes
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


def default_lanes(precision: str, extra_flags=()) -> int:
    """The vector shim's lanes for a library built with extra_flags: the widest vector those
    flags target (build.vector_bytes) of the precision's reals, e.g. 8 doubles with
    -march=native on an AVX-512F machine, 4 with -mavx2, 2 without such flags. (Vectors wider
    than the target's are split into the target's by the compiler: measured on the planar
    7-link arm at -O2 without such flags, 8 doubles ran forward dynamics at 0.92x the scalar
    loop's speed, 2 at 1.48x, and the library took 10.0 s to compile against 4.2 s.)"""
    return lanes_for(precision, vector_bytes(tuple(extra_flags)))


def compile_model(model, build_dir: str | Path, options: GenerationOptions = GenerationOptions(),
                  extra_flags=(), lanes: int | None = 0) -> CompiledArm:
    """Generate `model` (a ChainModel, or the planar arm's RobotModel: as_chain), compile it
    with warnings as errors into build_dir, and load it. `lanes`: the vector shim's (None: the
    default_lanes of extra_flags; 0: no vector shim, the batches loop over the scalar
    functions, the default here, so that the tests, compare and simulate do not pay the
    shim's compile time; generator.compile's default is None)."""
    build_dir = Path(build_dir)
    generated = generate(as_chain(model), options)
    paths = generated.write(build_dir)
    return load_library(generated, paths, build_dir, extra_flags, lanes)


def load_library(generated, paths, build_dir: str | Path, extra_flags=(), lanes: int | None = 0) -> CompiledArm:
    """Compile the written files of `generated`, its batch shim and (lanes, as compile_model
    takes it) its vector shim into a shared library in build_dir, record it in
    <name>_python.json (for load_manifest) and load it."""
    name, build_dir, options = generated.model.name, Path(build_dir), generated.options
    source = next(p for p in paths if p.name == f"{name}.c")
    description = describe(generated)
    if lanes is None:
        lanes = default_lanes(options.precision, extra_flags) if has_simd_templates(options) else 0
    shims = {**render_batch(generated, description), **(render_simd(generated, lanes) if lanes else {}),
             **(render_parallel(generated, lanes) if has_parallel_templates(options) else {})}
    library = compile_c([source, *write_files(shims, source.parent)], build_dir / f"lib{name}.so",
                        shared=True, extra_flags=(*extra_flags, *LINK_FLAGS))
    # (the lanes are the manifest's, not the description's: the batch shim embeds that, and
    # stays the same whatever the vector shim is; the library says its lanes itself)
    manifest = {**description, "library": library.name, "simd_lanes": lanes,
                "library_sha256": hashlib.sha256(library.read_bytes()).hexdigest()}
    write_files({manifest_name(name): json.dumps(manifest, indent=1) + "\n"}, build_dir)
    return CompiledArm(generated.model, library, generated.functions, generated.options, paths)
