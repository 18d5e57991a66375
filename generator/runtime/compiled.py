"""Load generated C as a shared library and call it from Python (the Python API, tests,
compare, bench).

CompiledArm has the same methods as the reference engines in generator.verification.engines, so the
generated code and each engine can be compared call for call; every method also takes
batches of states, evaluated in one C call: by the host-only vector shim <name>_simd.c
(generator/emission/simd.py, W states at a time, the same results bit for bit) where the
library has one (its data symbol <prefix>_simd_lanes), else by the batch shim <name>_batch.c
(generator/emission/batch.py, a loop over the scalar functions); with threads=N by the threaded
shim <name>_parallel.c (generator/emission/parallel.py), which also gives rollout().
generator.runtime.python_api is the documented front door to this module.

The library describes itself: the batch shim embeds, as the data symbol
<prefix>_python_description, the JSON of the model, the options, the parameter layout and
every function's arguments (library.describe()). CompiledArm refuses a library whose description is
not the model, options and signatures it is given, so an edited manifest cannot make it call
a function with the wrong arguments. Loading a built library imports neither sympy nor
jinja2: deriving, rendering and compiling are generator/runtime/library.py's (compile_model,
load_library), which builds on this module.
"""
from __future__ import annotations

import ctypes
import dataclasses
import hashlib
import json
import math
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..emission.api import Body, Build, Returns, functions_for, input_length
from ..emission.c_abi import (STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_NOT_UNIT_QUATERNION, STATUS_OK,
                              Argument, description_symbol)
from ..model.chain import ChainModel
from ..emission.options import GenerationOptions
from ..model.planar_loader import as_chain
from ..model.source_file import read_bytes, read_text

_CTYPES = {"double": (ctypes.c_double, np.float64), "float": (ctypes.c_float, np.float32)}

TORQUE_FN = {prec: ctypes.CFUNCTYPE(None, c, ctypes.POINTER(c), ctypes.POINTER(c),
                                    ctypes.c_void_p, ctypes.POINTER(c))
             for prec, (c, _) in _CTYPES.items()}

STATUS_NAMES = {STATUS_OK: "OK", STATUS_NOT_FINITE: "NOT_FINITE",
                STATUS_NOT_POSITIVE_DEFINITE: "NOT_POSITIVE_DEFINITE", STATUS_NOT_UNIT_QUATERNION: "NOT_UNIT_QUATERNION"}

# The batch shim counts states in a C int.
MAX_BATCH = 2**31 - 1


class ManifestError(ValueError):
    """A build directory or library that cannot be loaded; the message says why."""


class StatusError(RuntimeError):
    """A status-returning generated function did not return <PREFIX>_OK.

    `status` is the code (an int), or for a batch the per-state codes (an int array of the
    batch's shape); `failed` is then the mask of failed states (status != OK) and
    `outputs` the batch's outputs, NaN where a state failed."""

    def __init__(self, function: str, status, outputs=None):
        self.function, self.status, self.outputs = function, status, outputs
        if np.ndim(status) == 0:
            self.failed = status != STATUS_OK
            message = f"{function} failed with status {status} ({STATUS_NAMES.get(int(status), '?')})"
        else:
            self.failed = np.asarray(status) != STATUS_OK
            first = np.unravel_index(int(np.argmax(self.failed)), np.shape(status))
            code = int(np.asarray(status)[first])
            message = (f"{function} failed at {int(self.failed.sum())} of {self.failed.size} states "
                       f"(first at index {first if len(first) > 1 else first[0]}: status {code}, "
                       f"{STATUS_NAMES.get(code, '?')})")
        super().__init__(message)


def _real_array(x, what: str) -> np.ndarray:
    """x as an array of real numbers; anything numpy would convert by other rules (None to
    NaN in an object array, True to 1, "1.5" to 1.5, a complex number to its real part)
    is refused."""
    array = np.asarray(x)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{what} must hold real numbers (an integer or floating array), got "
                        f"an array of dtype {array.dtype}")
    return array


# The historical name: forward dynamics is the status function most callers meet.
ForwardDynamicsError = StatusError


