"""The Python API: compile a model's generated C and call it on numpy arrays.

    import numpy as np
    import generator

    arm = generator.compile(3)                    # the paper's 3-link arm (or a model, or a model file)
    H = arm.mass_matrix(np.zeros(3))              # (3, 3)
    q = np.random.default_rng(0).uniform(-3, 3, (1000, 3))
    qdd = arm.forward_dynamics(q, np.zeros_like(q), np.zeros_like(q))   # (1000, 3), one C call

Every function of the generated C API (generator/emission/api.py's registry) is a method of the
returned CompiledArm, named as in C without the prefix (the RK4 step is simulate's, the
struct's defaults are the constructor's). Inputs are vectors of n or batches
(..., n); a batch is evaluated by one C call, never a Python loop: the host-only vector shim
<name>_<f>_simd, W states at a time on GCC/Clang vector types (W = arm.simd_lanes, chosen by
compile's lanes=, by default the widest vector the build targets: 2 doubles at the default
flags, 8 with extra_flags=("-O3", "-march=native") on an AVX-512 machine; the scalar
functions' results bit for bit, see generator/emission/simd.py), or with
arm.use_simd = False the scalar loop <name>_<f>_batch; with threads=N (every batch method's
keyword, default 1) <name>_<f>_parallel, the batch split over N POSIX threads (the same
results bit for bit, generator/emission/parallel.py). forward_dynamics raises StatusError (with per-state `status`, `failed` mask and
NaN-filled `outputs` for a batch) unless every state succeeds; forward_dynamics_status
returns (qdd, status) instead (every status-returning f has such an f_status).
simulate(duration, step, torque_fn, q0, qd0) integrates with the C's RK4 step, calling
torque_fn(t, q, qd) -> tau (or zero torque for None); rollout(q0, qd0, tau, h, threads=1,
linearize=False) runs K rollouts of T RK4 steps at once in C (<name>_rollout_batch, threaded
over the rollouts), each holding its torque sequence tau (K, T, n) one step at a time. A model
with quaternions in q (a floating base, ball joints) takes q of arm.nq entries and qd, qdd, tau
of arm.n (its degrees of freedom, nv), and has arm.integrate(q, v, dt) -> q (+) v dt
(Pinocchio's integrate). arm.joint_names and arm.parents give the
joint of each index and the kinematic tree (lambda(i), -1 the base), as the header's
<NAME>_JOINT_NAMES and <NAME>_PARENTS do, and arm.frame_names the frames of
frame_placements (k, 12), frame_jacobians (k, 6, n) and frame_accelerations_drift (k, 6)
(<NAME>_FRAME_NAMES; with center_of_mass, a tree's or floating base's functions, a serial
chain's with --frames / load_any_model(frames=...)); arm.functions lists what the model has (a
branched tree has no tip_jacobian, generator/emission/api.py).

params="runtime" reads the robot's parameters at run time (CompiledArm.set_parameters);
params="base" reads its base parameters theta_b (CompiledArm.set_base_parameters, e.g.
identified values; base_values=... gives the defaults the C starts from).

compile() leaves the library and a manifest in build_dir; load(build_dir) reopens them
later without deriving or compiling anything: it imports neither sympy nor jinja2 and needs
no compiler.
"""
from __future__ import annotations

import os
import tempfile
import weakref
from pathlib import Path

from ..emission.c_abi import STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_OK
from .compiled import CompiledArm, ManifestError, StatusError, load_manifest
from ..model.loaders import load_any_model
from ..model.planar import uniform_model
from ..model.planar_loader import as_chain
from ..emission.options import GenerationOptions

__all__ = ["compile", "load", "CompiledArm", "StatusError", "ManifestError", "GenerationOptions",
           "STATUS_OK", "STATUS_NOT_FINITE", "STATUS_NOT_POSITIVE_DEFINITE"]


def _model(model):
    if isinstance(model, (str, os.PathLike)):
        return load_any_model(model)
    if isinstance(model, int) and not isinstance(model, bool):
        model = uniform_model(model)
    try:
        return as_chain(model)
    except TypeError:
        raise TypeError("model must be a RobotModel or ChainModel, a link count (the paper's uniform "
                        f"arm) or the path of a model file, got {type(model).__name__}") from None


def compile(model, options: GenerationOptions | None = None, *, build_dir: str | Path | None = None,
            lanes: int | None = None, extra_flags=(), **option_values) -> CompiledArm:
    """Generate the C for `model` (a RobotModel or ChainModel, a link count for the paper's
    uniform arm, or a model file: TOML, DH table, URDF or overlay), compile it with the batch shim into a shared library and load it.

    options is a GenerationOptions; keyword arguments override its fields: precision
    ("double", "float"), params ("baked": the model's numbers in the code; "runtime": read
    from a parameter struct, CompiledArm.set_parameters; "base": the base parameters theta_b,
    CompiledArm.set_base_parameters, with base_values=(...) as the C's defaults instead of
    the model's), trig ("inline", "libm"), forward_dynamics ("auto", "ldlt", "aba").
    build_dir keeps the generated files,
    the library and its manifest for load(); without it they go to a temporary directory
    removed when the returned object is garbage-collected. lanes: the vector shim's states per
    vector (2, 4 or 8 doubles, 4, 8 or 16 floats; None: the widest vector the build targets,
    2 doubles at the default flags, 8 with extra_flags=("-O3", "-march=native") on an
    AVX-512F machine; 0: none, batches loop over the scalar functions; the shim about doubles
    the compile time, e.g. 5 -> 11 s for the planar 15-link arm). extra_flags: the C
    compiler's, after the defaults (-std=c99 -O2 and the warnings as errors).
    """
    from .library import compile_model      # (sympy, jinja2, a compiler: load() needs none of them)
    model = _model(model)
    options = (options or GenerationOptions()).replace(**option_values)
    if build_dir is not None:
        return compile_model(model, build_dir, options, extra_flags, lanes=lanes)
    tmp = tempfile.TemporaryDirectory(prefix=f"{model.name}_")
    arm = compile_model(model, tmp.name, options, extra_flags, lanes=lanes)
    weakref.finalize(arm, tmp.cleanup)
    return arm


def load(path: str | Path) -> CompiledArm:
    """Reopen a model that compile(..., build_dir=path) built: `path` is that directory (if it
    holds one model) or its <name>_python.json. Imports neither sympy nor jinja2 and
    compiles nothing. Raises ManifestError if the library is missing, is not the one the
    manifest names (its SHA-256), or does not describe itself (its embedded signatures,
    options and model) as the manifest does."""
    return load_manifest(path)
