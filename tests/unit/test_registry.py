"""The registry of the C API (generator/emission/api.py) and what joins it: the derivation recipes
(generator/derivation/recipes.py), the engine references (generator/verification/engines/references.py),
the rendered header and the reference engines' shapes."""
from __future__ import annotations

import dataclasses
import re
from types import SimpleNamespace

import numpy as np
import pytest

from generator.emission import api
from generator.emission.api import BY_NAME, FUNCTIONS, ApiFunction, Body, Build, Output, Returns, functions_for
from generator.emission.c_abi import (STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_NOT_UNIT_QUATERNION,
                                     STATUS_OK)
from generator.derivation.recipes import RECIPES, Recipe
from generator.verification.engines import PinocchioArm
from generator.verification.engines.references import REFERENCES, Reference, layout_of, reference_outputs
from generator.tools.firmware.contract import SIZE_TARGETS
from generator.model.planar import uniform_model
from generator.emission.options import GenerationOptions
from generator.model.planar_loader import chain_from_planar
from generator.emission.render import generate
from conftest import tree_model

TAPE = [f for f in FUNCTIONS if f.body is Body.TAPE]
TEMPLATE = [f for f in FUNCTIONS if f.body is Body.TEMPLATE]
STATUSES = {STATUS_OK, STATUS_NOT_FINITE, STATUS_NOT_POSITIVE_DEFINITE, STATUS_NOT_UNIT_QUATERNION}


@pytest.mark.parametrize("cls", [ApiFunction, Output, Recipe, Reference])
def test_entries_are_frozen_and_keyword_only(cls):
    fields = dataclasses.fields(cls)
    assert fields and all(f.kw_only for f in fields), cls
    assert cls.__dataclass_params__.frozen
    with pytest.raises(TypeError):
        cls(*(None for _ in fields))


@pytest.mark.parametrize("f", FUNCTIONS, ids=lambda f: f.name)
def test_every_entry_is_typed(f):
    assert isinstance(f.returns, Returns) and isinstance(f.body, Body)
    assert isinstance(f.builds, frozenset) and f.builds and all(isinstance(b, Build) for b in f.builds)
    assert isinstance(f.reads_parameters, frozenset) and all(isinstance(b, Build) for b in f.reads_parameters)
    assert f.reads_parameters <= f.builds - {Build.BAKED}, "a baked build has no params struct"
    assert all(isinstance(o, Output) for o in f.outputs)
    assert isinstance(f.summary, str) or callable(f.summary)
    assert set(f.inputs) <= set(api.INPUTS) and set(f.updates) <= set(api.STATE_INPUTS)
    # a status function says which codes it returns: OK among them, nothing outside the C API's
    assert bool(f.statuses) == (f.returns is Returns.STATUS)
    assert not f.statuses or (STATUS_OK in f.statuses and set(f.statuses) <= STATUSES)
    # a scalar result is the output "return", and only then
    assert (f.returns is Returns.REAL) == ("return" in (o.name for o in f.outputs))


def test_names_are_unique_and_the_index_is_the_registry():
    names = [f.name for f in FUNCTIONS]
    assert len(names) == len(set(names))
    assert list(BY_NAME) == names and all(BY_NAME[f.name] is f for f in FUNCTIONS)
    for f in FUNCTIONS:
        outputs = [o.name for o in f.outputs]
        assert len(outputs) == len(set(outputs)), f.name


def test_every_derived_entry_has_a_recipe_and_a_reference():
    tape = {f.name for f in TAPE}
    assert set(RECIPES) == tape, "a recipe for each tape-derived entry, and for nothing else"
    # every derived entry has an engine reference; the template-written ones have none, and
    # engines/references.py's docstring says how each is checked instead
    assert set(REFERENCES) == tape
    assert not {f.name for f in TEMPLATE} & (set(RECIPES) | set(REFERENCES))


@pytest.mark.parametrize("name", sorted(RECIPES))
def test_a_recipe_derives_or_merges_earlier_entries(name):
    recipe = RECIPES[name]
    assert (recipe.derive is None) != (not recipe.parts), "either derived or merged from parts"
    order = [f.name for f in FUNCTIONS]
    for part in recipe.parts:
        assert part in RECIPES and order.index(part) < order.index(name), part
        # the merged entry point exists wherever its parts do
        assert BY_NAME[part].builds >= BY_NAME[name].builds


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_a_reference_names_outputs_of_its_entry(name):
    reference, outputs = REFERENCES[name], {o.name for o in BY_NAME[name].outputs}
    if isinstance(reference.magnitude, dict):
        assert set(reference.magnitude) == outputs
    if reference.per_output is not None:
        assert set(reference.per_output) == outputs and reference.compute is None
    if reference.regressed is not None:
        assert len(outputs) == 1


