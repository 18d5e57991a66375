"""Contact frames fixed at generation: `--contacts NAME[:3d|6d],...` (or an overlay's
`contacts = [...]`) read against the frames a loader keeps (ChainModel.frames: every link of
the file merged into a body, the bodies themselves included; links fixed to the world are not
frames a contact can hold).

A contact is a point (3d, the default: the frame origin's linear acceleration, world axes) or
a weld (6d: its angular acceleration too), in the order given; contact_dynamics and
contact_impulse (derivation/spatial/contact.py) take a run-time mask of them.
"""
from __future__ import annotations

import difflib
import math
from .chain import Contact, Frame
from .planar import ModelError

DIMENSIONS = {"3d": 3, "6d": 6}


def parse_contacts(text) -> tuple[tuple[str, int], ...]:
    """((name, dimension), ...) of "NAME[:3d|6d],..." (or a list of such items)."""
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for item in items:
        if not isinstance(item, str) or not item.strip():
            raise ModelError(f"a contact is NAME or NAME:3d or NAME:6d, got {item!r}")
        name, _, kind = item.strip().partition(":")
        if kind and kind.lower() not in DIMENSIONS:
            raise ModelError(f"contact '{name}': its kind is 3d or 6d, got '{kind}'")
        out.append((name, DIMENSIONS[kind.lower()] if kind else 3))
    names = [n for n, _ in out]
    for name in names:
        if names.count(name) > 1:
            raise ModelError(f"contact '{name}' is given twice")
    return tuple(out)


def contact_gain(value) -> float:
    """Baumgarte's velocity gain Kd (1/s): a finite number >= 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ModelError(f"the contact damping is a number >= 0 (1/s), got {value!r}")
    return float(value)


def resolve_contacts(specs, frames: tuple[Frame, ...]) -> tuple[Contact, ...]:
    """The Contacts of `specs` ((name, dimension), ...) on `frames`; an unknown name (or one
    fixed to the world) is refused with the nearest frame's name."""
    movable = {f.name: f for f in frames if f.body >= 0}
    contacts = []
    for name, dimension in specs:
        if name not in movable:
            close = difflib.get_close_matches(name, sorted(movable), n=1)
            why = "is fixed to the world" if name in {f.name for f in frames} else "is not a frame of the model"
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ModelError(f"contact '{name}' {why}{hint}")
        contacts.append(Contact(frame=movable[name], dimension=dimension))
    return tuple(contacts)
