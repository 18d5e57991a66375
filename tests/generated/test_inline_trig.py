"""The generated inline sin/cos (--trig inline, the default) against the C library and
against exact values: within 2 ulp in double and float, one angle at a time and in the
functions' vectorised prologue form (<prefix>_sincos_n, at -O2 and at -O3 -march=native),
libm's answers outside its range, and one out-of-range angle sending its whole block to libm."""
from __future__ import annotations

import math
import re
import subprocess

import mpmath
import numpy as np
import pytest

from generator.runtime.build import compile_c
from generator.emission.options import GenerationOptions
from generator.model.planar import uniform_model
from generator.emission.render import generate
from conftest import C_DRIVERS

DRIVER = C_DRIVERS / "sincos_driver.c"
# (optimisation, block): the scalar kernel, and blocks of 7 = 6 vectorised + 1 as in G, tau, qdd
BUILDS = [("-O2", None), ("-O2", 7), ("-O3 -march=native", 7), ("-O3 -march=native", 6),
          ("-O2 -ffast-math", 7)]      # fast-math would fold the reduction away: the C library's


def sincos(tmp_path, precision, xs, optimise="-O2", block=None):
    generate(uniform_model(1), GenerationOptions(precision=precision)).write(tmp_path)
    flags = ["-DPREFIX=planar1", '-DSOURCE="planar1.c"', f"-I{tmp_path}"]
    if block:
        flags.append(f"-DBLOCK={block}")
    opt, *more = optimise.split()
    exe = compile_c([DRIVER], tmp_path / f"sincos{opt}{len(more)}{block}", optimise=opt,
                    extra_flags=(*more, *flags))
    out = subprocess.run([str(exe)], input="".join(f"{float(x).hex()}\n" for x in xs),
                         capture_output=True, text=True, check=True).stdout.split()
    values = np.array([float.fromhex(v) for v in out]).reshape(-1, 2)
    return values[:, 0], values[:, 1]


def angles(limit):
    rng = np.random.default_rng(0)
    near_quadrants = np.arange(-200, 201) * (np.pi / 2)
    return np.concatenate([rng.uniform(-4, 4, 4000), rng.uniform(-limit, limit, 4000),
                           near_quadrants, np.nextafter(near_quadrants, np.inf),
                           near_quadrants * (1 + 1e-12), [0.0, -0.0, 1e-300, -1e-30],
                           np.nextafter(limit, 0) * np.array([1, -1])])


@pytest.mark.parametrize("optimise,block", BUILDS)
@pytest.mark.parametrize("precision,limit,ulp", [("double", 1e5, 2.0 ** -53), ("float", 8192.0, 2.0 ** -24)])
def test_inline_sincos_is_within_two_ulp(tmp_path, precision, limit, ulp, optimise, block):
    xs = angles(limit)
    if precision == "float":
        xs = xs.astype(np.float32).astype(float)
    s, c = sincos(tmp_path, precision, xs, optimise, block)
    mpmath.mp.prec = 120
    exact_s = np.array([float(mpmath.sin(mpmath.mpf(x))) for x in xs])
    exact_c = np.array([float(mpmath.cos(mpmath.mpf(x))) for x in xs])
    # absolute error in units of the last place of 1: what the dynamics see
    assert np.abs(s - exact_s).max() <= 2 * ulp, np.abs(s - exact_s).max() / ulp
    assert np.abs(c - exact_c).max() <= 2 * ulp, np.abs(c - exact_c).max() / ulp
    assert np.all(np.abs(s) <= 1) and np.all(np.abs(c) <= 1)


@pytest.mark.parametrize("optimise,block", BUILDS)
def test_inline_sincos_falls_back_to_libm_outside_its_range(tmp_path, optimise, block):
    xs = [1e5, -2e5, 1e12, math.inf, -math.inf, math.nan]
    s, c = sincos(tmp_path, "double", xs, optimise, block)
    for x, si, ci in zip(xs, s, c):
        if math.isfinite(x):
            assert si == math.sin(x) and ci == math.cos(x)
        else:
            assert math.isnan(si) and math.isnan(ci)


@pytest.mark.parametrize("bad", [1e6, -math.inf, math.nan])
def test_one_angle_out_of_range_sends_the_whole_block_to_libm(tmp_path, bad):
    xs = [0.5, -2.0, 3.0, bad, 1.25, -0.75, 2.5]
    s, c = sincos(tmp_path, "double", xs, "-O2", 7)
    for x, si, ci in zip(xs, s, c):
        if math.isfinite(x):
            assert si == math.sin(x) and ci == math.cos(x)
        else:
            assert math.isnan(si) and math.isnan(ci)


def test_libm_mode_calls_the_c_library(tmp_path):
    text = generate(uniform_model(3), GenerationOptions(trig="libm")).files["planar3.c"]
    assert "sincos" not in text and "cos(q[1])" in text
    text = generate(uniform_model(3)).files["planar3.c"]
    assert not re.search(r"\b(sin|cos)\(q\[", text)
    # H and C qd (link 1's frame) take q[1..2] in one block, G (base frame) q[0..2]
    assert "planar3_sincos_n(q + 1, 2, sin_q, cos_q);" in text
    assert "planar3_sincos_n(q, 3, sin_q, cos_q);" in text
