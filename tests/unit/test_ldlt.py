"""LDL^T on the tape (generator/derivation/ldlt.py) against numpy on random SPD matrices:
the factors rebuild H, the pivots are numpy's Cholesky diagonal squared (and the ratios of
leading minors, so an indefinite H shows a pivot <= 0), solve and inverse are numpy's."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from generator.derivation.ldlt import inverse_factored, ldlt_factor, ldlt_solve
from generator.derivation.tape import Tape
from generator.derivation.tree import factor_fill
from generator.emission.c_printer import operation_counts


def symmetric_symbols(n):
    h = {(i, j): sp.Symbol(f"h{i}{j}", real=True) for i in range(n) for j in range(i + 1)}
    return [[h[max(i, j), min(i, j)] for j in range(n)] for i in range(n)], h


def evaluate(tape, outputs, values):
    """The tape's program for `outputs`, run in floats (the order program_for gives)."""
    env = dict(values)
    for a in tape.program_for(outputs):
        env[a.target] = float(a.value.xreplace(env))
    return [float(sp.sympify(e).xreplace(env)) for e in outputs]


def random_spd(n, seed):
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((n, n))
    return M @ M.T + 0.1 * np.eye(n)


def numeric(H, h, n):
    return {h[i, j]: H[i, j] for i in range(n) for j in range(i + 1)}


