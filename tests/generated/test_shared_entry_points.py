"""<prefix>_dynamics (the registry's entry point of parts): H, C(q, qd) qd and G from one call, bit for bit
what the three separate functions give in every generation mode (while the angles are within
the inline sin/cos range; beyond it the shared block goes to libm as a whole, within 2 ulp),
and declared in the header."""
from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest

from generator.runtime.build import compile_c
from generator.model.planar import uniform_model
from generator.emission.options import GenerationOptions
from generator.emission.render import generate
from conftest import C_DRIVERS

DRIVER = C_DRIVERS / "shared_driver.c"


@pytest.mark.parametrize("n,precision,params,trig", [
    (1, "double", "baked", "inline"), (2, "double", "baked", "inline"),   # n = 2: names aliased
    (7, "double", "baked", "inline"), (7, "float", "baked", "inline"),
    (7, "double", "runtime", "inline"), (7, "float", "runtime", "inline"), (7, "double", "baked", "libm"),
    (22, "double", "baked", "inline"),      # H from the per-link vectors and the kernel loop
])
def test_dynamics_is_bit_for_bit_the_three_functions(tmp_path, n, precision, params, trig):
    generated = generate(uniform_model(n), GenerationOptions(precision=precision, params=params, trig=trig))
    generated.write(tmp_path)
    flags = [f"-DPREFIX=planar{n}", f'-DHEADER="planar{n}.h"', f"-DNDOF=PLANAR{n}_NDOF", f"-I{tmp_path}"]
    if params == "runtime":
        flags.append("-DRUNTIME")
    exe = compile_c([DRIVER, tmp_path / f"planar{n}.c"], tmp_path / "shared", optimise="-O2",
                    extra_flags=flags)
    rng = np.random.default_rng(n)
    states = np.concatenate([rng.uniform(-np.pi, np.pi, (50, n)), rng.uniform(-3, 3, (50, n))], axis=1)
    states[0, 0] = 1e6                      # one angle beyond the inline kernel's range: libm
    text = "".join(" ".join(float(v).hex() for v in row) + "\n" for row in states)
    result = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True)
    lines = result.stdout.split()
    assert len(lines) == len(states)
    assert lines[1:] == ["same"] * (len(states) - 1), lines
    assert lines[0] == "same" or float(lines[0]) < (1e-4 if precision == "float" else 1e-11)


def test_dynamics_is_declared_and_costed_in_the_header():
    generated = generate(uniform_model(7))
    text = generated.files["planar7.h"]
    assert ("void planar7_dynamics(const planar7_real q[7], const planar7_real qd[7], "
            "planar7_real H[49], planar7_real c[7], planar7_real G[7]);") in text
    ops = {f.name: f.operations for f in generated.functions}
    assert ops["dynamics"] < ops["mass_matrix"] + ops["coriolis"] + ops["gravity"]   # shared work once
    assert re.search(rf"\* +dynamics +{ops['dynamics']} ops, 14 trig", text)
    source = generated.files["planar7.c"]
    body = source[source.index("void planar7_dynamics("):]
    body = body[:body.index("\n}\n")]
    assert body.count("planar7_sincos_n(") == 1      # one set of sin/cos for all three