def test_the_firmware_size_targets_name_registry_functions():
    for target in SIZE_TARGETS:
        assert target.entry in target.functions and set(target.functions) <= set(BY_NAME)


def topology(parents, nq=None):
    """What the registry reads of a model: n, the parent array, nq and nv (1-DOF joints unless
    nq says otherwise)."""
    return SimpleNamespace(n=len(parents), parents=tuple(parents), nq=len(parents) if nq is None else nq,
                           nv=len(parents))


def serial(n):
    return topology(range(-1, n - 1))


def test_functions_for_follows_the_builds_and_limits():
    assert [f.name for f in functions_for(serial(7), Build.BAKED, Body.TEMPLATE)] == ["rk4_step", "rk4_step_linearized"]
    assert "default_params" in [f.name for f in functions_for(serial(7), Build.RUNTIME)]
    assert "base_regressor" not in [f.name for f in functions_for(serial(7), Build.RUNTIME)]
    over = api.REGRESSOR_MAX_DOF + 1
    assert not {"regressor", "base_regressor"} & {f.name for f in functions_for(serial(over), Build.BAKED)}


def test_quaternions_bring_integrate_and_their_status():
    """A model whose q holds quaternions (nq > nv) has integrate, and every status function that
    reads q may return STATUS_NOT_UNIT_QUATERNION; a model of 1-DOF joints neither (its C is as
    before)."""
    floating = topology((-1, 0, 0), nq=9)       # a free joint and two hinges: nq 9, nv 8
    floating.nv = 8
    assert "integrate" in [f.name for f in functions_for(floating, Build.BAKED, Body.TEMPLATE)]
    assert "integrate" not in [f.name for f in functions_for(serial(7), Build.BAKED)]
    for f in FUNCTIONS:
        codes = f.statuses_for(floating)
        assert (STATUS_NOT_UNIT_QUATERNION in codes) == bool(f.statuses and "q" in f.inputs + f.updates)
        assert STATUS_NOT_UNIT_QUATERNION not in f.statuses_for(serial(3)) or f.name == "integrate"


@pytest.mark.parametrize("build", list(Build), ids=lambda b: b.value)
def test_the_centroidal_functions_come_with_the_whole_body_frames(build):
    """A model with selected frames (a floating base's or a tree's by default, a serial chain's
    with --frames: has_frames) has the centroidal functions, but not in a base-parameter build
    (the base parameters do not determine the momentum); a serial chain without frames has none."""
    centroidal = {"centroidal_momentum_matrix", "centroidal_momentum_drift"}
    names = lambda model: {f.name for f in functions_for(model, build)}
    tree = topology((-1, 0, 0))
    tree.selected_frames = ("a", "b")
    assert names(tree) & centroidal == (set() if build is Build.BASE else centroidal)
    assert not names(serial(7)) & centroidal


# a trunk with two branches, depth-first: 0 <- 1 <- 2 and 0 <- 3; a forest of two roots
TREES = [(-1, 0, 1, 0), (-1, -1), (-1, 0, 0)]


@pytest.mark.parametrize("parents", TREES, ids=str)
@pytest.mark.parametrize("build", list(Build), ids=lambda b: b.value)
def test_a_tree_offers_everything_but_the_tip(parents, build):
    """A branched tree has no one tip: the registry leaves out tip_jacobian and forward_kinematics'
    tip_pose (its joint origins stay), and nothing else."""
    tree, chain = topology(parents), serial(len(parents))
    assert not api.has_tip(tree) and api.has_tip(chain)
    names = lambda model: [f.name for f in functions_for(model, build)]
    assert names(tree) == [name for name in names(chain) if name != "tip_jacobian"]
    assert "tip_jacobian" in names(chain)
    fk = BY_NAME["forward_kinematics"]
    assert [o.name for o in fk.outputs_for(tree)] == ["joints"]
    assert [o.name for o in fk.outputs_for(chain)] == ["joints", "tip_pose"]
    for f in FUNCTIONS:         # only the tip's outputs differ
        assert [o for o in f.outputs_for(chain) if not o.tip] == list(f.outputs_for(tree)), f.name
        assert f.outputs_for(chain) == f.outputs