@pytest.mark.parametrize("n, seed", [(1, 0), (2, 1), (3, 2), (5, 3)])
def test_factors_solve_and_inverse_equal_numpy(n, seed):
    Hs, h = symmetric_symbols(n)
    b = sp.symbols(f"b0:{n}", real=True)
    tape = Tape()
    f = ldlt_factor(tape, Hs)
    x, pivots = ldlt_solve(tape, Hs, b)
    Hinv = inverse_factored(tape, f)
    H = random_spd(n, seed)
    rhs = np.random.default_rng(seed + 100).standard_normal(n)
    values = {**numeric(H, h, n), **dict(zip(b, rhs))}

    D = np.array(evaluate(tape, f.D, values))
    L = np.eye(n)
    for i in range(n):
        for j in range(i):
            L[i, j] = evaluate(tape, [f.L[i][j]], values)[0]
    np.testing.assert_allclose(L @ np.diag(D) @ L.T, H, rtol=1e-12, atol=1e-12)
    chol = np.linalg.cholesky(H)
    np.testing.assert_allclose(D, np.diag(chol) ** 2, rtol=1e-12)
    np.testing.assert_allclose(L, chol / np.diag(chol), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(evaluate(tape, f.Dinv, values), 1 / D, rtol=1e-12)
    assert evaluate(tape, pivots, values) == list(D)       # the same pivots, the same names

    np.testing.assert_allclose(evaluate(tape, x, values), np.linalg.solve(H, rhs), rtol=1e-10, atol=1e-12)
    inverse = np.array([evaluate(tape, row, values) for row in Hinv])
    np.testing.assert_allclose(inverse, np.linalg.inv(H), rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(inverse, inverse.T)


def test_pivots_are_ratios_of_leading_minors_and_show_an_indefinite_matrix():
    n = 4
    Hs, h = symmetric_symbols(n)
    tape = Tape()
    f = ldlt_factor(tape, Hs)
    H = random_spd(n, 7)
    minors = [1.0] + [np.linalg.det(H[:k, :k]) for k in range(1, n + 1)]
    np.testing.assert_allclose(evaluate(tape, f.D, numeric(H, h, n)),
                               [minors[k + 1] / minors[k] for k in range(n)], rtol=1e-10)
    # eigenvalues (-1, 1, 2, 3) in a random basis: not positive definite, so some pivot is <= 0
    Q, _ = np.linalg.qr(np.random.default_rng(8).standard_normal((n, n)))
    indefinite = Q @ np.diag([-1.0, 1.0, 2.0, 3.0]) @ Q.T
    assert min(evaluate(tape, f.D, numeric(indefinite, h, n))) <= 0


def test_one_division_per_pivot():
    n = 4
    Hs, _ = symmetric_symbols(n)
    tape = Tape()
    f = ldlt_factor(tape, Hs)
    divisions = [a for a in tape.program_for(f.D + f.Dinv + [e for row in f.L for e in row if e is not None])
                 if any(p.exp.is_negative for p in a.value.atoms(sp.Pow))]
    assert [a.target for a in divisions] == list(f.Dinv)


# depth-first trees (parents[i] < i, -1 the base): a fork at the base, a body with three
# children, two roots
TREE_PARENTS = [(-1, -1), (-1, 0, 0), (-1, 0, 1, 1, 1, 4, -1, 6)]


def supports(parents, i, j):
    """Whether one of i, j supports the other (H_ij may be non-zero)."""
    def up(k):
        while k >= 0:
            yield k
            k = parents[k]
    return i in up(j) or j in up(i)


def tree_spd(parents, seed):
    """A random SPD matrix with the tree's sparsity: H = J^T J for a J whose row k touches
    only k's support (as a tree's Jacobians do), plus a little diagonal."""
    n = len(parents)
    rng = np.random.default_rng(seed)
    J = np.zeros((3 * n, n))
    for k in range(n):
        for j in range(n):
            if supports(parents, j, k) and j <= k:
                J[3 * k:3 * k + 3, j] = rng.standard_normal(3)
    return J.T @ J + 0.1 * np.eye(n)


@pytest.mark.parametrize("parents", TREE_PARENTS)
def test_tree_factors_have_no_fill_in_and_solve_and_invert_as_numpy(parents):
    """H = L^T D L with L non-zero only at (i, ancestor of i): the tree's own pattern (no
    fill-in, where the dense L D L^T of a branched H fills in), L D L^T's pivots for the reversed
    order, and solve and inverse numpy's."""
    n = len(parents)
    h = {(i, j): sp.Symbol(f"h{i}{j}", real=True) for i in range(n) for j in range(i + 1)
         if supports(parents, i, j)}
    Hs = [[h.get((max(i, j), min(i, j)), sp.S.Zero) for j in range(n)] for i in range(n)]
    b = sp.symbols(f"b0:{n}", real=True)
    tape = Tape()
    f = ldlt_factor(tape, Hs, parents)
    x, pivots = ldlt_solve(tape, Hs, b, parents)
    Hinv = inverse_factored(tape, f)
    H = tree_spd(parents, 5)
    assert all(H[i, j] == 0 for i in range(n) for j in range(n) if not supports(parents, i, j))
    rhs = np.random.default_rng(6).standard_normal(n)
    values = {**{s: H[i, j] for (i, j), s in h.items()}, **dict(zip(b, rhs))}

    D = np.array(evaluate(tape, f.D, values))
    L = np.eye(n)
    for i in range(n):
        for j in range(i):
            if f.L[i][j] is None:
                assert not supports(parents, i, j)
            else:
                L[i, j] = evaluate(tape, [f.L[i][j]], values)[0]
    np.testing.assert_allclose(L.T @ np.diag(D) @ L, H, rtol=1e-12, atol=1e-12)
    # the same as a dense L D L^T of H with its rows and columns reversed
    chol = np.linalg.cholesky(H[::-1, ::-1])
    np.testing.assert_allclose(D, (np.diag(chol) ** 2)[::-1], rtol=1e-12)
    assert evaluate(tape, pivots, values) == list(D)
    np.testing.assert_allclose(evaluate(tape, f.Dinv, values), 1 / D, rtol=1e-12)
    np.testing.assert_allclose(evaluate(tape, x, values), np.linalg.solve(H, rhs), rtol=1e-10, atol=1e-12)
    inverse = np.array([evaluate(tape, row, values) for row in Hinv])
    np.testing.assert_allclose(inverse, np.linalg.inv(H), rtol=1e-10, atol=1e-12)


def test_serial_parents_give_the_dense_factorisation():
    """A serial chain's parents, or none, give today's L D L^T, statement for statement."""
    n = 4
    Hs, _ = symmetric_symbols(n)
    a, b = Tape(), Tape()
    ldlt_solve(a, Hs, sp.symbols(f"b0:{n}"), tuple(range(-1, n - 1)))
    ldlt_solve(b, Hs, sp.symbols(f"b0:{n}"))
    assert [(s.target, s.value) for s in a._assignments] == [(s.target, s.value) for s in b._assignments]
    assert ldlt_factor(a, Hs, (-1, 0, 1, 2)).parents is None


@pytest.mark.parametrize("parents", [(-1, 0, 1, 2, 3), *TREE_PARENTS,
                                     (-1, 0, 1, 2, 3, 4, 5, 6, 7, 5, 9, 10, 5, 12, 13, 5, 15, 16)])
def test_factor_fill_is_the_factorisations_multiply_adds(parents):
    """tree.factor_fill, which auto's choice of forward dynamics reads, counts the additions of
    the factorisation on the tape (one per multiply-add L_ki W_kj), dense for a serial chain
    ((n - 1) n (n + 1) / 6) and the tree form otherwise (the last: a floating base's six
    coordinates carrying four three-joint legs, Solo12's velocity tree)."""
    n = len(parents)
    H = [[sp.Symbol(f"h{min(i, j)}_{max(i, j)}", real=True) for j in range(n)] for i in range(n)]
    tape = Tape()
    f = ldlt_factor(tape, H, parents)
    adds = sum(operation_counts(a.value).get("add", 0)
               for a in tape.program_for([x for row in f.L for x in row if x is not None] + list(f.D)))
    assert factor_fill(parents) == adds
    if parents == tuple(range(-1, n - 1)):
        assert adds == (n - 1) * n * (n + 1) // 6
