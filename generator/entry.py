"""The console scripts' entry point (robot-codegen, planar-codegen, python -m generator).

Ctrl-C is handled here, before generator.cli and its heavy imports (sympy, jinja2, numpy)
load: during those imports and during the interpreter's shutdown there is no Python code of
ours to catch a KeyboardInterrupt, so a traceback (or nothing at all) would be printed. In
those two windows SIGINT prints the one line and exits 130 at once; while a command runs it
raises KeyboardInterrupt as usual, for cli.main to clean up and report.
"""
import atexit
import os
import signal
import sys

from .errors import EXIT_INTERRUPTED, PROG


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):    # a closed or broken stream: nothing more to keep
            pass


def _interrupted(signum, frame):
    _flush()                             # what a finished command printed is kept
    os.write(2, f"{PROG}: interrupted\n".encode())
    os._exit(EXIT_INTERRUPTED)


def main(argv=None):
    """Run the command and end the process with its exit status (never returns)."""
    signal.signal(signal.SIGINT, _interrupted)
    from .cli import main as cli_main
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        status = cli_main(argv)
    finally:
        signal.signal(signal.SIGINT, _interrupted)
    # The interpreter's own shutdown gives SIGINT its default action back before the process
    # ends, and a Ctrl-C then kills it without a word: finish here instead, with the exit
    # functions run and the streams flushed.
    atexit._run_exitfuncs()
    _flush()
    os._exit(status)
