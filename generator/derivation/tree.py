"""The topology of a kinematic tree from its parent array, for the recursions and the LDL^T.

Featherstone's numbering: parents[i] = lambda(i) < i is the body joint i hangs on, -1 the
(fixed) base; a serial chain is lambda(i) = i - 1. Every body's ancestors come before it, so
a pass in index order visits parents before children (base to leaves) and one in reverse
order children before parents (leaves to base). The support of i is i and its ancestors.

A joint with nv_i > 1 degrees of freedom (spherical, free) is, for the joint-space matrices,
a chain of nv_i entries: dof_parents gives the parent array of the entries of v, on which
H has the same branch-induced sparsity (H's block of two joints is dense when one supports
the other) and its tree L^T D L no fill-in.
"""
from __future__ import annotations


def is_serial(parents) -> bool:
    return all(p == i - 1 for i, p in enumerate(parents))


def dof_parents(parents, sizes) -> tuple[int, ...]:
    """The parent array of the entries of v: joint i's sizes[i] entries in a chain, the first
    on the last entry of joint parents[i] (-1 the base). All sizes 1: parents itself."""
    last, out = [], []
    for p, size in zip(parents, sizes):
        first = len(out)
        out += [last[p] if p >= 0 else -1] + list(range(first, first + size - 1))
        last.append(first + size - 1)
    return tuple(out)


def children(parents, i: int) -> tuple[int, ...]:
    """The bodies hanging on body i (on the base for i = -1), in increasing order."""
    return tuple(k for k, p in enumerate(parents) if p == i)


def ancestors(parents, i: int) -> tuple[int, ...]:
    """Body i's proper ancestors, nearest first (its support without i, toward the base)."""
    out = []
    i = parents[i]
    while i >= 0:
        out.append(i)
        i = parents[i]
    return tuple(out)


def subtree(parents, i: int) -> tuple[int, ...]:
    """Body i and its descendants, in increasing order (i first)."""
    inside = {i}
    for k in range(i + 1, len(parents)):
        if parents[k] in inside:
            inside.add(k)
    return tuple(sorted(inside))
