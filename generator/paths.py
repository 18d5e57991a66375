"""Where the package's own files are, in a checkout and in an installed wheel alike: one
definition each, so moving a module never changes what it finds."""
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
CHECKOUT = PACKAGE.parent                      # the repository root, when run from a checkout
# links to the top-level templates/ and firmware/ in a checkout, copies in a wheel (package data)
TEMPLATES = PACKAGE / "templates"
FIRMWARE_SOURCES = PACKAGE / "firmware_sources"
