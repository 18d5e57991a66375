"""Robot dynamics: sympy derivation, embeddable C99 generation.

generator.compile(model) and generator.load(build_dir) are the Python API
(generator/python_api.py); the command line is generator.cli.
"""

__version__ = "0.2.0"


def __getattr__(name):
    # Imported on first use: the command line and `import generator` stay free of ctypes
    # and numpy until the Python API is wanted.
    if name in ("compile", "load", "CompiledArm", "StatusError", "ManifestError"):
        from . import python_api
        return getattr(python_api, name)
    raise AttributeError(f"module 'generator' has no attribute {name!r}")