@dataclass(frozen=True)
class Signature:
    """What the wrapper needs of a generated function: a CFunction, or one read back from
    the manifest that library.compile_model writes next to the library."""
    name: str
    returns: Returns
    args: tuple[Argument, ...]
    summary: str

    @classmethod
    def of(cls, f) -> "Signature":
        return cls(f.name, Returns(f.returns), tuple(f.args), f.summary)

    def to_dict(self) -> dict:
        return {"name": self.name, "returns": self.returns.value, "summary": self.summary,
                "args": [{"name": a.name, "length": a.length, "const": a.const,
                          "is_params": a.is_params, "shape": list(a.shape)} for a in self.args]}

    @classmethod
    def from_dict(cls, d: dict) -> "Signature":
        args = tuple(Argument(a["name"], a["length"], a["const"], a["is_params"], tuple(a["shape"]))
                     for a in d["args"])
        return cls(d["name"], Returns(d["returns"]), args, d["summary"])


def _docstring(f: Signature, n: int) -> str:
    inputs = [a.name for a in f.args if a.const and not a.is_params]
    outputs = [(a.name, a.shape) for a in f.args if not a.const]
    if f.returns is Returns.REAL:
        outputs = [("value", ())]
    shown = ", ".join(f"{name} {shape}" for name, shape in outputs)
    lengths = sorted({a.length for a in f.args if a.const and not a.is_params})
    if len(lengths) > 1:        # q of nq, the others of nv
        n = " or ".join(f"{a.length} ({a.name})" for a in f.args if a.const and not a.is_params)
    text = (f"{f.name}({', '.join(inputs)}) -> {shown}\n\n{f.summary}\n\n"
            f"Each input is a vector of {n}, or a batch (..., {n}) of them (leading shapes "
            f"broadcast); a batch gives outputs of shape (...) + the shapes above, evaluated in "
            f"one C call, split over `threads` POSIX threads with threads=N (the same results bit "
            f"for bit).")
    if f.returns is Returns.STATUS:
        text += (f" Raises StatusError unless every state returns OK; {f.name}_status(...) "
                 f"returns the outputs and the status (per state for a batch) instead.")
    return text


def _json(value):
    """value as JSON reads it back (tuples become lists), for comparing descriptions."""
    return json.loads(json.dumps(value))


def _embedded_description(lib, prefix: str, library: Path) -> dict:
    symbol = description_symbol(prefix)
    try:
        size = ctypes.c_ulong.in_dll(lib, f"{symbol}_size").value
        return json.loads(bytes((ctypes.c_char * size).in_dll(lib, symbol)).decode("ascii"))
    except ValueError:      # (a missing symbol, or not the JSON describe() wrote)
        raise ManifestError(f"{str(library)!r} does not describe itself as model {prefix!r} (no "
                            f"valid {symbol}: another model's library, or built by an older "
                            "version of the generator); compile the model again") from None


