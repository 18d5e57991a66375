"""How to install an optional part of the package (pyproject.toml's extras), worded for
where this copy of it runs from.

In a source checkout (generator/ beside the project's pyproject.toml and Makefile, the
editable install `make` makes) the make target that installs the extra, or `pip install -e`
of the checkout, is the advice; an installed wheel has neither, and is told
`pip install "robot-dynamics-codegen[extra]"`.
"""
from __future__ import annotations

from pathlib import Path
from .paths import CHECKOUT

DISTRIBUTION = "robot-dynamics-codegen"


def source_checkout() -> Path | None:
    """The checkout this package is imported from, or None for an installed copy."""
    root = CHECKOUT
    try:
        ours = f'name = "{DISTRIBUTION}"' in (root / "pyproject.toml").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return None
    return root if ours and (root / "Makefile").is_file() else None


def install_advice(extra: str, make_target: str | None = None) -> str:
    """The advice "install with ...": the pip command for `extra`, and in a checkout the
    make target that installs it too."""
    root = source_checkout()
    if root is None:
        return f"install with pip install \"{DISTRIBUTION}[{extra}]\""
    advice = f"install with pip install -e \".[{extra}]\" in {root}"
    return f"{advice} (make {make_target} does)" if make_target else advice
