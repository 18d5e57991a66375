"""The host-only batch shim <name>_batch.c (templates/batch.c.j2): for every generated
function f, <name>_f_batch(count, ...) loops over `count` states in C, so that the Python
API (generator.python_api) evaluates a whole batch in one foreign call. It is compiled
into the same shared library as <name>.c and is not part of the firmware set."""
from __future__ import annotations

from .render import GeneratedFiles, environment, stamp_context


def batch_file_name(prefix: str) -> str:
    return f"{prefix}_batch.c"


def render_batch(generated: GeneratedFiles) -> dict[str, str]:
    """{file name: text} of the batch shim for the functions of `generated`."""
    model, options = generated.model, generated.options
    prefix = model.name
    filename = batch_file_name(prefix)
    text = environment(options).get_template("batch.c.j2").render(
        model=model, n=model.n, prefix=prefix, PREFIX=prefix.upper(), **stamp_context(model, options),
        functions=generated.functions, runtime_params=options.runtime_params,
        filename=filename, what="batch loops over the dynamics functions (host-only, Python API)")
    return {filename: text}
