"""derivation/tree.py subtree_ends and blocks (the column ranges of the tree tail,
templates/kernels.j2 forward_dynamics_tree_tail) against their definition by ancestors and
subtrees, on random parent arrays (parents[i] < i, not necessarily depth-first, several roots)."""
from __future__ import annotations

import numpy as np

from generator.derivation.tree import ancestors, blocks, subtree, subtree_ends


def random_parents(rng, n):
    return tuple(int(rng.integers(-1, i)) if i else -1 for i in range(n))


def test_blocks_tile_the_bodies_and_hold_every_relative():
    rng = np.random.default_rng(3)
    for n in (1, 2, 5, 13, 30):
        for _ in range(20):
            parents = random_parents(rng, n)
            end, runs = subtree_ends(parents), blocks(parents)
            assert [i for first, last in runs for i in range(first, last)] == list(range(n))
            block = {i: run for run in runs for i in range(*run)}
            for i in range(n):
                assert end[i] == max(subtree(parents, i)) + 1
                support = {i, *ancestors(parents, i)}
                # bodies sharing an ancestor (or being one) with i: the nonzero columns of the tail's rows
                for j in range(n):
                    if {j, *ancestors(parents, j)} & support:
                        assert block[j] == block[i]
