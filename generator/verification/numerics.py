"""The one relative-error measure of the project (compare, the reference data, the tests)."""
from __future__ import annotations

import math

import numpy as np


def relative_error(a, b, floor: float = 1.0, norm: float = 2) -> float:
    """||a - b|| / max(||b||, floor): the error of `a` against the reference `b`, judged
    against `floor` where b is small. norm is 2 (norm-wise, the tests') or math.inf (the
    largest entry: compare's per-state errors and the stored data). With floor 0 it is
    purely relative: 0 if a == b, inf if b == 0 != a or a is not finite."""
    a, b = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"shape mismatch: {a.shape} vs {b.shape}")
    if not np.all(np.isfinite(a)):
        return math.inf
    diff = float(np.linalg.norm(a - b, norm)) if a.size else 0.0
    denom = max(float(np.linalg.norm(b, norm)) if b.size else 0.0, float(floor))
    if denom == 0.0:
        return 0.0 if diff == 0.0 else math.inf
    return diff / denom