class CompiledArm:
    """The generated library of `model`, one Python method per generated function (the
    registry's, generator/emission/api.py): inputs are vectors of n, outputs come back as float64
    arrays of the registry's shapes (a tuple when there are several, a float for a scalar
    result). Inputs of shape (..., n) are a batch: the outputs get the batch's leading
    shape, and the whole batch is one call of <prefix>_<f>_simd, W states at a time
    (simd_lanes = W; use_simd = False calls the scalar loop <prefix>_<f>_batch instead, and
    a library built without the vector shim has simd_lanes 0; threads=N splits the batch over N
    POSIX threads, <prefix>_<f>_parallel, the same results bit for bit; rollout() runs many RK4
    rollouts at once, has_threads says whether the library has that threaded shim). Inputs must hold real
    numbers (integer or floating dtypes; object, bool, complex and string arrays are a
    TypeError, not silently converted); NaN and inf are the C's to refuse (NOT_FINITE).

    A status-returning function `f` (forward_dynamics, forward_dynamics_derivatives, ...)
    raises StatusError unless it returns OK; `f_status` takes the same inputs and returns
    (*outputs, status) instead: status an int, or for a batch the per-state status array,
    with NaN outputs where a state failed. The registry's template-written functions are bound
    from their entries: rk4_step (simulate's step), default_params (a struct build's defaults)
    and rk4_step_linearized, a method with its _status variant (one state, no batch).

    joint_names and parents say which joint each index is and the tree it forms (the model's,
    read back from the manifest and checked against the library's own description).

    Parameters: with params="runtime", set_parameters(model) swaps in another robot of the
    same link count without regenerating. With params="base" the functions read the base
    parameter vector theta_b (generator/derivation/base_parameters.py: the identifiable combinations,
    e.g. from `robot-codegen identify`): set_base_parameters(theta_b) sets it,
    set_parameters(model) sets a robot of the generated geometry's own."""

    def __init__(self, model: ChainModel, library: str | Path, functions,
                 options: GenerationOptions = GenerationOptions(), sources=()):
        # n: the degrees of freedom (qd, qdd, tau: nv); q has nq entries
        self.model, self.n, self.nq, self.options = model, model.nv, model.nq, options
        self.sources = tuple(sources)       # the generated files it was compiled from
        self.precision = options.precision
        self.library = Path(library)
        self._c, self._np = _CTYPES[self.precision]
        self.lib = ctypes.CDLL(str(library))
        p = model.name
        self._params = None
        self.signatures = tuple(Signature.of(f) for f in functions)
        # Every argument list below follows the signatures and the layout: check them against
        # the library's own description before binding anything (a wrong one is a crash).
        described = _embedded_description(self.lib, p, self.library)
        given = _json({"model_sha256": model.digest(), "options": options.stamp(),
                       "functions": [f.to_dict() for f in self.signatures]})
        differ = [what for key, what in (("model_sha256", "model"), ("options", "options"),
                                         ("functions", "function signatures"))
                  if given[key] != described.get(key)]
        if differ:
            raise ManifestError(f"{str(self.library)!r} was not built for the {' and '.join(differ)} "
                                "it is loaded with (an edited or mismatched manifest); compile the model again")
        self._fields = [(name, tuple(shape)) for name, shape in described["params"]]
        if options.runtime_params:
            fields = [(name, self._c * math.prod(shape)) for name, shape in self._fields]
            self._params = type(f"{p}_params", (ctypes.Structure,), {"_fields_": fields})()
        # the C entry points each method calls, by function name (per state, batch and vector batch)
        try:
            self.simd_lanes = ctypes.c_int.in_dll(self.lib, f"{p}_simd_lanes").value
        except ValueError:      # built without the vector shim
            self.simd_lanes = 0
        self._use_simd = self.simd_lanes > 0
        # the threaded shim (threads=, rollout): absent from a build with older --templates
        self.has_threads = hasattr(self.lib, f"{p}_rollout_batch")
        self._single, self._batch, self._simd, self._parallel = {}, {}, {}, {}
        for f in self.signatures:
            self._bind(f, getattr(self.lib, f"{p}_{f.name}"), getattr(self.lib, f"{p}_{f.name}_batch"),
                       getattr(self.lib, f"{p}_{f.name}_simd") if self.simd_lanes else None,
                       getattr(self.lib, f"{p}_{f.name}_parallel") if self.has_threads else None)
        if self.has_threads:
            self._rollout = self.lib[f"{p}_rollout_batch"]
            self._rollout.restype = ctypes.c_int
        build = Build(options.params)
        for entry in functions_for(self.model, build, Body.TEMPLATE):
            self._bind_template(entry, build, self.lib[f"{p}_{entry.name}"])
        if options.runtime_params:
            # the C's own defaults: the model's values, or the base parameters it was given
            self._single["default_params"](ctypes.byref(self._params))

    @property
    def use_simd(self) -> bool:
        """Whether batches go through the vector shim (the default where the library has one);
        False: the scalar loop, the same results bit for bit (tests/generated/test_simd.py)."""
        return self._use_simd

    @use_simd.setter
    def use_simd(self, value: bool):
        if value and not self.simd_lanes:
            raise ValueError(f"{str(self.library)!r} was built without the vector shim (lanes=0)")
        self._use_simd = bool(value)

    @property
    def functions(self) -> tuple[str, ...]:
        """The generated functions' names, each a method of this object."""
        return tuple(f.name for f in self.signatures)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints in the order of q, qd, qdd, tau and every per-joint array (the header's
        <NAME>_JOINT_NAMES), as the model the library describes names them."""
        return tuple(j.name for j in self.model.joints)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """The frames of frame_placements, frame_jacobians and frame_accelerations_drift, in the
        order of their outputs' first axis (the header's <NAME>_FRAME_NAMES); () where the
        model has none (a serial chain without --frames)."""
        return tuple(self.model.selected_frames)

    @property
    def parents(self) -> tuple[int, ...]:
        """parents[i] = lambda(i), the joint whose body joint i's body hangs on, -1 for the base
        (the header's <NAME>_PARENTS): range(-1, n - 1) for a serial chain."""
        return tuple(self.model.parents)

    def _restype(self, returns: Returns):
        return {Returns.STATUS: ctypes.c_int, Returns.REAL: self._c, Returns.VOID: None}[returns]

    def _threads(self, threads) -> int:
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
            raise ValueError(f"threads must be a whole number >= 1, got {threads!r}")
        if threads > 1 and not self.has_threads:
            raise ValueError(f"{str(self.library)!r} was built without the threaded shim (older --templates)")
        return int(threads)

    def _batch_threads(self, threads) -> int:
        threads = self._threads(threads)
        if threads > 1 and self.simd_lanes and not self.use_simd:
            raise ValueError("threaded batches run the library's vector shim: use_simd = False is for "
                             "threads=1 (compile with lanes=0 for threaded scalar loops)")
        return threads

    def _bind(self, f: Signature, c_function, c_batch, c_simd, c_parallel):
        c_function.restype = self._restype(f.returns)
        self._single[f.name] = c_function
        for table, entry in ((self._batch, c_batch), (self._simd, c_simd), (self._parallel, c_parallel)):
            if entry is not None:     # (the three take the same arguments, threads first in the last)
                entry.restype = ctypes.c_int if f.returns is Returns.STATUS else None
                table[f.name] = entry
        inputs = [a for a in f.args if a.const and not a.is_params]
        outputs = [a for a in f.args if not a.const]
        reads_parameters = any(a.is_params for a in f.args)
        leading = lambda: self._leading() if reads_parameters else []
        ptr = lambda x: x.ctypes.data_as(ctypes.c_void_p)

        def call(*values, threads=1):
            """(arrays, result): result is the C return value, per state for a batch."""
            threads = self._batch_threads(threads)
            if len(values) != len(inputs):
                raise TypeError(f"{f.name} takes {', '.join(a.name for a in inputs)}")
            ins = [self._state_array(v, a.name, a.length) for v, a in zip(values, inputs)]
            batch = np.broadcast_shapes(*(x.shape[:-1] for x in ins))
            if batch == ():
                outs = [np.zeros(a.length, dtype=self._np) for a in outputs]
                result = self._single[f.name](*leading(), *map(ptr, ins), *map(ptr, outs))
                return tuple(o.astype(np.float64).reshape(a.shape) for o, a in zip(outs, outputs)), result
            count = math.prod(batch)
            if count > MAX_BATCH:
                raise ValueError(f"a batch holds at most {MAX_BATCH} states, got {count}")
            ins = [np.ascontiguousarray(np.broadcast_to(x, (*batch, a.length))) for x, a in zip(ins, inputs)]
            outs = [np.zeros((count, a.length), dtype=self._np) for a in outputs]
            extra = {Returns.STATUS: np.zeros(count, dtype=np.intc), Returns.REAL: np.zeros(count, dtype=self._np)}
            result = extra.get(f.returns)
            # threads > 1: the threaded shim, which runs the vector shim (or, built without one,
            # the scalar loop) on each thread's range, the same results bit for bit
            entry, spread = ((self._parallel[f.name], [ctypes.c_int(threads)]) if threads > 1 else
                             ((self._simd if self.use_simd else self._batch)[f.name], []))
            entry(*leading(), *spread, ctypes.c_int(count), *map(ptr, ins), *map(ptr, outs),
                  *([ptr(result)] if result is not None else []))
            arrays = tuple(o.astype(np.float64).reshape(*batch, *a.shape) for o, a in zip(outs, outputs))
            if f.returns is Returns.STATUS:
                failed = (result != STATUS_OK).reshape(batch)
                for a in arrays:
                    a[failed] = np.nan      # a failed state leaves its outputs unwritten
                result = result.astype(int).reshape(batch)
            elif f.returns is Returns.REAL:
                result = result.astype(np.float64).reshape(batch)
            return arrays, result

        def method(*values, threads=1):
            arrays, result = call(*values, threads=threads)
            if f.returns is Returns.STATUS and np.any(result != STATUS_OK):
                raise StatusError(f.name, result, arrays[0] if len(arrays) == 1 else arrays)
            if f.returns is Returns.REAL:
                return result if np.ndim(result) else float(result)
            return arrays[0] if len(arrays) == 1 else arrays

        def with_status(*values, threads=1):
            arrays, result = call(*values, threads=threads)
            return (*arrays, result)

        method.__name__, method.__doc__ = f.name, _docstring(f, self.n)
        setattr(self, f.name, method)
        if f.returns is Returns.STATUS:
            with_status.__name__ = f"{f.name}_status"
            with_status.__doc__ = (f"{f.name}_status({', '.join(a.name for a in inputs)}) -> "
                                   f"(*outputs, status): as {f.name}, but returns the status "
                                   f"(an int, or per state for a batch) instead of raising.")
            setattr(self, f"{f.name}_status", with_status)

    def _bind_template(self, entry, build: Build, c_function):
        """A registry entry whose body the templates write (its arguments: the params struct,
        scalars, arrays advanced in place, inputs, outputs, a torque callback). One that only
        maps state inputs and scalars to outputs also becomes a method, one state at a time,
        with its _status variant."""
        c_function.restype = self._restype(entry.returns)
        scalars = [self._c] * len(entry.scalars)
        arrays = [ctypes.c_void_p] * (len(entry.updates) + len(entry.inputs))
        c_function.argtypes = (([ctypes.c_void_p] if entry.takes_parameters(build) else [])
                               + (arrays + scalars if entry.scalars_last else scalars + arrays)
                               + [ctypes.c_void_p] * len(entry.outputs_for(self.model))
                               + ([TORQUE_FN[self.precision], ctypes.c_void_p] if entry.torque_callback else []))
        self._single[entry.name] = c_function
        if entry.updates or entry.torque_callback or entry.writes_parameters:
            return      # simulate's step, and the struct's defaults (__init__)
        shapes = entry.shapes(self.model)      # (the templates' outputs are sized by nq and nv alone)
        order = entry.inputs + entry.scalars if entry.scalars_last else entry.scalars + entry.inputs
        arguments = ", ".join(order)
        shown = ", ".join(f"{name} {shape}" for name, shape in shapes)

        def with_status(*values):
            if len(values) != len(entry.scalars) + len(entry.inputs):
                raise TypeError(f"{entry.name} takes {arguments}")
            if entry.scalars_last:
                arrays, scalars = values[:len(entry.inputs)], values[len(entry.inputs):]
            else:
                scalars, arrays = values[:len(entry.scalars)], values[len(entry.scalars):]
            ins = [self._in(v, name, input_length(name, self.model)) for v, name in zip(arrays, entry.inputs)]
            outs = [np.zeros(math.prod(shape), dtype=self._np) for _, shape in shapes]
            pointers = [x.ctypes.data_as(ctypes.c_void_p) for x in ins]
            leading = pointers + list(scalars) if entry.scalars_last else list(scalars) + pointers
            status = c_function(*self._leading(), *leading, *(x.ctypes.data_as(ctypes.c_void_p) for x in outs))
            return (*(o.astype(np.float64).reshape(shape) for o, (_, shape) in zip(outs, shapes)), status)

        def method(*values):
            *outputs, status = with_status(*values)
            if status != STATUS_OK:
                raise StatusError(entry.name, status)
            return tuple(outputs)

        method.__name__, with_status.__name__ = entry.name, f"{entry.name}_status"
        method.__doc__ = (f"{entry.name}({arguments}) -> {shown}\n\n{entry.summary}\n\n"
                          f"Each input is a vector of {self.n} (q: of {self.nq}). Raises StatusError unless it returns OK.")
        with_status.__doc__ = (f"{entry.name}_status({arguments}) -> (*outputs, status): as {entry.name}, "
                               "but returns the status instead of raising.")
        setattr(self, entry.name, method)
        setattr(self, with_status.__name__, with_status)

    def set_parameters(self, model):
        """Runtime- and base-parameter builds: evaluate the dynamics of `model` from now on (in a
        base build, its base parameters: `model` must have the geometry the code was built for)."""
        # (the parameter layouts are derived with sympy: imported here, not when loading)
        from ..derivation.base_parameters import base_parameters, geometry
        from ..emission.render import parameter_layout
        from ..model.standard_parameters import standard_values
        if self._params is None:
            raise ValueError("parameters are baked into this build; generate with params='runtime'")
        model = as_chain(model)
        if model.n != self.model.n or model.nv != self.n:
            raise ValueError(f"this build has {self.model.n} links, the model has {model.n}")
        if self.options.params == "base":
            if geometry(model) != geometry(self.model):
                raise ValueError("a base-parameter build takes robots of the geometry it was generated for")
            self.set_base_parameters(base_parameters(model).values(standard_values(model)))
        else:
            for name, _, values, _ in parameter_layout(model):
                getattr(self._params, name)[:] = values
        self.model = model

    def set_base_parameters(self, values):
        """Base-parameter builds (params="base"): evaluate the dynamics with the base parameter
        vector theta_b from now on, e.g. `robot-codegen identify`'s values, in the order of
        the header's base-parameter table (generator.derivation.base_parameters.base_parameters(model)
        names them). len(values) is the build's base-parameter count."""
        if self.options.params != "base":
            raise ValueError("only a build generated with params='base' takes base parameters")
        values = _real_array(values, "the base parameters").astype(float).reshape(-1)
        if values.shape != (len(self._params.base),):
            raise ValueError(f"this build has {len(self._params.base)} base parameters, got {values.size}")
        self._params.base[:] = values

    def _leading(self):
        return [ctypes.byref(self._params)] if self._params is not None else []

    def _state_array(self, x, what: str = "state", length: int | None = None):
        length = self.n if length is None else length
        x = _real_array(x, what).astype(self._np, copy=False)
        if x.ndim == 0 or x.shape[-1] != length:
            raise ValueError(f"{what} must be a vector of {length} or a batch (..., {length}), "
                             f"got shape {x.shape}")
        return np.ascontiguousarray(x)

    def _in(self, x, what: str = "input", length: int | None = None):
        length = self.n if length is None else length
        x = np.ascontiguousarray(_real_array(x, what), dtype=self._np)
        if x.shape != (length,):
            raise ValueError(f"{what} must be a vector of {length}, got shape {x.shape}")
        return x

    def simulate(self, duration, step, torque_fn, q0, qd0):
        """RK4 with <prefix>_rk4_step from t = 0, round(duration / step) steps of `step`;
        the engines' simulate has the same contract.

        torque_fn(t, q, qd) -> tau is called at each of RK4's four stages with the stage's
        time (a float) and state (q, qd: float64 arrays of nq and n, copies) and returns the joint
        torques, a sequence of n real numbers; an exception it raises is re-raised here.
        torque_fn=None is zero torque (the C's NULL torque function). Returns (t, q, qd):
        t of shape (steps + 1,), q (steps + 1, nq) and qd (steps + 1, n), row 0 the initial
        state q0, qd0. Raises StatusError if a step fails."""
        n, steps = self.n, int(round(duration / step))
        q, qd = self._in(q0, "q0", self.nq).copy(), self._in(qd0, "qd0").copy()
        errors = []

        def torque(t, qp, qdp, _ctx, taup):
            try:
                tau = torque_fn(t, np.ctypeslib.as_array(qp, (self.nq,)).astype(float),
                                np.ctypeslib.as_array(qdp, (n,)).astype(float))
                np.ctypeslib.as_array(taup, (n,))[:] = self._in(tau, "torque_fn(t, q, qd)")
            except Exception as exc:     # an exception cannot cross the C frame
                errors.append(exc)

        # (a CFUNCTYPE instantiated without arguments is the NULL function pointer)
        callback = TORQUE_FN[self.precision](*([torque] if torque_fn is not None else []))
        qs, qds = [q.copy()], [qd.copy()]
        for k in range(steps):
            status = self._single["rk4_step"](*self._leading(), k * step, step, q.ctypes.data_as(ctypes.c_void_p),
                                          qd.ctypes.data_as(ctypes.c_void_p), callback, None)
            if errors:
                raise errors[0]
            if status != 0:
                raise StatusError("rk4_step", status)
            qs.append(q.copy())
            qds.append(qd.copy())
        t = np.arange(steps + 1) * step
        return t, np.array(qs, dtype=float), np.array(qds, dtype=float)

    def rollout_status(self, q0, qd0, tau, h, threads=1, linearize=False):
        """As rollout, but returns (q, qd[, A, B], status, completed) instead of raising:
        status per rollout (OK, or the failed step's code) and completed, the steps each
        rollout completed (T where OK, else the step that failed); a failed rollout's states
        after its last completed step (and its A, B from the failed step on) are NaN."""
        threads = self._threads(threads)
        if not self.has_threads:
            raise ValueError(f"{str(self.library)!r} was built without the threaded shim (older --templates)")
        n, nq = self.n, self.nq
        q0, qd0 = self._state_array(q0, "q0", nq), self._state_array(qd0, "qd0")
        tau = _real_array(tau, "tau").astype(self._np, copy=False)
        if tau.ndim < 2 or tau.shape[-1] != n:
            raise ValueError(f"tau must be (T, {n}) or (K, T, {n}) torques, got shape {tau.shape}")
        single = q0.ndim == 1 and qd0.ndim == 1 and tau.ndim == 2
        if q0.ndim > 2 or qd0.ndim > 2 or tau.ndim > 3:
            raise ValueError("a rollout batch is K initial states (K, nq), (K, n) and K torque sequences (K, T, n)")
        k = np.broadcast_shapes(q0.shape[:-1], qd0.shape[:-1], tau.shape[:-2]) or (1,)
        count, steps = k[0], tau.shape[-2]
        if count * (steps + 1) > MAX_BATCH:
            raise ValueError(f"a rollout batch holds at most {MAX_BATCH} states, got {count * (steps + 1)}")
        if not (isinstance(h, (int, float, np.floating, np.integer)) and math.isfinite(h)):
            raise ValueError(f"h must be a finite number, got {h!r}")
        q0, qd0 = (np.ascontiguousarray(np.broadcast_to(x, (count, m))) for x, m in ((q0, nq), (qd0, n)))
        tau = np.ascontiguousarray(np.broadcast_to(tau, (count, steps, n)))
        states = np.full((count, steps + 1, nq + n), np.nan, dtype=self._np)
        A = np.full((count, steps, 2 * n, 2 * n), np.nan, dtype=self._np) if linearize else None
        B = np.full((count, steps, 2 * n, n), np.nan, dtype=self._np) if linearize else None
        status, completed = np.zeros(count, dtype=np.intc), np.zeros(count, dtype=np.intc)
        ptr = lambda x: None if x is None else x.ctypes.data_as(ctypes.c_void_p)
        self._rollout(*self._leading(), ctypes.c_int(threads), ctypes.c_int(count), ctypes.c_int(steps), self._c(h),
                      *map(ptr, (q0, qd0, tau, states, A, B, status, completed)))
        if linearize:
            # (the C writes A, B of the failed step, which hold no meaning)
            for r in np.flatnonzero(status != STATUS_OK):
                A[r, completed[r]:] = B[r, completed[r]:] = np.nan
        states = states.astype(np.float64)
        outputs = (states[..., :nq], states[..., nq:]) + ((A.astype(np.float64), B.astype(np.float64)) if linearize else ())
        if single:
            return (*(o[0] for o in outputs), int(status[0]), int(completed[0]))
        return (*outputs, status.astype(int), completed.astype(int))

    def rollout(self, q0, qd0, tau, h, threads=1, linearize=False):
        """K rollouts of T RK4 steps of length h from t = 0 (<prefix>_rollout_batch, the MuJoCo
        `rollout` equivalent), split over `threads` POSIX threads: rollout k starts at (q0[k],
        qd0[k]) and holds tau[k, s] over step s. q0 (K, nq) or (nq,), qd0 (K, n) or (n,), tau
        (K, T, n) or (T, n), broadcast; with a single (nq,), (n,), (T, n) the K axis is dropped.
        Returns q (K, T + 1, nq) and qd (K, T + 1, n) (row 0 the initial state), and with
        linearize=True A (K, T, 2n, 2n) and B (K, T, 2n, n), each step's dx_next/dx and
        dx_next/dtau (x = (q, qd); with quaternions in q, in its tangent space as
        rk4_step_linearized's).

        Without linearize the steps are <prefix>_rk4_step's under the held torque (the states
        of repeated rk4_step calls, bit for bit; with the vector shim W rollouts at a time,
        bit for bit wherever its batches are, but one at a time with quaternions in q); with it <prefix>_rk4_step_linearized's (its
        q_next, qd_next: the same RK4 with forward_dynamics_derivatives' accelerations, equal
        to rounding). The results do not depend on `threads`. Raises StatusError (status and
        NaN-filled outputs per rollout) unless every rollout completes; rollout_status returns
        them instead, with the steps each completed."""
        *outputs, status, completed = self.rollout_status(q0, qd0, tau, h, threads, linearize)
        if np.any(np.asarray(status) != STATUS_OK):
            raise StatusError("rollout_batch", status, tuple(outputs))
        return tuple(outputs)


def manifest_name(prefix: str) -> str:
    return f"{prefix}_python.json"


def _dataclass_from_dict(cls, data: dict):
    """The inverse of dataclasses.asdict for the model dataclasses (nested dataclasses and
    tuples of them); fields the dict lacks or holds as None keep their defaults."""
    hints = typing.get_type_hints(cls)
    values = {f.name: _typed(hints[f.name], data[f.name]) for f in dataclasses.fields(cls)
              if data.get(f.name) is not None}
    return cls(**values)


def _typed(hint, value):
    if dataclasses.is_dataclass(hint):
        return _dataclass_from_dict(hint, value)
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_typed(args[0], v) for v in value)
        return tuple(_typed(a, v) for a, v in zip(args, value))
    return value


