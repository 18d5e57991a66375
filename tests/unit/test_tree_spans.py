"""derivation/tree.py spans (the column ranges of the tree tail, templates/kernels.j2
forward_dynamics_tree_tail) against their definition by ancestors and subtrees, on random
parent arrays (parents[i] < i, not necessarily depth-first, several roots)."""
from __future__ import annotations

import numpy as np

from generator.derivation.tree import ancestors, spans, subtree


def random_parents(rng, n):
    return tuple(int(rng.integers(-1, i)) if i else -1 for i in range(n))


def test_spans_hold_the_support_and_subtree_and_every_relative():
    rng = np.random.default_rng(3)
    for n in (1, 2, 5, 13, 30):
        for _ in range(20):
            parents = random_parents(rng, n)
            top, end = spans(parents)
            for i in range(n):
                support = (i, *ancestors(parents, i))
                assert top[i] == min(support) and parents[top[i]] < 0
                assert end[i] == max(subtree(parents, i)) + 1
                # bodies sharing an ancestor (or being one) with i: the tail's X and H^-1 rows
                related = [j for j in range(n) if set((j, *ancestors(parents, j))) & set(support)]
                assert top[i] <= min(related) and max(related) < end[top[i]]
