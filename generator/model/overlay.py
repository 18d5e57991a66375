"""URDF overlay files: what a URDF cannot carry, next to the URDF it applies to.

An overlay is TOML with a top-level `urdf` key::

    urdf = "erd:panda_description/urdf/panda.urdf"   # required: erd:<path inside example-robot-data>,
                                                     # or a path relative to this file
    name = "panda"                 # C prefix (default: the URDF file's name, made a lower-case identifier)
    base = "panda_link0"           # base link (default: the URDF's root link)
    tip = "panda_hand"             # tip link: a serial chain (default: none, the whole tree below the base)
    gravity = [0.0, 0.0, -9.81]    # m/s^2 in the base link's frame (default)
    exact_geometry = false         # true: keep the URDF's written angles (no snapping of
                                   # "1.5708" to pi/2, docs/spatial.md)
    lock = {panda_finger_joint1 = 0.02}  # without a tip: joints welded at a value (rad or m); a
                                   # list of names locks them at 0 (lock = ["j1", "j2"])
    mimic = "independent"          # read <mimic> joints as joints of their own (default "refuse")
    floating_base = true           # joint 0 a free joint carrying the base link (no tip; default false)
    frames = ["FL_FOOT", "FR_FOOT"]  # the links the frame functions are generated for (default: a
                                   # tree's or floating base's leaf links; a serial chain: none)
    contacts = ["FL_FOOT", "HR_FOOT:6d"]   # contact frames (links) of contact_dynamics,
                                   # a point (3d, default) or welded (6d); "A,B:6d" as --contacts too
    contact_damping = 20.0         # Baumgarte's velocity gain of the contacts, 1/s (default 0)

    [defaults]                     # every chain joint, unless its own table says otherwise
    gear_ratio = 100.0

    [joint.panda_joint1]           # one table per joint to set, by URDF joint name
    rotor_inertia = 1.2e-4         # kg m^2, motor side (default 0)
    viscous_friction = 0.5         # also coulomb_friction, coulomb_smoothing (as in the planar TOML);
                                   # they override the URDF's <dynamics damping friction>

Unknown keys and joints that are not moving joints of the selected chain or tree are refused with
a did-you-mean hint; every message names the overlay (and the URDF, when it is about it).
"""
from __future__ import annotations

from pathlib import Path

from .chain import ChainModel, select_frames
from .planar import MAX_FILE_BYTES, MAX_LINKS, ModelError, _unknown_key
from .robots import resolve
from .urdf import load_urdf

_TOP_KEYS = {"urdf", "name", "base", "tip", "gravity", "exact_geometry", "lock", "mimic", "floating_base",
             "frames", "contacts", "contact_damping", "defaults", "joint"}


def overlay_from_parsed(data: dict, path, *, name: str | None = None, exact_geometry: bool = False,
                        max_links: int = MAX_LINKS, max_bytes: int = MAX_FILE_BYTES) -> ChainModel:
    """The ChainModel an already parsed overlay file at `path` describes; `name` overrides its
    name, `exact_geometry` True its exact_geometry."""
    path = Path(path)
    for key in data:
        if key not in _TOP_KEYS:
            raise ModelError(f"{path}: {_unknown_key(key, _TOP_KEYS, 'at the top level')}")
    for key in ("urdf", "name", "base", "tip", "mimic"):
        if key in data and not isinstance(data[key], str):
            raise ModelError(f"{path}: {key} must be a string, got {data[key]!r}")
    for key in ("exact_geometry", "floating_base"):
        if not isinstance(data.get(key, False), bool):
            raise ModelError(f"{path}: {key} must be true or false, got {data[key]!r}")
    gravity = data.get("gravity")
    if gravity is not None and (not isinstance(gravity, list) or len(gravity) != 3):
        raise ModelError(f"{path}: gravity must be a list of 3 numbers [gx, gy, gz], got {gravity!r}")
    for key in ("defaults", "joint"):
        if key in data and not isinstance(data[key], dict):
            raise ModelError(f"{path}: {key} must be a table ([{key}]{'' if key == 'defaults' else '.NAME'}), "
                             f"got {data[key]!r}")
    for joint, settings in data.get("joint", {}).items():
        if not isinstance(settings, dict):
            raise ModelError(f"{path}: joint.{joint} must be a table of settings ([joint.{joint}]), "
                             f"got {settings!r}")
    lock = data.get("lock")
    if isinstance(lock, list) and all(isinstance(name, str) for name in lock):
        lock = dict.fromkeys(lock, 0.0)
    elif lock is not None and not isinstance(lock, dict):
        raise ModelError(f"{path}: lock must be a table of joint names and values ({{j1 = 0.5}}) or a list "
                         f"of joint names ([\"j1\"], locked at 0), got {lock!r}")
    frames = data.get("frames")
    if frames is not None and not (isinstance(frames, list) and all(isinstance(f, str) for f in frames)):
        raise ModelError(f"{path}: frames must be a list of frame (link) names, got {frames!r}")
    urdf = resolve(data["urdf"], path.parent)
    overlay = {key: data[key] for key in ("defaults", "joint") if key in data}
    try:
        model = load_urdf(urdf, base=data.get("base"), tip=data.get("tip"),
                          name=name if name is not None else data.get("name"), gravity=gravity,
                          overlay=overlay, exact_geometry=exact_geometry or data.get("exact_geometry", False),
                          lock=lock, mimic=data.get("mimic", "refuse"), floating_base=data.get("floating_base", False),
                          contacts=data.get("contacts", ()), contact_damping=data.get("contact_damping", 0.0),
                          max_links=max_links, max_bytes=max_bytes)
        return model if frames is None else select_frames(model, frames)
    except ModelError as exc:            # name the overlay too: the problem may be in either file
        raise ModelError(f"{path}: {exc}") from None
