"""The errors a user can fix, and how the command line ends: one module that every layer
imports (and that imports nothing of the generator's, nor anything heavy: the entry point
reads it before the CLI loads). A UsageError or ModelError is reported as one sentence with
exit status 2."""
import os
import sys

EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 1, 2, 130
ALIASES = ("robot-codegen", "planar-codegen")
# The name messages start with: the console script's, or the current one's for python -m generator.
PROG = os.path.basename(sys.argv[0]) if os.path.basename(sys.argv[0]) in ALIASES else ALIASES[0]


class ModelError(ValueError):
    """A model that cannot be used; the message says what is wrong and how to fix it."""


class UsageError(Exception):
    """Input the user can fix; reported as one sentence with exit status 2."""
