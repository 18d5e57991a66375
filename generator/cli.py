"""Command line: planar-codegen {generate, simulate} (also `python -m generator`).

Bad input is one sentence on stderr and exit status 2, with no output file touched.
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

from . import __version__
from .build import BuildError, compile_harness, harness_command
from .equations import add_equations_command
from .paper_case import PAPER, PaperCase, default_case
from .options import (FORWARD_DYNAMICS_METHODS, PARAMETER_MODES, PRECISIONS, TRIG_MODES,
                      GenerationOptions)
from .chain import ChainModel, validate_chain
from .loaders import load_any_model
from .model import (MAX_FILE_BYTES, MAX_LINKS, ModelError, check_c_identifier, parse_link_count,
                    uniform_model, validate)
from .render import generate, write_files

EXIT_USAGE = 2


# Generations from this size on take seconds: say what stage they are at, on stderr.
PROGRESS_FROM_LINKS = 20


def _progress(message: str):
    print(f"planar-codegen: {message}", file=sys.stderr, flush=True)


class UsageError(Exception):
    """Input the user can fix; reported as one sentence with exit status 2."""


def _model_from_args(args):
    try:
        max_links = args.max_links
        if args.model is not None:
            if args.links is not None:
                raise UsageError("give either --links or --model, not both")
            chain_options = {k: v for k, v in (("base", args.base), ("tip", args.tip)) if v is not None}
            model = load_any_model(args.model, max_links=max_links, max_bytes=args.max_file_bytes,
                                   **chain_options)
        else:
            if args.base is not None or args.tip is not None:
                raise UsageError("--base and --tip select a chain in a URDF file: give --model too")
            n = parse_link_count(args.links if args.links is not None else "7", max_links)
            model = uniform_model(n, max_links=max_links)
        if args.name is not None:
            model = replace(model, name=check_c_identifier(args.name))
        if args.gravity is not None:
            model = replace(model, gravity=_gravity(args.gravity))
        return validate_chain(model) if isinstance(model, ChainModel) else validate(model)
    except ModelError as exc:
        raise UsageError(str(exc)) from None


def _gravity(text: str) -> tuple[float, float, float]:
    parts = text.replace(",", " ").split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise UsageError(f"--gravity needs three finite numbers gx,gy,gz in m/s^2 (base frame), got {text!r}")
    return values


def _options_from_args(args, model) -> GenerationOptions:
    base_values = ()
    if getattr(args, "base_params", None) is not None:
        from .identification import read_base_parameters
        if args.params != "base":
            raise UsageError("--base-params needs --params base")
        base_values = read_base_parameters(args.base_params, model)
    return GenerationOptions(precision=args.precision, params=args.params, trig=args.trig,
                             forward_dynamics=args.forward_dynamics, base_values=base_values)


def _generate(args):
    model = _model_from_args(args)
    start = time.perf_counter()
    try:
        generated = generate(model, _options_from_args(args, model),
                             progress=_progress if model.n >= PROGRESS_FROM_LINKS else None)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    files = dict(generated.files)
    if getattr(args, "selftest", False):
        try:
            from .selftest import generate_selftest
            files.update(generate_selftest(model, generated.options, generated.functions).files)
        except ImportError as exc:
            raise UsageError(f"--selftest needs the reference engines ({exc.name} is missing): "
                             "pip install the package's [test] extra") from None
    try:
        paths = write_files(files, args.out)
    except OSError as exc:
        raise UsageError(f"{exc}; choose a writable --out directory") from None
    elapsed = time.perf_counter() - start
    ops = sum(f.operations for f in generated.functions)
    print(f"generated {', '.join(str(p) for p in paths)} "
          f"({model.n} links, {ops} ops in all, {elapsed:.2f} s)", file=sys.stderr)
    return model, paths


def cmd_generate(args) -> int:
    _generate(args)
    return 0


def _check_simulation_options(args):
    for option, value, ok, need in (
            ("--step", args.step, lambda v: v > 0, "> 0"),
            ("--duration", args.duration, lambda v: v >= 0, ">= 0"),
            ("--amplitude", args.amplitude, lambda v: True, "finite"),
            ("--frequency", args.frequency, lambda v: True, "finite")):
        if value is not None and (not math.isfinite(value) or not ok(value)):
            raise UsageError(f"{option} must be a finite number {need}, got {value!r}")
    if args.duration / args.step > 1e8:
        raise UsageError(f"--duration / --step is {args.duration / args.step:.3g} steps; "
                         "more than 1e8 steps would run for hours: use a larger --step")


def cmd_simulate(args) -> int:
    _check_simulation_options(args)
    model, paths = _generate(args)
    planar = not isinstance(model, ChainModel)
    if args.amplitude is None:
        args.amplitude = default_case(model).amplitude
    build = Path(args.build)
    try:
        exe = compile_harness(paths, build, model.name)
    except BuildError as exc:
        print(f"planar-codegen: {exc}", file=sys.stderr)
        return 1
    csv = args.csv or str(build / f"{model.name}_{'paper_case' if planar else 'simulation'}.csv")
    case = PaperCase(amplitude=args.amplitude, frequency=args.frequency, duration=args.duration,
                     step=args.step)
    return subprocess.run(harness_command(exe, csv, case)).returncode


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="planar-codegen", description=__doc__.splitlines()[0])
    top.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = top.add_subparsers(dest="command", required=True)

    def model_options(p):
        p.add_argument("--links", help="number of links of the paper's uniform arm (default 7)")
        p.add_argument("--model", help="model file: a planar or DH TOML file, a URDF, or a URDF overlay "
                                       "(instead of --links)")
        _chain_options(p)
        p.add_argument("--name", help="C prefix (default: planar<N>, or the model file's name)")
        p.add_argument("--out", default="generated_c", help="output directory (default generated_c)")
        p.add_argument("--precision", choices=PRECISIONS, default="double",
                       help="arithmetic of the generated C (default double)")
        p.add_argument("--params", choices=PARAMETER_MODES, default="baked",
                       help="baked: fold the model's numbers into the code (default); runtime: "
                            "functions take const <name>_params *p, so a calibrated robot needs "
                            "no regeneration; base: p holds the base parameters (identify's output)")
        p.add_argument("--base-params", help="with --params base: the defaults of <name>_params, "
                                             "from a planar-codegen identify output file")
        p.add_argument("--trig", choices=TRIG_MODES, default="inline",
                       help="sin/cos of the joint angles: inline (shared range reduction and "
                            "polynomials, the default) or libm (the C library's)")
        p.add_argument("--forward-dynamics", choices=FORWARD_DYNAMICS_METHODS, default="auto",
                       help="ldlt (factorise H), aba (articulated-body, O(n)) or auto: the one "
                            "with fewer operations (default)")
        p.add_argument("--max-links", type=int, default=MAX_LINKS,
                       help=f"refuse models above this many links (default {MAX_LINKS})")
        p.add_argument("--max-file-bytes", type=int, default=MAX_FILE_BYTES,
                       help=f"refuse model files larger than this (default {MAX_FILE_BYTES})")

    g = sub.add_parser("generate", help="derive the dynamics and write the C files")
    model_options(g)
    g.add_argument("--selftest", action="store_true",
                   help="also write <name>_selftest.{h,c}: <name>_selftest() checks every function "
                        "on the target against reference outputs computed now by Pinocchio")
    g.set_defaults(run=cmd_generate)

    s = sub.add_parser("simulate", help="generate, compile the harness and run the paper's case")
    model_options(s)
    s.add_argument("--build", default="build", help="directory for binaries and CSV (default build)")
    s.add_argument("--amplitude", type=float, help=f"torque amplitude, N m (default {PAPER.amplitude:g} "
                   "for the planar arms, the paper's case; 0 for spatial chains: released brakes "
                   "under gravity)")
    s.add_argument("--frequency", type=float, default=PAPER.frequency,
                   help=f"torque frequency, Hz (default {PAPER.frequency:g})")
    s.add_argument("--duration", type=float, default=PAPER.duration,
                   help=f"simulated time, s (default {PAPER.duration:g})")
    s.add_argument("--step", type=float, default=PAPER.step, help=f"RK4 step, s (default {PAPER.step:g})")
    s.add_argument("--csv", help="CSV path (default <build>/<name>_paper_case.csv, or "
                                 "<build>/<name>_simulation.csv for a spatial chain)")
    s.set_defaults(run=cmd_simulate)
    add_analysis_commands(sub)
    add_equations_command(sub)
    add_identification_commands(sub)
    return top


# -- compare and plots (issue 3) ---------------------------------------------------------------

def _chain_options(p):
    p.add_argument("--base", help="URDF: the link the chain starts from (default: the root)")
    p.add_argument("--tip", help="URDF: the link the chain ends at (default: the only leaf)")
    p.add_argument("--gravity", help="gx,gy,gz in m/s^2, base frame (default: the model's; "
                                     "(0, 0, -9.81) for URDF and DH models)")


def _analysis_model_options(p):
    p.add_argument("--links", help="number of links of the paper's uniform arm (default 7)")
    p.add_argument("--model", help="model file: a planar or DH TOML file, a URDF, or a URDF overlay "
                                   "(instead of --links)")
    _chain_options(p)
    p.add_argument("--name", help="C prefix (default: planar<N>, or the model file's name)")
    p.add_argument("--precision", choices=PRECISIONS, default="double",
                   help="arithmetic of the generated C (default double)")
    p.add_argument("--max-links", type=int, default=MAX_LINKS,
                   help=f"refuse models above this many links (default {MAX_LINKS})")
    p.add_argument("--max-file-bytes", type=int, default=MAX_FILE_BYTES,
                   help=f"refuse model files larger than this (default {MAX_FILE_BYTES})")
    p.add_argument("--build", default="build", help="directory for binaries and outputs (default build)")


def cmd_compare(args) -> int:
    from .compare import compare
    model = _model_from_args(args)
    if args.states < 1:
        raise UsageError(f"--states must be at least 1, got {args.states}")
    for option, value in (("--rtol", args.rtol), ("--traj-tol", args.traj_tol),
                          ("--traj-qd-tol", args.traj_qd_tol), ("--fd-cond-factor", args.fd_cond_factor)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise UsageError(f"{option} must be a finite number > 0, got {value!r}")
    engines = [e.strip() for e in args.engines.split(",") if e.strip()]
    for e in engines:
        if e not in ("pinocchio", "mujoco"):
            raise UsageError(f"unknown engine {e!r} in --engines; choose from pinocchio, mujoco")
    if not engines:
        raise UsageError("--engines needs at least one of pinocchio, mujoco")
    try:
        report = compare(model, states=args.states, seed=args.seed, precision=args.precision,
                         build_dir=Path(args.build) / f"compare_{model.name}",
                         trajectory=not args.no_trajectory, engines=engines, rtol=args.rtol,
                         traj_tol=args.traj_tol, traj_qd_tol=args.traj_qd_tol,
                         fd_cond_factor=args.fd_cond_factor, params=args.params)
    except ImportError as exc:
        raise UsageError(f"compare needs the reference engines ({exc.name} is missing): "
                         "install them with pip install -e \".[test]\" (or use make compare)") from None
    except BuildError as exc:
        print(f"planar-codegen: {exc}", file=sys.stderr)
        return 1
    print(report.table())
    path = report.write_json(args.json or Path(args.build) / f"{model.name}_compare.json")
    print(f"JSON: {path}")
    return 0 if report.ok else 1


def cmd_plots(args) -> int:
    from .compare import run_harness
    from .plots import PlotError, _matplotlib, plot_paper_figures
    model = _model_from_args(args)
    build = Path(args.build)
    try:
        _matplotlib()
        if args.csv is not None:
            csv = Path(args.csv)
        else:
            paths = generate(model, GenerationOptions(precision=args.precision)).write(
                build / f"plots_{model.name}")
            try:
                exe = compile_harness(paths, build, model.name)
            except BuildError as exc:
                print(f"planar-codegen: {exc}", file=sys.stderr)
                return 1
            csv = build / f"{model.name}_paper_case.csv"
            run_harness(exe, csv, model.n)
        pngs = plot_paper_figures(csv, model, args.png_dir or build)
    except PlotError as exc:
        raise UsageError(str(exc)) from None
    print(f"figures from {csv}: {', '.join(str(p) for p in pngs)}")
    return 0


def add_analysis_commands(sub) -> None:
    c = sub.add_parser("compare", help="compare the generated C with Pinocchio and MuJoCo")
    _analysis_model_options(c)
    c.add_argument("--states", type=int, default=1000, help="random states (default 1000)")
    c.add_argument("--params", choices=PARAMETER_MODES, default="baked",
                   help="the build compared: baked (default), runtime or base parameters, each with "
                        "the model's values")
    c.add_argument("--seed", type=int, default=0, help="seed of the random states (default 0)")
    c.add_argument("--engines", default="pinocchio,mujoco",
                   help="comma-separated reference engines (default pinocchio,mujoco)")
    c.add_argument("--rtol", type=float, help="relative tolerance per state "
                   "(default 1e-12 double, 1e-5 float)")
    c.add_argument("--fd-cond-factor", type=float, default=10.0,
                   help="forward dynamics tolerance is max(rtol, factor eps cond(H)) (default 10)")
    c.add_argument("--traj-tol", type=float, help="trajectory tolerance on q, rad "
                   "(default 1e-10 double, 1e-4 float)")
    c.add_argument("--traj-qd-tol", type=float, help="trajectory tolerance on qd, rad/s "
                   "(default 1e-9 double, 1e-3 float)")
    c.add_argument("--no-trajectory", action="store_true", help="skip the paper-case trajectory")
    c.add_argument("--json", help="JSON output (default <build>/<name>_compare.json)")
    c.set_defaults(run=cmd_compare)

    p = sub.add_parser("plots", help="draw the paper's figures (PNG) from the harness CSV")
    _analysis_model_options(p)
    p.add_argument("--csv", help="plot this harness CSV instead of running the paper case")
    p.add_argument("--png-dir", help="directory for the PNG files (default --build)")
    p.set_defaults(run=cmd_plots)


# -- excite and identify (generator/identification.py) -----------------------------------------

def _identification_model_options(p):
    p.add_argument("--links", help="number of links of the paper's uniform arm (default 7)")
    p.add_argument("--model", help="model file: a planar or DH TOML file, a URDF, or a URDF overlay")
    _chain_options(p)
    p.add_argument("--name", help="C prefix (default: planar<N>, or the model file's name)")
    p.add_argument("--max-links", type=int, default=MAX_LINKS,
                   help=f"refuse models above this many links (default {MAX_LINKS})")
    p.add_argument("--max-file-bytes", type=int, default=MAX_FILE_BYTES,
                   help=f"refuse model files larger than this (default {MAX_FILE_BYTES})")
    p.add_argument("--out", required=True, help="output file")


def _write_one(path: str, text: str) -> Path:
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"--out {str(path)!r} is a directory; give a file name")
    try:
        return write_files({path.name: text}, path.parent or Path("."))[0]
    except OSError as exc:
        raise UsageError(f"{exc}; choose a writable --out") from None


def _regressor_model(args):
    from .api import REGRESSOR_MAX_DOF
    model = _model_from_args(args)
    if model.n > REGRESSOR_MAX_DOF:
        raise UsageError(f"identification supports up to {REGRESSOR_MAX_DOF} joints, the model has {model.n}")
    return model


def cmd_excite(args) -> int:
    from . import identification as ident
    from .base_parameters import base_parameters
    model = _regressor_model(args)
    try:
        limits = ident.joint_limits(model, args.position_limit, args.velocity_limit, args.acceleration_limit)
        if not (math.isfinite(args.rate) and args.rate > 0) or args.periods < 1:
            raise ident.IdentificationError("--rate must be > 0 Hz and --periods at least 1")
        result = ident.excite(model, period=args.period, harmonics=args.harmonics, limits=limits,
                              iterations=args.iterations, seed=args.seed)
    except ident.IdentificationError as exc:
        raise UsageError(str(exc)) from None
    path = _write_one(args.out, ident.excitation_csv(model, result, args.rate, args.periods))
    print(f"cond(Yb) = {result.condition:.6g} over the period ({result.initial_condition:.6g} at the start, "
          f"{base_parameters(model).b} base parameters); trajectory: {path}")
    return 0


def cmd_identify(args) -> int:
    from . import identification as ident
    model = _regressor_model(args)
    try:
        result = ident.identify(model, ident.read_log(args.data, model), args.cutoff)
    except ident.IdentificationError as exc:
        raise UsageError(str(exc)) from None
    path = _write_one(args.out, ident.identified_toml(model, result, args.data))
    print(ident.report(result))
    print(f"base parameters: {path}")
    return 0


def add_identification_commands(sub) -> None:
    e = sub.add_parser("excite", help="an exciting periodic trajectory for identification (CSV)")
    _identification_model_options(e)
    e.add_argument("--period", type=float, default=10.0, help="period of the trajectory, s (default 10)")
    e.add_argument("--harmonics", type=int, default=5, help="Fourier harmonics per joint (default 5)")
    e.add_argument("--position-limit", help="+- rad (m) about 0: one value or one per joint, comma-separated "
                                            "(default: the model's limits, else 1.5708 rad / 0.1 m)")
    e.add_argument("--velocity-limit", help="rad/s (m/s): one or one per joint (default: the model's, else 2 / 0.2)")
    e.add_argument("--acceleration-limit", help="rad/s^2 (m/s^2): one or one per joint (default 10 / 1)")
    e.add_argument("--iterations", type=int, default=20, help="optimiser iterations (default 20)")
    e.add_argument("--seed", type=int, default=0, help="seed of the starting coefficients (default 0)")
    e.add_argument("--rate", type=float, default=100.0, help="CSV sample rate, Hz (default 100)")
    e.add_argument("--periods", type=int, default=1, help="periods written to the CSV (default 1)")
    e.set_defaults(run=cmd_excite)

    i = sub.add_parser("identify", help="base parameters from a log of q (qd) and tau by weighted least squares")
    _identification_model_options(i)
    i.add_argument("--data", required=True, help="log CSV: t, q1..qn, [qd1..qdn,] tau1..taun")
    i.add_argument("--cutoff", type=float, help="low-pass cutoff for differentiating q and qd, Hz "
                                               "(default min(20, sample rate / 10))")
    i.set_defaults(run=cmd_identify)


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.run(args)
    except UsageError as exc:
        print(f"planar-codegen: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        # the reader went away (e.g. `| head`): stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
