"""Load generated C as a shared library and call it from Python (tests, compare, bench).

CompiledArm has the same methods as the reference engines in generator.engines, so the
generated code and each engine can be compared call for call.
"""
from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np

from .base_parameters import base_parameters, geometry
from .build import compile_c
from .derivation.regressor import standard_values
from .model import RobotModel
from .options import GenerationOptions
from .render import generate, parameter_layout

_CTYPES = {"double": (ctypes.c_double, np.float64), "float": (ctypes.c_float, np.float32)}

TORQUE_FN = {prec: ctypes.CFUNCTYPE(None, c, ctypes.POINTER(c), ctypes.POINTER(c),
                                    ctypes.c_void_p, ctypes.POINTER(c))
             for prec, (c, _) in _CTYPES.items()}


class StatusError(RuntimeError):
    """A status-returning generated function did not return <PREFIX>_OK."""

    def __init__(self, function: str, status: int):
        super().__init__(f"{function} failed with status {status}")
        self.function, self.status = function, status


# The historical name: forward dynamics is the status function most callers meet.
ForwardDynamicsError = StatusError


class CompiledArm:
    """The generated library of `model`, one Python method per generated function (the
    registry's, generator/api.py): inputs are vectors of n, outputs come back as float64
    arrays of the registry's shapes (a tuple when there are several, a float for a scalar
    result). A status-returning function `f` raises StatusError unless it returns OK;
    `f_status` returns its outputs and the status instead. With params="runtime",
    set_parameters() swaps in another robot of the same link count without regenerating."""

    def __init__(self, model: RobotModel, library: str | Path, functions,
                 options: GenerationOptions = GenerationOptions(), sources=()):
        self.model, self.n, self.options = model, model.n, options
        self.sources = tuple(sources)       # the generated files it was compiled from
        self.precision = options.precision
        self._c, self._np = _CTYPES[self.precision]
        self.lib = ctypes.CDLL(str(library))
        p = model.name
        self._params = None
        if options.runtime_params:
            layout = parameter_layout(model, options)
            fields = [(name, self._c * math.prod(shape)) for name, shape, _, _ in layout]
            self._params = type(f"{p}_params", (ctypes.Structure,), {"_fields_": fields})()
            for name, _, values, _ in layout:
                getattr(self._params, name)[:] = values
        for f in functions:
            self._bind(f, getattr(self.lib, f"{p}_{f.name}"))
        self._rk4 = self.lib[f"{p}_rk4_step"]
        self._rk4.restype = ctypes.c_int
        self._rk4.argtypes = ([ctypes.c_void_p] if self._params is not None else []) + [
            self._c, self._c, ctypes.c_void_p, ctypes.c_void_p, TORQUE_FN[self.precision], ctypes.c_void_p]

    def _bind(self, f, c_function):
        c_function.restype = {"int": ctypes.c_int, "real": self._c, "void": None}[f.returns]
        inputs = [a for a in f.args if a.const and not a.is_params]
        outputs = [a for a in f.args if not a.const]
        leading = self._leading() if any(a.is_params for a in f.args) else []

        def call(*values):
            if len(values) != len(inputs):
                raise TypeError(f"{f.name} takes {', '.join(a.name for a in inputs)}")
            ins = [self._in(v) for v in values]
            outs = [np.zeros(a.length, dtype=self._np) for a in outputs]
            result = c_function(*leading, *(x.ctypes.data_as(ctypes.c_void_p) for x in ins),
                                *(o.ctypes.data_as(ctypes.c_void_p) for o in outs))
            arrays = tuple(o.astype(np.float64).reshape(a.shape) for o, a in zip(outs, outputs))
            return arrays, result

        def method(*values):
            arrays, result = call(*values)
            if f.returns == "int" and result != 0:
                raise StatusError(f.name, result)
            if f.returns == "real":
                return float(result)
            return arrays[0] if len(arrays) == 1 else arrays

        def with_status(*values):
            arrays, result = call(*values)
            return (*arrays, result)

        method.__name__, method.__doc__ = f.name, f.summary
        setattr(self, f.name, method)
        if f.returns == "int":
            setattr(self, f"{f.name}_status", with_status)

    def set_parameters(self, model: RobotModel):
        """Runtime- and base-parameter builds: evaluate the dynamics of `model` from now on (in a
        base build, its base parameters: `model` must have the geometry the code was built for)."""
        if self._params is None:
            raise ValueError("parameters are baked into this build; generate with params='runtime'")
        if model.n != self.n:
            raise ValueError(f"this build has {self.n} links, the model has {model.n}")
        if self.options.params == "base":
            if geometry(model) != geometry(self.model):
                raise ValueError("a base-parameter build takes robots of the geometry it was generated for")
            self.set_base_parameters(base_parameters(model).values(standard_values(model)))
        else:
            for name, _, values, _ in parameter_layout(model):
                getattr(self._params, name)[:] = values
        self.model = model

    def set_base_parameters(self, values):
        """Base-parameter builds: the base parameter vector theta_b (e.g. identified)."""
        if self.options.params != "base":
            raise ValueError("only a build generated with params='base' takes base parameters")
        values = np.asarray(values, dtype=float).reshape(-1)
        if values.shape != (len(self._params.base),):
            raise ValueError(f"this build has {len(self._params.base)} base parameters, got {values.size}")
        self._params.base[:] = values

    def _leading(self):
        return [ctypes.byref(self._params)] if self._params is not None else []

    def _in(self, x):
        x = np.ascontiguousarray(x, dtype=self._np)
        if x.shape != (self.n,):
            raise ValueError(f"expected a vector of {self.n}, got shape {x.shape}")
        return x

    def simulate(self, duration, step, torque_fn, q0, qd0):
        """RK4 with <prefix>_rk4_step; same contract as the engines' simulate."""
        n, steps = self.n, int(round(duration / step))
        q, qd = self._in(q0).copy(), self._in(qd0).copy()
        errors = []

        def torque(t, qp, qdp, _ctx, taup):
            try:
                tau = torque_fn(t, np.ctypeslib.as_array(qp, (n,)).astype(float),
                                np.ctypeslib.as_array(qdp, (n,)).astype(float))
                np.ctypeslib.as_array(taup, (n,))[:] = tau
            except Exception as exc:     # an exception cannot cross the C frame
                errors.append(exc)

        callback = TORQUE_FN[self.precision](torque)
        qs, qds = [q.copy()], [qd.copy()]
        for k in range(steps):
            status = self._rk4(*self._leading(), k * step, step, q.ctypes.data_as(ctypes.c_void_p),
                                          qd.ctypes.data_as(ctypes.c_void_p), callback, None)
            if errors:
                raise errors[0]
            if status != 0:
                raise StatusError("rk4_step", status)
            qs.append(q.copy())
            qds.append(qd.copy())
        t = np.arange(steps + 1) * step
        return t, np.array(qs, dtype=float), np.array(qds, dtype=float)


def compile_model(model: RobotModel, build_dir: str | Path,
                  options: GenerationOptions = GenerationOptions(), extra_flags=()) -> CompiledArm:
    """Generate, compile with warnings as errors into build_dir, and load."""
    build_dir = Path(build_dir)
    generated = generate(model, options)
    paths = generated.write(build_dir)
    return load_library(generated, paths, build_dir, extra_flags)


def load_library(generated, paths, build_dir: str | Path, extra_flags=()) -> CompiledArm:
    """Compile the written files of `generated` into a shared library in build_dir and load it."""
    name = generated.model.name
    source = next(p for p in paths if p.name == f"{name}.c")
    library = compile_c([source], Path(build_dir) / f"lib{name}.so", shared=True, extra_flags=extra_flags)
    return CompiledArm(generated.model, library, generated.functions, generated.options, paths)
