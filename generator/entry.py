"""The console scripts' entry point (robot-codegen, planar-codegen, python -m generator).

Ctrl-C is handled here, before generator.cli and its heavy imports (sympy, jinja2, numpy)
load: during those imports and during the interpreter's shutdown there is no Python code of
ours to catch a KeyboardInterrupt, so a traceback (or nothing at all) would be printed. In
those two windows SIGINT prints the one line and exits 130 at once; while a command runs it
raises KeyboardInterrupt as usual, for cli.main to clean up and report.
"""
import os
import signal
import sys

EXIT_INTERRUPTED = 130
ALIASES = ("robot-codegen", "planar-codegen")
PROG = os.path.basename(sys.argv[0]) if os.path.basename(sys.argv[0]) in ALIASES else ALIASES[0]


def _interrupted(signum, frame):
    try:
        sys.stdout.flush()          # what a finished command printed is kept
    except Exception:               # (a closed or broken stdout: the line below still matters)
        pass
    os.write(2, f"{PROG}: interrupted\n".encode())
    os._exit(EXIT_INTERRUPTED)


def main(argv=None) -> int:
    signal.signal(signal.SIGINT, _interrupted)
    from .cli import main as cli_main
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return cli_main(argv)
    finally:
        signal.signal(signal.SIGINT, _interrupted)       # for the shutdown after the return
