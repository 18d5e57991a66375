"""The statement IR (generator/emission/statements.py): each node's C, and what build_functions makes."""
from __future__ import annotations

import pytest
import sympy as sp

from generator.emission.c_functions import build_functions
from generator.emission.c_printer import DynamicsCPrinter
from generator.derivation.arrays import array_symbols, parameter_field
from generator.model.planar import uniform_model
from generator.emission.options import GenerationOptions
from generator.emission.render import environment
from generator.emission.statements import (NODE_TESTS, BeginColumnLoop, EndColumnLoop, Guard, KernelCall, Return,
                                  SinCos, Store, Temporary)

t1, t2 = sp.symbols("t1 t2", real=True)
q = array_symbols("q", 3)


@pytest.mark.parametrize("node, double, single", [
    (Temporary("t3", sp.Rational(1, 2) * q[1] + t1),
     "    const arm_real t3 = t1 + 0.5*q[1];", "    const arm_real t3 = t1 + 0.5F*q[1];"),
    (Store("H", 4, t1 * parameter_field("mass", 1)),
     "    H[4] = p->mass[1]*t1;", "    H[4] = p->mass[1]*t1;"),
    (Store("C", 14, t2, column="j"), "    C[14 + j] = t2;", "    C[14 + j] = t2;"),
    (Store("C", 0, t2, column="j"), "    C[0 + j] = t2;", "    C[0 + j] = t2;"),
    (Return(t1 + sp.Float(0.25)), "    return 0.25 + t1;", "    return 0.25F + t1;"),
    (Guard(-t1, sp.Float(1e-9) * t2),
     "    if (!(-t1 > 1e-09*t2)) {\n        return ARM_ERR_NOT_POSITIVE_DEFINITE;\n    }",
     "    if (!(-t1 > 1e-09F*t2)) {\n        return ARM_ERR_NOT_POSITIVE_DEFINITE;\n    }"),
    (EndColumnLoop(), "        }\n    }", "        }\n    }"),
])
def test_each_node_prints_its_c(node, double, single):
    assert DynamicsCPrinter("double").statement(node, "arm") == double
    assert DynamicsCPrinter("float").statement(node, "arm") == single


@pytest.mark.parametrize("precision, one, zero", [("double", "1.0", "0.0"), ("float", "1.0F", "0.0F")])
def test_column_loop_opens_with_the_unit_seed(precision, one, zero):
    assert DynamicsCPrinter(precision).statement(BeginColumnLoop("j", 7, "u"), "arm") == (
        "    {\n"
        "        int j;\n"
        "        for (j = 0; j < 7; ++j) {\n"
        "            /* column j: the tangent along u = e_j */\n"
        "            arm_real u[7];\n"
        "            int k;\n"
        "            for (k = 0; k < 7; ++k) {\n"
        f"                u[k] = k == j ? {one} : {zero};\n"
        "            }")


@pytest.mark.parametrize("node", [SinCos("t1", "t2", q[0]), KernelCall("mass_matrix", ("H",))])
def test_the_templates_expand_sin_cos_and_kernels(node):
    with pytest.raises(TypeError, match=type(node).__name__):
        DynamicsCPrinter("double").statement(node, "arm")


def test_sin_cos_knows_an_input_angle():
    assert SinCos("t1", "t2", q[2]).element is q[2]
    assert SinCos("t1", "t2", q[2] + q[1]).element is None
    assert SinCos("t1", "t2", parameter_field("mass", 0)).element.struct == "p"


def test_templates_dispatch_on_the_node_type():
    env = environment(GenerationOptions(precision="float"))
    template = env.from_string(
        "{% for s in nodes %}{% if s is kernel_call %}/* {{ s.name }}({{ s.arguments | join(', ') }}) */"
        "{% elif s is sin_cos %}{{ s.sine }} {{ s.cosine }} {{ s.angle | c }}{% else %}"
        "{{ s | statement(prefix) }}{% endif %}\n\n{% endfor %}")   # trim_blocks eats one
    text = template.render(prefix="arm", nodes=[
        Temporary("t3", 2 * q[0]), SinCos("t4", "t5", q[1]), KernelCall("mass_matrix", ("H", "X")),
        Store("H", 0, t1)])
    assert text == ("    const arm_real t3 = 2*q[0];\nt4 t5 q[1]\n/* mass_matrix(H, X) */\n"
                    "    H[0] = t1;\n")
    assert set(NODE_TESTS) <= set(env.tests)


@pytest.mark.parametrize("options", [GenerationOptions(), GenerationOptions(trig="libm"),
                                     GenerationOptions(params="runtime")])
def test_built_functions_are_made_of_nodes(options):
    nodes = tuple(NODE_TESTS.values())
    functions = build_functions(uniform_model(3), options)
    statements = [s for f in functions for s in f.statements]
    assert all(isinstance(s, nodes) for s in statements)
    angles = [s for s in statements if isinstance(s, SinCos)]
    if options.trig == "libm":
        assert not angles
    else:
        assert angles and all(s.element is not None and s.element.array == "q" for s in angles)
    mass_matrix = next(f for f in functions if f.name == "mass_matrix")
    stores = [s for s in mass_matrix.statements if isinstance(s, Store)]
    assert sorted((s.array, s.index) for s in stores) == [("H", i) for i in range(9)]
    gravity = next(f for f in functions if f.name == "gravity")
    assert ("p" in [a.name for a in gravity.args]) == (options.params == "runtime")
