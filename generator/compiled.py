"""Load generated C as a shared library and call it from Python (tests, compare, bench).

CompiledArm has the same methods as the reference engines in generator.engines, so the
generated code and each engine can be compared call for call.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from .build import compile_c
from .model import RobotModel
from .render import default_params, generate

_CTYPES = {"double": (ctypes.c_double, np.float64), "float": (ctypes.c_float, np.float32)}

TORQUE_FN = {prec: ctypes.CFUNCTYPE(None, c, ctypes.POINTER(c), ctypes.POINTER(c),
                                    ctypes.c_void_p, ctypes.POINTER(c))
             for prec, (c, _) in _CTYPES.items()}


class ForwardDynamicsError(RuntimeError):
    def __init__(self, status: int):
        super().__init__(f"forward dynamics failed with status {status}")
        self.status = status


class CompiledArm:
    """The generated library of `model`; with params="runtime", set_parameters() swaps
    in another robot of the same link count without regenerating."""

    def __init__(self, model: RobotModel, library: str | Path, precision: str = "double",
                 params: str = "baked"):
        self.model, self.n, self.precision = model, model.n, precision
        self._c, self._np = _CTYPES[precision]
        self.lib = ctypes.CDLL(str(library))
        p = model.name
        self._params = None
        if params == "runtime":
            fields = [(name, self._c * len(values)) for name, values in default_params(model)]
            self._params = type(f"{p}_params", (ctypes.Structure,), {"_fields_": fields})()
            self.set_parameters(model)
        self._fn = {name: getattr(self.lib, f"{p}_{name}") for name in (
            "mass_matrix", "coriolis_matrix", "coriolis", "gravity", "friction",
            "inverse_dynamics", "forward_dynamics", "rk4_step", "kinetic_energy",
            "potential_energy", "forward_kinematics", "tip_jacobian")}
        self._fn["forward_dynamics"].restype = ctypes.c_int
        self._fn["kinetic_energy"].restype = self._c
        self._fn["potential_energy"].restype = self._c
        self._fn["rk4_step"].restype = ctypes.c_int
        self._fn["rk4_step"].argtypes = ([ctypes.c_void_p] if self._params is not None else []) + [
            self._c, self._c, ctypes.c_void_p, ctypes.c_void_p, TORQUE_FN[precision], ctypes.c_void_p]

    def set_parameters(self, model: RobotModel):
        """Runtime-parameter builds only: evaluate the dynamics of `model` from now on."""
        if self._params is None:
            raise ValueError("parameters are baked into this build; generate with params='runtime'")
        if model.n != self.n:
            raise ValueError(f"this build has {self.n} links, the model has {model.n}")
        for name, values in default_params(model):
            getattr(self._params, name)[:] = values
        self.model = model

    def _leading(self):
        return [ctypes.byref(self._params)] if self._params is not None else []

    def _in(self, x):
        x = np.ascontiguousarray(x, dtype=self._np)
        if x.shape != (self.n,):
            raise ValueError(f"expected a vector of {self.n}, got shape {x.shape}")
        return x

    def _call(self, name, inputs, *out_shapes):
        outs = [np.zeros(shape, dtype=self._np) for shape in out_shapes]
        args = [self._in(x).ctypes.data_as(ctypes.c_void_p) for x in inputs]
        status = self._fn[name](*self._leading(), *args,
                                *(o.ctypes.data_as(ctypes.c_void_p) for o in outs))
        return (*(o.astype(np.float64) for o in outs), status)

    def mass_matrix(self, q):
        return self._call("mass_matrix", [q], (self.n, self.n))[0]

    def coriolis_matrix(self, q, qd):
        return self._call("coriolis_matrix", [q, qd], (self.n, self.n))[0]

    def coriolis(self, q, qd):
        return self._call("coriolis", [q, qd], self.n)[0]

    def gravity(self, q):
        return self._call("gravity", [q], self.n)[0]

    def friction(self, qd):
        return self._call("friction", [qd], self.n)[0]

    def kinetic_energy(self, q, qd):
        return float(self._call("kinetic_energy", [q, qd])[0])

    def potential_energy(self, q):
        return float(self._call("potential_energy", [q])[0])

    def forward_kinematics(self, q):
        """(joints (n, 2), tip_pose (x, y, angle))."""
        joints, tip, _ = self._call("forward_kinematics", [q], 2 * self.n, 3)
        return joints.reshape(self.n, 2), tip

    def tip_jacobian(self, q):
        return self._call("tip_jacobian", [q], (3, self.n))[0]

    def inverse_dynamics(self, q, qd, qdd):
        return self._call("inverse_dynamics", [q, qd, qdd], self.n)[0]

    def forward_dynamics_status(self, q, qd, tau):
        return self._call("forward_dynamics", [q, qd, tau], self.n)

    def forward_dynamics(self, q, qd, tau):
        qdd, status = self.forward_dynamics_status(q, qd, tau)
        if status != 0:
            raise ForwardDynamicsError(status)
        return qdd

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
            status = self._fn["rk4_step"](*self._leading(), k * step, step, q.ctypes.data_as(ctypes.c_void_p),
                                          qd.ctypes.data_as(ctypes.c_void_p), callback, None)
            if errors:
                raise errors[0]
            if status != 0:
                raise ForwardDynamicsError(status)
            qs.append(q.copy())
            qds.append(qd.copy())
        t = np.arange(steps + 1) * step
        return t, np.array(qs, dtype=float), np.array(qds, dtype=float)


def compile_model(model: RobotModel, build_dir: str | Path, precision: str = "double",
                  extra_flags=(), params: str = "baked", forward_dynamics: str = "auto",
                  trig: str = "inline") -> CompiledArm:
    """Generate, compile with warnings as errors into build_dir, and load."""
    build_dir = Path(build_dir)
    paths = generate(model, precision, forward_dynamics, params, trig=trig).write(build_dir)
    source = next(p for p in paths if p.name == f"{model.name}.c")
    library = compile_c([source], build_dir / f"lib{model.name}.so", shared=True,
                        extra_flags=extra_flags)
    return CompiledArm(model, library, precision, params)
