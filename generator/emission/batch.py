"""The host-only batch shim <name>_batch.c (templates/batch.c.j2): for every generated
function f, <name>_f_batch(count, ...) loops over `count` states in C, so that the Python
API (generator.runtime.python_api) evaluates a whole batch in one foreign call. It is compiled
into the same shared library as <name>.c and is not part of the firmware set. It also
carries the library's description (library.describe) as the data symbol
<name>_python_description, which the Python API checks a manifest against."""
from __future__ import annotations

import json

from .c_abi import description_symbol
from .render import GeneratedFiles, environment, stamp_context

_BYTES_PER_ROW = 16


def batch_file_name(prefix: str) -> str:
    return f"{prefix}_batch.c"


def render_batch(generated: GeneratedFiles, description: dict) -> dict[str, str]:
    """{file name: text} of the batch shim for the functions of `generated`, embedding
    `description` (library.describe)."""
    model, options = generated.model, generated.options
    prefix = model.name
    filename = batch_file_name(prefix)
    text = environment(options).get_template("batch.c.j2").render(
        model=model, n=model.nv, prefix=prefix, PREFIX=prefix.upper(), **stamp_context(model, options),
        functions=generated.functions, runtime_params=options.runtime_params,
        filename=filename, what="batch loops over the dynamics functions (host-only, Python API)")
    return {filename: text + _description_c(prefix, description)}


def _description_c(prefix: str, description: dict) -> str:
    """The C definition of <prefix>_python_description and its _size. Written here, not by a
    template: the templates' digest is part of every file's generation stamp, and this data
    is no part of the firmware set."""
    symbol = description_symbol(prefix)
    # as bytes, not a string literal: C99 compilers need not take strings over 4095 characters
    data = json.dumps(description, sort_keys=True, separators=(",", ":")).encode("ascii")
    rows = "".join(f"    {', '.join(map(str, data[k:k + _BYTES_PER_ROW]))},\n"
                   for k in range(0, len(data), _BYTES_PER_ROW))
    return (f"\n/* The library's description for the Python API (JSON: the model, the options, the\n"
            f" * parameter layout and every function's arguments), which it checks a manifest\n"
            f" * against before calling anything (generator/runtime/compiled.py). */\n"
            f"extern const unsigned char {symbol}[];\n"
            f"extern const unsigned long {symbol}_size;\n"
            f"const unsigned char {symbol}[] = {{\n{rows}}};\n"
            f"const unsigned long {symbol}_size = sizeof {symbol};\n")
