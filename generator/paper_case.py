"""The paper's numerical case, defined once (shared/paper.md): n = 7 uniform rods of 1 m
and 2 kg from rest, tau_i(t) = 20 sin(2 pi 1 t) N m on every joint (the paper gives no
frequency: 1 Hz here), classical RK4 with h = 1 ms for 1 s, the torque evaluated at each
stage time. compare, selftest, reference_data, the command line's defaults, the harness
template (templates/sim.c.j2, through the render context), the benchmark and the tests all
take it from here."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PaperCase:
    amplitude: float = 20.0      # N m, on every joint
    frequency: float = 1.0       # Hz
    duration: float = 1.0        # s
    step: float = 1e-3           # s, the RK4 step
    n: int = 7                   # links of the paper's arm

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.step))

    def torque_at(self, t: float) -> float:
        """The torque law, tau_i(t) = A sin(2 pi f t), N m (the same on every joint)."""
        return self.amplitude * math.sin(2.0 * math.pi * self.frequency * t)

    def torque(self, n: int | None = None):
        """torque(t, q, qd) -> tau for n joints (default the case's n), the engines' callback."""
        joints = self.n if n is None else n
        return lambda t, q, qd: np.full(joints, self.torque_at(t))

    def describe(self) -> str:
        return (f"tau = {self.amplitude:g} sin(2 pi {self.frequency:g} t) N m, RK4 h = {self.step:g} s "
                f"for {self.duration:g} s ({self.steps} steps), from rest")


PAPER = PaperCase()
