"""Progress of the commands that take seconds, on stderr: a line per phase and, for a loop of
known length, a bar.

The command line configures it once (``configure``): ``--progress auto`` (the default) shows
it only when stderr is a terminal, so tests, pipes and CI logs stay clean; ``always`` and
``never`` force it either way, and so does the environment variable ROBOT_CODEGEN_PROGRESS
(same values) when the option is not given. Library callers (the Python API) hear nothing
unless they call ``configure`` themselves. On a terminal a bar is rewritten in place; forced
onto a file it prints a line at most every THROTTLE seconds, and the last.
"""
from __future__ import annotations

import math
import os
import sys
import time

MODES = ("auto", "always", "never")
ENVIRONMENT = "ROBOT_CODEGEN_PROGRESS"
THROTTLE = 1.0          # s between a bar's lines when stderr is not a terminal
REDRAW = 0.1            # s between a bar's redraws on a terminal
WIDTH = 24              # characters of a bar

_state = {"on": False, "tty": False, "stream": None, "start": 0.0, "prefix": "robot-codegen", "bar": False}


def configure(mode: str | None = None, stream=None, prefix: str = "robot-codegen") -> bool:
    """Switch progress on or off for this process (mode None: the environment variable's, else
    auto); returns whether it is on. ValueError for a mode not in MODES."""
    mode = mode or os.environ.get(ENVIRONMENT, "").strip().lower() or "auto"
    if mode not in MODES:
        raise ValueError(f"progress must be one of {', '.join(MODES)} (--progress or {ENVIRONMENT}), got {mode!r}")
    stream = stream or sys.stderr
    tty = bool(getattr(stream, "isatty", lambda: False)())
    _state.update(on=mode == "always" or (mode == "auto" and tty), tty=tty, stream=stream,
                  start=time.perf_counter(), prefix=prefix, bar=False)
    return _state["on"]


def _write(text: str, end: str = "\n"):
    stream = _state["stream"]
    if _state["bar"]:                # a phase line below a bar left unfinished
        stream.write("\n")
        _state["bar"] = False
    stream.write(text + end)
    stream.flush()


def _stamp() -> str:
    return f"{_state['prefix']}: [{time.perf_counter() - _state['start']:6.1f} s]"


def phase(message: str):
    """One line: what the command starts doing now."""
    if _state["on"]:
        _write(f"{_stamp()} {message}")


class Task:
    """A loop of `total` steps: update(done, note) after each; finish(note) ends the bar at the
    step reached, for a loop that may stop early (an optimiser that converged)."""

    def __init__(self, what: str, total: int):
        self.what, self.total = what, max(int(total), 1)
        self.done, self.ended, self._drawn = 0, False, -math.inf

    def update(self, done: int, note: str = ""):
        self.done = done
        if done >= self.total:
            self._draw(note, end=True)
        elif time.perf_counter() - self._drawn >= (REDRAW if _state["tty"] else THROTTLE):
            self._draw(note, end=False)

    def finish(self, note: str = ""):
        self._draw(note, end=True)

    def _draw(self, note: str, end: bool):
        if not _state["on"] or self.ended:
            return
        self.ended, self._drawn = end, time.perf_counter()
        filled = WIDTH * min(self.done, self.total) // self.total
        text = (f"{_stamp()} {self.what} [{'#' * filled}{'.' * (WIDTH - filled)}] {self.done}/{self.total}"
                + (f" {note}" if note else ""))
        if _state["tty"]:
            stream = _state["stream"]
            stream.write("\r" + text + "\x1b[K" + ("\n" if end else ""))
            stream.flush()
            _state["bar"] = not end
        else:
            _write(text)
