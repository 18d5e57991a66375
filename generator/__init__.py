"""Robot dynamics: sympy derivation, embeddable C99 generation.

generator.compile(model) and generator.load(build_dir) are the Python API
(generator/runtime/python_api.py); the command line is generator.cli.
"""

__version__ = "0.2.0"

# The Python API, imported on first use: the command line and `import generator` stay free
# of ctypes and numpy until it is wanted.
_PYTHON_API = ("compile", "load", "CompiledArm", "StatusError", "ManifestError")
__all__ = ["__version__", *_PYTHON_API]


def __getattr__(name):
    if name in _PYTHON_API:
        from .runtime import python_api
        return getattr(python_api, name)
    raise AttributeError(f"module 'generator' has no attribute {name!r}")


def __dir__():
    # (the lazy names are not in the module's namespace until first use)
    return sorted({*globals(), *__all__})
