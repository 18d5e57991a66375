"""The host-only threaded shim <name>_parallel.c (templates/parallel/): every generated
function f as <name>_f_parallel(threads, count, ...), the batch of `count` states split into
at most `threads` contiguous ranges, one per POSIX thread (the first on the calling thread),
each evaluated by the vector shim's <name>_f_simd (simd.py) where the library has one, in
ranges of a whole number of its W-state groups, else by the batch shim's scalar loop
<name>_f_batch (batch.py); and <name>_rollout_batch, K rollouts of T RK4 steps under a given
torque sequence, threaded over the rollouts (the file's header comment gives the layouts).

Why the threaded results are the one-thread call's bit for bit: a state's arithmetic is the
same whichever range holds it. The scalar loop evaluates each state alone; the vector shim
evaluates each lane alone (simd.py), and the ranges split no vector group, so even the
padding of a last short group is the one-thread call's. A rollout is a chain of
<name>_rk4_step calls with a callback handing back the step's torque (or of
<name>_rk4_step_linearized calls, given the step's torque), the calls a caller would make;
with the vector shim, W rollouts without A and B advance together: each lane restates
rk4_step's stage arithmetic operation for operation (templates/source.c.j2, which cannot
call a vector kernel) and the W stage accelerations are one <name>_forward_dynamics_simd
call, so a rollout is still the rk4_step calls' result wherever the vector shim is the scalar
code's bit for bit (simd.py: not where FMA is enabled), and its own whatever the threads. That
restatement is q + c h qd, right only where q is plain coordinates: a model with quaternions
in q (q of nq entries, qd and tau of nv; a floating base, ball joints) steps each rollout
through rk4_step itself, whose stages move q on its manifold (RKMK4, <name>_integrate), one rollout
at a time. Its A and B are rk4_step_linearized's, in q's tangent space (2nv x 2nv, 2nv x nv).

No allocation beyond the thread handles and tasks on the stack, no global state: each call's
arguments travel to its threads in a struct on the caller's stack, and each thread writes only
its own states' outputs and its own failure count, summed after the joins. The templates live
in templates/parallel/, outside the templates' digest (options.py): the shim changes nothing
of the firmware set; its banner records its kernel and its templates' digest instead.
"""
from __future__ import annotations

from .options import templates_digest
from .render import GeneratedFiles, configuration_context, environment, stamp_context

TEMPLATE = "parallel/parallel.c.j2"
# what the library links for the shim's threads
LINK_FLAGS = ("-pthread",)


def parallel_file_name(prefix: str) -> str:
    return f"{prefix}_parallel.c"


def has_parallel_templates(options) -> bool:
    """A --templates directory copied before the shim existed has no templates/parallel/: its
    libraries are built without one (the batches run on the calling thread alone)."""
    return (options.template_dir / TEMPLATE).is_file()


def render_parallel(generated: GeneratedFiles, lanes: int) -> dict[str, str]:
    """{file name: text} of the threaded shim of `generated`, over the vector shim of `lanes`
    lanes (simd.py), or with lanes 0 over the batch shim's scalar loops."""
    model, options = generated.model, generated.options
    prefix = model.name
    filename = parallel_file_name(prefix)
    kernel = "simd" if lanes else "batch"
    text = environment(options).get_template(TEMPLATE).render(
        model=model, **configuration_context(model), prefix=prefix, PREFIX=prefix.upper(), **stamp_context(model, options),
        functions=generated.functions, runtime_params=options.runtime_params,
        kernel=kernel, grain=lanes or 1, filename=filename,
        what=f"threaded batches and rollouts over the {kernel} kernels, parallel templates "
             f"{templates_digest(options.template_dir / 'parallel')} (host-only)")
    return {filename: text}
