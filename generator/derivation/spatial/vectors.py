"""3-vectors and symmetric 3 x 3 tensors of tape expressions (tuples), for the chain's recursions."""
from __future__ import annotations

import sympy as sp

ZERO = (0, 0, 0)
Z = (0, 0, 1)


def mul(a, b):
    """a b, with the products by an exact 0 (most of a sparse vector's) skipped: sympy
    spends as long multiplying by 0 as by a symbol, and that dominated derivation time."""
    if a == 0 or b == 0:
        return sp.S.Zero
    return a * b


def total(*terms):
    """The sum of the non-zero terms."""
    terms = [t for t in terms if t != 0]
    if len(terms) < 2:
        return terms[0] if terms else sp.S.Zero
    return sp.Add(*terms)


def cross(a, b):
    return (total(mul(a[1], b[2]), -mul(a[2], b[1])), total(mul(a[2], b[0]), -mul(a[0], b[2])),
            total(mul(a[0], b[1]), -mul(a[1], b[0])))


def dot(a, b):
    return total(mul(a[0], b[0]), mul(a[1], b[1]), mul(a[2], b[2]))


def add(*vectors):
    return tuple(total(*(v[k] for v in vectors)) for k in range(3))


def scale(s, v):
    return tuple(mul(s, x) for x in v)


def symmetric_times(S, v):
    xx, xy, xz, yy, yz, zz = S
    return (total(mul(xx, v[0]), mul(xy, v[1]), mul(xz, v[2])),
            total(mul(xy, v[0]), mul(yy, v[1]), mul(yz, v[2])),
            total(mul(xz, v[0]), mul(yz, v[1]), mul(zz, v[2])))


# Spatial vectors: pairs of 3-tuples, (angular, linear) for motions, (moment, force) for forces.

def spatial_dot(m, f):
    return dot(m[0], f[0]) + dot(m[1], f[1])


def cross_motion(m1, m2):
    (w1, v1), (w2, v2) = m1, m2
    return cross(w1, w2), add(cross(w1, v2), cross(v1, w2))


def inertia_times(Y, m):
    """Y m for a spatial inertia Y = (mass, first moment h, inertia I about the origin)."""
    M, h, I = Y
    w, v = m
    return add(symmetric_times(I, w), cross(h, v)), add(scale(M, v), cross(w, h))
