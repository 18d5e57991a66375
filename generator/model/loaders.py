"""One entry point for every model file: load_any_model(path, **overrides).

`path` is a plain path or erd:<path inside example-robot-data's robots/> (generator.model.robots).

    XML whose root element is <mujoco>         -> generator.model.mjcf.load_mjcf      (ChainModel)
    .urdf / .xml / .xacro, or other XML        -> generator.model.urdf.load_urdf      (ChainModel;
                                                  a .xacro file expanded by generator.model.xacro_file)
    TOML with a top-level `urdf` key           -> generator.model.overlay             (ChainModel)
    TOML with `convention` or [[joint]] rows   -> generator.model.dh                  (ChainModel)
    any other TOML ([[link]] tables)           -> generator.model.planar_loader       (ChainModel, plane)

Every file is read through generator.model.source_file (regular file, size cap, UTF-8 with an
optional BOM). Overrides: `name` (the C prefix, for every kind), `max_links`, `max_bytes`,
`exact_geometry` (URDF, overlay and DH files: no snapping of written right angles), for
URDF files `base`, `tip`, `gravity`, `lock`, `mimic`, `floating_base`, and for MJCF files
`gravity` (an MJCF free joint is a floating base already); for every kind `frames`, the names
of the frames the frame functions are generated for (ChainModel.selected_frames: by default a
branched tree's or floating base's leaf links, none for a serial chain).
"""
from __future__ import annotations

import dataclasses
import hashlib
import re
from pathlib import Path

from .chain import ChainModel, select_frames
from .dh import dh_from_parsed
from .mjcf import load_mjcf
from .planar import MAX_FILE_BYTES, MAX_LINKS, ModelError, check_c_identifier, parse_toml
from .overlay import overlay_from_parsed
from .planar_loader import load_planar
from .robots import erd_hint, resolve
from .source_file import read_start, read_text
from .urdf import load_urdf
from .xacro_file import XACRO_SUFFIX

URDF_SUFFIXES = (".urdf", ".xml", XACRO_SUFFIX)
# an XML file whose root element is <mujoco> (after the declaration and comments, looked for in
# its first 64 KiB: licence headers are a few) is MJCF
_MJCF_ROOT = re.compile(rb"(\xef\xbb\xbf)?\s*(<\?xml[^>]*\?>\s*)?(<!--.*?-->\s*)*<mujoco[\s>/]", re.S)


def is_mjcf(path) -> bool:
    """The file's root element is <mujoco> (MuJoCo's MJCF), not <robot> (a .urdf or .xacro file
    never is; an unreadable file is not, and its reader says why)."""
    if Path(path).suffix.lower() in (".urdf", XACRO_SUFFIX):
        return False
    start = read_start(path, 1 << 16)
    return start is not None and _MJCF_ROOT.match(start) is not None


def load_any_model(path, *, name: str | None = None, max_links: int = MAX_LINKS,
                   max_bytes: int = MAX_FILE_BYTES, exact_geometry: bool = False, frames=None,
                   **urdf_options) -> ChainModel:
    """The model a file describes, whichever of the four kinds it is (module doc); `frames`
    (names) selects the frames generated (chain.select_frames) instead of the file's default."""
    model = _load(path, name=name, max_links=max_links, max_bytes=max_bytes, exact_geometry=exact_geometry,
                  **urdf_options)
    return model if frames is None else select_frames(model, frames)


def _load(path, *, name, max_links, max_bytes, exact_geometry, **urdf_options) -> ChainModel:
    path = resolve(str(path), Path())
    if not path.exists():
        raise ModelError(f"model file {str(path)!r} does not exist{erd_hint(path)}")
    text = None if path.suffix.lower() in URDF_SUFFIXES else read_text(path, max_bytes=max_bytes)
    if (text is None or text.lstrip().startswith("<")) and is_mjcf(path):
        mjcf_options = {k: v for k, v in urdf_options.items() if k != "gravity"}
        if mjcf_options or exact_geometry:
            given = sorted(mjcf_options) + ["exact_geometry"] * exact_geometry
            raise ModelError(f"{', '.join(given)} only apply to URDF files and overlays, and {path} is an MJCF file")
        return load_mjcf(path, name=name, gravity=urdf_options.get("gravity"), max_links=max_links,
                         max_bytes=max_bytes)
    if text is None or text.lstrip().startswith("<"):
        return load_urdf(path, name=name, max_links=max_links, max_bytes=max_bytes,
                         exact_geometry=exact_geometry, **urdf_options)
    data = parse_toml(text, path)
    if urdf_options and "urdf" not in data:
        raise ModelError(f"{', '.join(sorted(urdf_options))} only apply to URDF files and overlays, "
                         f"and {path} is neither")
    if "urdf" in data:
        if urdf_options:
            raise ModelError(f"{path} is an overlay: set {', '.join(sorted(urdf_options))} in it, not as options")
        return overlay_from_parsed(data, path, name=name, exact_geometry=exact_geometry,
                                   max_links=max_links, max_bytes=max_bytes)
    if "convention" in data or "joint" in data:        # [[joint]] rows without a convention: ask for it
        model = dataclasses.replace(dh_from_parsed(data, path, exact_geometry=exact_geometry, max_links=max_links),
                                    source_sha256=hashlib.sha256(text.encode()).hexdigest())
    elif exact_geometry:
        raise ModelError(f"exact geometry applies to URDF, overlay and DH files, and {path} is a "
                         "planar model, whose geometry has no angles to snap")
    else:
        model = load_planar(path, max_links=max_links, max_bytes=max_bytes)
    if name is None:
        return model
    return dataclasses.replace(model, name=check_c_identifier(name))