# The one model a manifest records (library.describe); another kind is a build of an older
# version, refused (KeyError) with a request to compile again.
MODEL_KIND = "chain"


def load_manifest(path: str | Path) -> CompiledArm:
    """Load a library that compile_model built, from its manifest (or the directory holding
    exactly one), without deriving or compiling anything (nor importing sympy or jinja2).
    The manifest must match the library's embedded description (CompiledArm)."""
    path = Path(path)
    if path.is_dir():
        found = sorted(path.glob(manifest_name("*")))
        if len(found) != 1:
            raise ManifestError(f"{str(path)!r} holds {len(found)} compiled models "
                                f"(*_python.json); name one of them" if found else
                                f"{str(path)!r} holds no compiled model (no *_python.json)")
        path = found[0]
    try:
        # through the safe reader: a FIFO or /dev/zero in the build directory must not hang load()
        manifest = json.loads(read_text(path, what="manifest", kind="JSON"))
        if manifest["kind"] != MODEL_KIND:
            raise ValueError(f"it records a {manifest['kind']!r} model, from an older version: compile it again")
        model = _dataclass_from_dict(ChainModel, manifest["model"])
        if model.digest() != manifest["model_sha256"]:
            raise ValueError("the model it records does not read back as the model it was built from")
        options = GenerationOptions(**manifest["options"])
        functions = [Signature.from_dict(d) for d in manifest["functions"]]
        library = path.parent / manifest["library"]
        digest = hashlib.sha256(read_bytes(library, what="library", kind="shared library", max_bytes=1 << 30,
                                           limit_hint="a compiled model is megabytes: check it")).hexdigest()
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ManifestError(f"cannot load the compiled model {str(path)!r}: {exc}") from None
    if digest != manifest["library_sha256"]:
        raise ManifestError(f"{str(library)!r} is not the library {path.name} describes "
                            "(it was rebuilt or changed since); compile the model again")
    return CompiledArm(model, library, functions, options)
