"""ChainModel.frames and their selection: what the loaders name, the default (leaf links of a
tree's or floating base's leaf bodies; none for a serial chain, whose files and digest stay as
they were), --frames / frames = [...] / load_any_model(frames=...), and the one-line refusal
of an unknown name with its did-you-mean."""
from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

from generator.emission.api import functions_for, Build
from generator.model.chain import select_frames
from generator.model.loaders import load_any_model
from generator.model.planar import ModelError

SOLO = "erd:solo_description/robots/solo12.urdf"
PANDA = "erd:panda_description/urdf/panda.urdf"
FRAME_FUNCTIONS = {"frame_placements", "frame_jacobians", "frame_accelerations_drift", "center_of_mass"}


def test_urdf_links_are_frames_in_file_order_on_their_bodies():
    model = load_any_model(PANDA, tip="panda_hand")
    frames = {f.name: f for f in model.frames}
    assert [f.name for f in model.frames][:3] == ["panda_link0", "panda_link1", "panda_link2"]
    assert frames["panda_link0"].body == -1                      # the base link
    hand = frames["panda_hand"]
    assert hand.body == 6 and hand.placement == model.tip        # merged into link7's body, the tip
    assert frames["panda_link7"].placement.translation == (0.0, 0.0, 0.0)


def test_the_default_selection_and_which_models_have_frame_functions():
    floating = load_any_model(SOLO, floating_base=True)
    assert floating.selected_frames == ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")
    assert FRAME_FUNCTIONS <= {f.name for f in functions_for(floating, Build.BAKED)}
    assert "center_of_mass" not in {f.name for f in functions_for(floating, Build.BASE)}
    chain = load_any_model(PANDA, tip="panda_hand")
    assert chain.selected_frames == ()
    assert not FRAME_FUNCTIONS & {f.name for f in functions_for(chain, Build.BAKED)}
    asked = load_any_model(PANDA, tip="panda_hand", frames=["panda_hand_tcp", "panda_link4"])
    assert asked.selected_frames == ("panda_hand_tcp", "panda_link4")
    assert FRAME_FUNCTIONS <= {f.name for f in functions_for(asked, Build.BAKED)}
    # the digest covers the frames only where they are generated
    assert chain.digest() == dataclasses.replace(chain, frames=()).digest()
    assert asked.digest() != chain.digest()


def test_unknown_and_repeated_names_are_refused():
    model = load_any_model(SOLO, floating_base=True)
    with pytest.raises(ModelError, match="no frame 'FL_FOT'; did you mean 'FL_FOOT'"):
        select_frames(model, ["FL_FOT"])
    with pytest.raises(ModelError, match="selected twice"):
        select_frames(model, ["FL_FOOT", "FL_FOOT"])


def test_the_overlay_selects_frames(tmp_path):
    overlay = tmp_path / "solo.toml"
    overlay.write_text('urdf = "erd:solo_description/robots/solo12.urdf"\nfloating_base = true\n'
                       'frames = ["HR_FOOT", "base_link"]\n')
    assert load_any_model(overlay).selected_frames == ("HR_FOOT", "base_link")
    overlay.write_text('urdf = "erd:solo_description/robots/solo12.urdf"\nframes = ["HR_FOOTT"]\n')
    with pytest.raises(ModelError, match="solo.toml: .*did you mean 'HR_FOOT'"):
        load_any_model(overlay)


def test_the_cli_refuses_an_unknown_frame_in_one_line(tmp_path):
    run = subprocess.run([sys.executable, "-m", "generator", "generate", "--model", SOLO, "--floating-base",
                          "--frames", "FL_FOOT,HR_FOTO", "--out", str(tmp_path)], capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.strip().count("\n") == 0 and "did you mean 'HR_FOOT'" in run.stderr
