"""Where model files are: plain paths and example-robot-data.

A model path, on the command line (``--model``, ``make MODEL=``), in the Python API or in an
overlay file (``urdf = "..."``), is either

* ``erd:<path>``: a file inside the robots directory of the example-robot-data package
  (PyPI ``example-robot-data``, a cmeel wheel, part of the [test] extra), e.g.
  ``erd:panda_description/urdf/panda.urdf``; or
* a plain path, absolute or relative to the directory of the file that names it (the
  current directory on the command line).
"""
from __future__ import annotations

from pathlib import Path

from ..extras import install_advice
from .planar import ModelError

ERD_PREFIX = "erd:"
_ERD_ROBOTS = "cmeel.prefix/share/example-robot-data/robots"


def erd_robots_dir() -> Path:
    """The installed example-robot-data robots directory (a ModelError if it is missing)."""
    from importlib.metadata import PackageNotFoundError, distribution
    try:
        robots = Path(distribution("example-robot-data").locate_file(_ERD_ROBOTS))
    except PackageNotFoundError:
        raise ModelError("erd: paths need example-robot-data, which is not installed: "
                         f"{install_advice('robots', 'robots')}") from None
    if not robots.is_dir():
        raise ModelError(f"example-robot-data is installed but has no robots directory at {robots}")
    return robots


def erd_path(relative: str) -> Path:
    """A file inside example-robot-data's robots directory, e.g. "ur_description/urdf/ur5_robot.urdf"."""
    return erd_robots_dir() / relative


def erd_hint(path) -> str:
    """For a model file that does not exist: the erd: paths of example-robot-data files of that
    name ("" when there are none, or example-robot-data is not installed)."""
    try:
        robots = erd_robots_dir()
    except ModelError:
        return ""
    found = sorted(p.relative_to(robots).as_posix() for p in robots.rglob(Path(path).name))
    if not found:
        return ""
    return f"; example-robot-data has {' or '.join(ERD_PREFIX + f for f in found[:3])}"


def where_robots_are() -> str:
    """What `make robots` prints: the directory and how to name a file in it."""
    robots = erd_robots_dir()
    return (f"example-robot-data's robots are in {robots}\n"
            f"name a file in it {ERD_PREFIX}<path below that directory>, e.g. "
            f"--model {ERD_PREFIX}ur_description/urdf/ur5_robot.urdf "
            f"(make MODEL={ERD_PREFIX}ur_description/urdf/ur5_robot.urdf TIP=tool0)")


def resolve(text: str, relative_to: Path) -> Path:
    """A path as written in a model file found in directory `relative_to` (module doc)."""
    if text.startswith(ERD_PREFIX):
        return erd_path(text[len(ERD_PREFIX):])
    path = Path(text).expanduser()
    return path if path.is_absolute() else relative_to / path