def test_a_single_body_is_a_chain():
    assert api.has_tip(serial(1)) and [f.name for f in functions_for(serial(1), Build.BAKED)] == \
        [f.name for f in FUNCTIONS if Build.BAKED in f.builds and not f.needs_quaternions and not f.needs_frames
         and not f.needs_contacts]


def _spatial(arm):
    """The planar arm as a chain with the spatial API (a URDF of it would be one)."""
    return dataclasses.replace(chain_from_planar(arm), plane=False)


def _declared(header: str, prefix: str) -> dict:
    """{function name: its declaration, up to the closing parenthesis} in a rendered header."""
    return {m.group(2): m.group(0) for m in re.finditer(
        rf"^(void|int|{prefix}_real) {prefix}_(\w+)\(([^;]*?)\);", header, re.M | re.S)}


@pytest.mark.parametrize("model,params", [(uniform_model(2), "baked"), (uniform_model(2), "runtime"),
                                          (uniform_model(2), "base"),
                                          (_spatial(uniform_model(2)), "baked"),
                                          (tree_model((-1, 0, 0), 1), "baked"),
                                          (tree_model((-1, 0, 0), 1), "runtime")],
                         ids=["planar-baked", "planar-runtime", "planar-base", "chain-baked", "tree-baked",
                              "tree-runtime"])
def test_the_rendered_header_declares_every_entry_of_the_build(model, params):
    build = Build(params)
    generated = generate(model, GenerationOptions(params=params))
    prefix = model.name
    declared = _declared(generated.files[f"{prefix}.h"], prefix)
    entries = functions_for(generated.model, build)
    # every entry of the build, template-written ones included, and nothing else
    assert set(declared) == {f.name for f in entries}
    returns = {"void": Returns.VOID, "int": Returns.STATUS, f"{prefix}_real": Returns.REAL}
    for f in entries:
        text = declared[f.name]
        assert returns[text.split()[0]] is f.returns, f.name
        assert (f"{prefix}_params *p" in text) == f.takes_parameters(build), f.name
        assert (f"const {prefix}_params *p" in text) == (f.takes_parameters(build) and not f.writes_parameters)
        for scalar in f.scalars:
            assert f"{prefix}_real {scalar}," in text, (f.name, scalar)
        assert (f"{prefix}_torque_fn torque" in text) == f.torque_callback, f.name
    # the tape-derived ones are the code builder's functions, in the registry's order
    assert [c.name for c in generated.functions] == [f.name for f in entries if f.body is Body.TAPE]
    assert all(Returns(c.returns) is BY_NAME[c.name].returns for c in generated.functions)


@pytest.mark.parametrize("model", [uniform_model(3), _spatial(uniform_model(3)), tree_model((-1, 0, 1, 0), 2)],
                         ids=["planar", "chain", "tree"])
def test_the_engines_references_have_the_registry_shapes(model):
    engine = PinocchioArm(model)
    generated = generate(model, GenerationOptions())
    shapes = {c.name: {a.name: a.shape for a in c.args if not a.const} for c in generated.functions}
    assert set(shapes) == {f.name for f in functions_for(generated.model, Build.BAKED, Body.TAPE)}
    rng = np.random.default_rng(0)
    inputs = {k: rng.uniform(-1, 1, model.n) for k in api.STATE_INPUTS}
    for f in TAPE:
        if f.name not in shapes:
            continue
        out = reference_outputs(f, engine, layout_of(model), *(inputs[k] for k in f.inputs))
        assert set(out) == {o.name for o in f.outputs_for(generated.model)} == set(shapes[f.name]) | (
            {"return"} if f.returns is Returns.REAL else set()), f.name
        for name, value in out.items():
            assert np.shape(value) == shapes[f.name].get(name, ()), (f.name, name)


def test_a_trees_header_declares_no_tip():
    """The rendered header of a tree: forward_kinematics(q, joints) alone, no tip_jacobian, and
    the topology said in the model comment and the macros."""
    model = tree_model((-1, 0, 1, 0), 3)
    header = generate(model, GenerationOptions()).files["tree3.h"]
    declared = _declared(header, "tree3")
    assert "tip_jacobian" not in declared and "tip_pose" not in declared["forward_kinematics"]
    assert "joints[12]" in declared["forward_kinematics"]
    assert "4-joint kinematic tree" in header and "2 leaf bodies (body2, body3)" in header
    assert "#define TREE3_PARENTS { -1, 0, 1, 0 }" in header and "Tip frame" not in header
