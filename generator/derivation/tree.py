"""The topology of a kinematic tree from its parent array, for the recursions and the LDL^T.

Featherstone's numbering: parents[i] = lambda(i) < i is the body joint i hangs on, -1 the
(fixed) base; a serial chain is lambda(i) = i - 1. Every body's ancestors come before it, so
a pass in index order visits parents before children (base to leaves) and one in reverse
order children before parents (leaves to base). The support of i is i and its ancestors.

A joint of several degrees of freedom is, for the joint-space matrices (H, its LDL^T), a
serial run of single ones: dof_parents expands the parent array to the velocity coordinates
(Pinocchio's parents_fromRow), a chain of 1-DOF joints keeping its own.
"""
from __future__ import annotations


def is_serial(parents) -> bool:
    return all(p == i - 1 for i, p in enumerate(parents))


def dof_parents(parents, idx_v, nv: int) -> tuple[int, ...]:
    """The parent array of the velocity coordinates: joint i's first coordinate idx_v[i] hangs
    on the last coordinate of joint parents[i] (-1 the base), each further one on the one
    before it; nv the number of coordinates."""
    ends = tuple(idx_v[1:]) + (nv,)
    out = []
    for i, (start, end) in enumerate(zip(idx_v, ends)):
        out.append(ends[parents[i]] - 1 if parents[i] >= 0 else -1)
        out += range(start, end - 1)
    return tuple(out)


def factor_fill(parents) -> int:
    """The multiply-adds of the LDL^T of a matrix with the sparsity of this tree (ldlt.py): one
    per joint k and pair (i, j) of k's ancestors with j supporting i, sum a_k (a_k + 1) / 2 for
    a_k ancestors of k; (n - 1) n (n + 1) / 6 for a serial chain of n, far less for a tree of
    short branches (its cost follows the depth, not n^3)."""
    return sum(a * (a + 1) // 2 for a in (len(ancestors(parents, k)) for k in range(len(parents))))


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


def subtree_ends(parents) -> tuple[int, ...]:
    """end[i]: one past body i's last descendant (i + 1 for a leaf); i's subtree lies in
    i .. end[i] - 1 (is all of it in a depth-first numbering)."""
    end = list(range(1, len(parents) + 1))
    for i in reversed(range(len(parents))):
        if parents[i] >= 0:
            end[parents[i]] = max(end[parents[i]], end[i])
    return tuple(end)


def blocks(parents) -> tuple[tuple[int, int], ...]:
    """The bodies as disjoint runs (first, end) in index order, each holding whole trees of
    the forest (one per root: its subtree; overlapping ones merged): bodies in different runs
    share no ancestor, so the joint-space matrices' entries between them are zero."""
    end, out = subtree_ends(parents), []
    for i, p in enumerate(parents):
        if p < 0 and out and i < out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], end[i]))
        elif p < 0:
            out.append((i, end[i]))
    return tuple(out)


def subtree(parents, i: int) -> tuple[int, ...]:
    """Body i and its descendants, in increasing order (i first)."""
    inside = {i}
    for k in range(i + 1, len(parents)):
        if parents[k] in inside:
            inside.add(k)
    return tuple(sorted(inside))
