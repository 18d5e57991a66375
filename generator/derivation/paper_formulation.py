"""The paper's formulation, literally: the project's reference path.

Feng & Wang (2021) derive the dynamics of an n-link planar arm with the Uicker/Kahn
matrix form of Lagrange's equations, as presented by Fu, Gonzalez & Lee ("Robotics:
Control, Sensing, Vision and Intelligence", ch. 3). This module implements exactly that
construction -- 4x4 D-H transforms, the derivative operator Q, the U matrices, 4x4
pseudo-inertias and traces -- once, generic over the arithmetic backend, so the same code
runs symbolically (sympy) and numerically (numpy floats). It is deliberately *not* the
efficient way to compute the dynamics; it is the independent, paper-faithful check that
the generated code is measured against.

Model (paper eq. 6)
-------------------
n revolute joints about parallel z axes, D-H parameters alpha_i = 0, d_i = 0:

    T_(i-1,i) = [[c_i, -s_i, 0, a_i c_i],
                 [s_i,  c_i, 0, a_i s_i],
                 [0,    0,   1, 0      ],
                 [0,    0,   0, 1      ]],      c_i = cos q_i, s_i = sin q_i.

Frame i sits at the DISTAL end of link i (joint i+1 is at its origin). Link i's centre of
mass lies ``com_i`` from joint i along the link, i.e. at r_i = (x_c, 0, 0, 1) in frame i
with x_c = -(a_i - com_i); ``inertia_i`` is the moment of inertia about the centre of mass
(z axis).

The equations (paper eqs. 1-5, 10; FGL eqs. 3.2-24 to 3.2-29)
-------------------------------------------------------------
    Q      = [[0,-1,0,0],[1,0,0,0],[0,0,0,0],[0,0,0,0]]
    U_ij   = dT_0i/dq_j  = T_0,j-1 Q T_j-1,i                    (j <= i, else 0)
    U_ijk  = dU_ij/dq_k  = T_0,j-1 Q T_j-1,k-1 Q T_k-1,i         (i >= k >= j)
                         = T_0,k-1 Q T_k-1,j-1 Q T_j-1,i         (i >= j >= k), else 0
    D_ik   = sum_{j=max(i,k)}^n  tr(U_jk  J_j U_ji^T)      -- mass matrix H_ik
    D_ikm  = sum_{j=max(i,k,m)}^n tr(U_jkm J_j U_ji^T)     -- velocity coefficients
    D_i    = sum_{j=i}^n -m_j g U_ji r_j                    -- gravity, g = (gx,gy,gz,0)
    tau_i  = sum_k D_ik qdd_k + sum_k sum_m D_ikm qd_k qd_m + D_i

Pseudo-inertia. J_i = integral of r r^T dm over link i, in frame i. For a general planar
body only the polar second moment about the frame origin, J00 + J11, enters planar motion:
every U_ji has the same rotational block S R_0i (S the 2x2 skew matrix, which commutes with
planar rotations), so tr(U_jk J U_ji^T) sees the xy block of J only through
tr(R^T S^T S R J_xy) = J00 + J11, and J01 never appears. We therefore put the whole polar
moment in J00 = inertia_i + m_i x_c^2 (parallel-axis theorem), J11 = J01 = 0, with
J03 = J30 = m_i x_c and J33 = m_i. For a uniform rod (com = a/2, inertia = m a^2/12) this
is the paper's J_i = [[m a^2/3,0,0,-m a/2],[0,0,0,0],[0,0,0,0],[-m a/2,0,0,m]].

D_ikm is symmetric in k and m (U_jkm = U_jmk by the ordering rule) and equals the
Christoffel symbol of the first kind of H,

    D_ikm = Gamma_{i,km} = 1/2 (dH_ik/dq_m + dH_im/dq_k - dH_km/dq_i),

(expand dH/dq with U_jkm = dU_jk/dq_m: the tr(U_jk J U_jim^T) terms cancel pairwise), so
the *first* index is the equation (row) index and the Christoffel Coriolis matrix -- the
one with dH/dt - 2C skew-symmetric -- is C_ik = sum_m D_ikm qd_m (contracting the second
index instead gives the same matrix; contracting the first does not).

Where the printed paper is wrong (see shared/paper.md)
------------------------------------------------------
* Eq. (2) prints D_ik = sum tr(U_jk J_j U_jk^T), with U_jk twice: that "H" is not even
  symmetric. The correct term, used here, is tr(U_jk J_j U_ji^T).
* Eq. (10) prints products q_k qd_m in the velocity term; it must be qd_k qd_m.
* The gravity vector is printed as [0 0 -g 0], perpendicular to the plane of motion, which
  gives D_i = 0 identically. The project's default is g = (0, -9.81, 0).
* The printed D53 has m6 a5^2/3 where the true H_53 has m5 a5^2/3; the printed D42 repeats
  lines; the printed D263 is one of its 12 terms only.

Backends
--------
``backend="numpy"``: parameters and q are floats; H is an (n, n) ndarray, D3 an (n, n, n)
ndarray, G an (n,) ndarray. Cost is O(n^4) small 4x4 products; n = 15 takes well under a
second at one state.

``backend="sympy"``: parameters may be sympy Symbols, exact numbers or polynomial
expressions in symbols (a bare float is taken at its exact binary value, as
``sympy.Rational(x)``); q must be sympy symbols. Internally every scalar is a sparse
polynomial (sympy.polys.rings) in cos(q_i), sin(q_i) and the parameter symbols, which is
exact and orders of magnitude faster than sympy.Expr arithmetic; results are returned as
nested lists of *expanded* sympy expressions in cos(q_i), sin(q_i) -- no simplify, no
trigsimp, no sin^2 + cos^2 = 1 reduction (the trace formulation produces cos^2/sin^2
pairs that cancel only modulo that identity; the tests compare modulo it). Parameters
that are not polynomial in their symbols (e.g. sqrt(2), 1/m) fall back to an EX-domain
ring, slower but still exact.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import sympy as sp
from sympy.polys.rings import ring as _poly_ring

__all__ = [
    "paper_terms",
    "paper_terms_for_model",
    "paper_mass_matrix",
    "symbolic_parameters",
    "symbolic_link_parameters",
    "joint_symbols",
    "paper_coriolis",
    "paper_coriolis_matrix",
    "Q",
]

# The revolute-joint derivative operator (paper eq. 3, FGL eq. 3.2-14).
Q = ((0, -1, 0, 0),
     (1, 0, 0, 0),
     (0, 0, 0, 0),
     (0, 0, 0, 0))


# --------------------------------------------------------------------------------------
# Backends: scalar conversion, cos/sin, 4x4 products, tr(A B^T), output conversion.
# --------------------------------------------------------------------------------------

class _NumpyBackend:
    name = "numpy"

    def __init__(self, params: Sequence[Any]):
        pass

    def const(self, x):
        return float(x)

    def cos(self, q):
        return math.cos(float(q))

    def sin(self, q):
        return math.sin(float(q))

    def matrix(self, rows):
        return np.array(rows, dtype=float)

    def matmul(self, A, B):
        return A @ B

    def frob(self, A, B):
        """tr(A B^T) = sum_rc A_rc B_rc."""
        return float(np.vdot(A, B))

    def matvec(self, A, v):
        return A @ v

    def vec(self, values):
        return np.array(values, dtype=float)

    def dot(self, u, v):
        return float(np.dot(u, v))

    def zero(self):
        return 0.0

    def output(self, H, D3, G):
        return np.array(H, dtype=float), np.array(D3, dtype=float), np.array(G, dtype=float)


def _sym(x):
    """A parameter as a sympy object; a bare float is taken at its exact binary value."""
    if isinstance(x, (float, np.floating, sp.Float)):
        return sp.Rational(float(x))
    return sp.sympify(x)


class _SympyBackend:
    """Scalars are sparse polynomials over ZZ, QQ or EX in cos q_i, sin q_i and the symbols."""

    name = "sympy"

    def __init__(self, params: Sequence[Any], q: Sequence[Any]):
        params = [_sym(p) for p in params]
        q = [sp.sympify(qi) for qi in q]
        for qi in q:
            if not isinstance(qi, sp.Symbol):
                raise TypeError(f"backend 'sympy' needs q as sympy Symbols, got {qi!r}")
        trig = [f(qi) for qi in q for f in (sp.cos, sp.sin)]
        free = set()
        for p in params:
            free |= p.free_symbols
        if free & set(q):
            raise ValueError("model parameters must not depend on the joint angles")
        extra = sorted(free, key=lambda s: s.name)
        # Integer coefficients when the parameters allow (fastest: Python ints), else
        # rationals, else (parameters not polynomial in their symbols) sympy's EX domain.
        for gens, domain in ((trig + extra, sp.ZZ), (trig + extra, sp.QQ), (trig, sp.EX)):
            self.R, *_ = _poly_ring(gens, domain)
            try:
                for p in params:
                    self.R.from_expr(p)
                break
            except Exception:
                continue
        self._trig = {}
        for qi in q:
            self._trig[(qi, "c")] = self.R.from_expr(sp.cos(qi))
            self._trig[(qi, "s")] = self.R.from_expr(sp.sin(qi))

    def const(self, x):
        return x if isinstance(x, type(self.R.one)) else self.R.from_expr(_sym(x))

    def cos(self, q):
        return self._trig[(sp.sympify(q), "c")]

    def sin(self, q):
        return self._trig[(sp.sympify(q), "s")]

    def matrix(self, rows):
        return [[self.const(x) for x in row] for row in rows]

    def matmul(self, A, B):
        nr, ni, nc = len(A), len(B), len(B[0])
        zero = self.R.zero
        out = []
        for r in range(nr):
            Ar = A[r]
            row = []
            for c in range(nc):
                acc = zero
                for k in range(ni):
                    a = Ar[k]
                    if a:
                        b = B[k][c]
                        if b:
                            acc = acc + a * b
                row.append(acc)
            out.append(row)
        return out

    def frob(self, A, B):
        acc = self.R.zero
        for Ar, Br in zip(A, B):
            for a, b in zip(Ar, Br):
                if a and b:
                    acc = acc + a * b
        return acc

    def matvec(self, A, v):
        zero = self.R.zero
        out = []
        for Ar in A:
            acc = zero
            for a, x in zip(Ar, v):
                if a and x:
                    acc = acc + a * x
            out.append(acc)
        return out

    def vec(self, values):
        return [self.const(x) for x in values]

    def dot(self, u, v):
        acc = self.R.zero
        for a, b in zip(u, v):
            if a and b:
                acc = acc + a * b
        return acc

    def zero(self):
        return self.R.zero

    def output(self, H, D3, G):
        ex = lambda p: p.as_expr() if p is not None else None
        conv = lambda x: [conv(y) for y in x] if isinstance(x, list) else ex(x)
        return conv(H), conv(D3), conv(G)


def _make_backend(backend: str, params, q):
    if backend == "numpy":
        return _NumpyBackend(params)
    if backend == "sympy":
        return _SympyBackend(params, q)
    raise ValueError(f"backend must be 'sympy' or 'numpy', got {backend!r}")


# --------------------------------------------------------------------------------------
# The formulation, written once.
# --------------------------------------------------------------------------------------

class _PaperKinematics:
    """T_a,b, U_ij, U_ijk and J_j for one arm at one (symbolic or numeric) state.

    Indices follow the paper (1-based links/joints; frame 0 is the base). U's are built
    lazily and cached, so asking for H alone does not pay for the U_ijk.
    """

    def __init__(self, n, lengths, masses, coms, inertias, gravity, q, be):
        if not (len(lengths) == len(masses) == len(coms) == len(inertias) == len(q) == n):
            raise ValueError("lengths, masses, coms, inertias and q must each have n entries")
        if len(gravity) != 3:
            raise ValueError("gravity must have 3 components (gx, gy, gz)")
        self.n, self.be = n, be
        one, zero = be.const(1), be.const(0)
        self.Q = be.matrix(Q)
        self.m = [be.const(x) for x in masses]
        self.g = be.vec(list(gravity) + [0])                     # row 4-vector (gx, gy, gz, 0)
        # D-H link transforms T_(i-1,i), paper eq. (6)
        A = [None]
        for i in range(1, n + 1):
            a, c, s = be.const(lengths[i - 1]), be.cos(q[i - 1]), be.sin(q[i - 1])
            A.append(be.matrix([[c, -s, zero, a * c],
                                [s, c, zero, a * s],
                                [zero, zero, one, zero],
                                [zero, zero, zero, one]]))
        # T[a][b] = T_a,b = A_(a+1) ... A_b for 0 <= a <= b <= n
        eye = be.matrix([[1 if r == c else 0 for c in range(4)] for r in range(4)])
        self.T = [[None] * (n + 1) for _ in range(n + 1)]
        for a in range(n + 1):
            self.T[a][a] = eye
            for b in range(a + 1, n + 1):
                self.T[a][b] = be.matmul(self.T[a][b - 1], A[b])
        # pseudo-inertias and CoM position vectors in their own frames
        self.J, self.r = [None], [None]
        for i in range(1, n + 1):
            a, m = be.const(lengths[i - 1]), self.m[i - 1]
            xc = be.const(coms[i - 1]) - a                       # -(a_i - com_i)
            J00 = be.const(inertias[i - 1]) + m * xc * xc         # polar moment about origin
            self.J.append(be.matrix([[J00, zero, zero, m * xc],
                                     [zero, zero, zero, zero],
                                     [zero, zero, zero, zero],
                                     [m * xc, zero, zero, m]]))
            self.r.append(be.vec([xc, zero, zero, one]))
        self._TQ = {}        # j -> T_0,j-1 Q
        self._U = {}         # (i, j) -> U_ij
        self._TQTQ = {}      # (j, k), j <= k -> T_0,j-1 Q T_j-1,k-1 Q
        self._UU = {}        # (i, j, k), j <= k -> U_ijk
        self._UJ = {}        # (i, j) -> U_ij J_i

    def TQ(self, j):
        if j not in self._TQ:
            self._TQ[j] = self.be.matmul(self.T[0][j - 1], self.Q)
        return self._TQ[j]

    def U(self, i, j):
        """U_ij = T_0,j-1 Q T_j-1,i for j <= i; None (zero) otherwise."""
        if j > i:
            return None
        if (i, j) not in self._U:
            self._U[(i, j)] = self.be.matmul(self.TQ(j), self.T[j - 1][i])
        return self._U[(i, j)]

    def U2(self, i, j, k):
        """U_ijk, the smaller of j, k first; None (zero) when j > i or k > i."""
        if j > i or k > i:
            return None
        j, k = min(j, k), max(j, k)
        if (i, j, k) not in self._UU:
            if (j, k) not in self._TQTQ:
                be = self.be
                self._TQTQ[(j, k)] = be.matmul(be.matmul(self.TQ(j), self.T[j - 1][k - 1]), self.Q)
            self._UU[(i, j, k)] = self.be.matmul(self._TQTQ[(j, k)], self.T[k - 1][i])
        return self._UU[(i, j, k)]

    def UJ(self, j, i):
        """U_ji J_j (J symmetric, so tr(X J_j U_ji^T) = tr(X (U_ji J_j)^T))."""
        if (j, i) not in self._UJ:
            self._UJ[(j, i)] = self.be.matmul(self.U(j, i), self.J[j])
        return self._UJ[(j, i)]

    # ---- the three coefficient families --------------------------------------------

    def D2(self, i, k):
        """D_ik = sum_{j=max(i,k)}^n tr(U_jk J_j U_ji^T)   (corrected paper eq. 2)."""
        be, acc = self.be, self.be.zero()
        for j in range(max(i, k), self.n + 1):
            # tr(U_jk J_j U_ji^T) evaluated as tr(U_jk (U_ji J_j)^T)
            acc = acc + be.frob(self.U(j, k), self.UJ(j, i))
        return acc

    def D3(self, i, k, m):
        """D_ikm = sum_{j=max(i,k,m)}^n tr(U_jkm J_j U_ji^T)   (paper eq. 4)."""
        be, acc = self.be, self.be.zero()
        for j in range(max(i, k, m), self.n + 1):
            acc = acc + be.frob(self.U2(j, k, m), self.UJ(j, i))
        return acc

    def D1(self, i):
        """D_i = sum_{j=i}^n -m_j g U_ji r_j   (paper eq. 5)."""
        be, acc = self.be, self.be.zero()
        for j in range(i, self.n + 1):
            acc = acc - self.m[j - 1] * be.dot(self.g, be.matvec(self.U(j, i), self.r[j]))
        return acc


def _kinematics(n, lengths, masses, coms, inertias, gravity, q, backend):
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    if q is None:
        if backend != "sympy":
            raise ValueError("q is required for the numpy backend")
        q = joint_symbols(n)
    params = list(lengths) + list(masses) + list(coms) + list(inertias) + list(gravity)
    be = _make_backend(backend, params, q)
    return _PaperKinematics(n, lengths, masses, coms, inertias, gravity, q, be)


def paper_terms(n, lengths, masses, coms, inertias, gravity=(0, -9.81, 0), q=None,
                backend="sympy"):
    """(H, D3, G) by the paper's method. All indices 0-based in the result.

    H[i][k] = D_(i+1)(k+1), D3[i][k][m] = D_(i+1)(k+1)(m+1), G[i] = D_(i+1), so that

        tau = H qdd + paper_coriolis(D3, qd) + G.

    Every H entry is computed from the trace formula (H is not mirrored, so its symmetry
    is a real check); D3 is computed for k <= m and mirrored, because U_jkm and U_jmk are
    by construction the same matrix. ``q`` may be omitted for sympy (symbols q1..qn).
    """
    kin = _kinematics(n, lengths, masses, coms, inertias, gravity, q, backend)
    H = [[kin.D2(i, k) for k in range(1, n + 1)] for i in range(1, n + 1)]
    D3 = [[[None] * n for _ in range(n)] for _ in range(n)]
    for i in range(1, n + 1):
        for k in range(1, n + 1):
            for m in range(k, n + 1):
                D3[i - 1][k - 1][m - 1] = D3[i - 1][m - 1][k - 1] = kin.D3(i, k, m)
    G = [kin.D1(i) for i in range(1, n + 1)]
    return kin.be.output(H, D3, G)


def paper_mass_matrix(n, lengths, masses, coms, inertias, q=None, backend="sympy",
                      entries=None):
    """H alone (no U_ijk work), or only the 0-based ``entries`` [(i, k), ...] of it.

    Returns the full n x n nested list / ndarray; entries not requested are None (sympy)
    or NaN (numpy). Intended for large symbolic n, e.g. H_53 of the 7-link arm.
    """
    kin = _kinematics(n, lengths, masses, coms, inertias, (0, 0, 0), q, backend)
    want = set(entries) if entries is not None else {(i, k) for i in range(n) for k in range(n)}
    H = [[kin.D2(i + 1, k + 1) if (i, k) in want else None for k in range(n)] for i in range(n)]
    if backend == "numpy":
        return np.array([[np.nan if x is None else x for x in row] for row in H], dtype=float)
    return [[None if x is None else x.as_expr() for x in row] for row in H]


def _exact(x):
    """A model float as an exact sympy number (its binary value, no rounding)."""
    return sp.Rational(float(x))


def paper_terms_for_model(model, q=None, backend="sympy"):
    """paper_terms() with a RobotModel's numbers (exact Rationals for sympy)."""
    conv = _exact if backend == "sympy" else float
    links = model.links
    return paper_terms(len(links),
                       [conv(l.length) for l in links],
                       [conv(l.mass) for l in links],
                       [conv(l.com) for l in links],
                       [conv(l.inertia) for l in links],
                       [conv(g) for g in model.gravity],
                       q, backend)


# --------------------------------------------------------------------------------------
# Symbols and velocity terms
# --------------------------------------------------------------------------------------

def joint_symbols(n, name="q"):
    """Real symbols q1..qn (or another base name, e.g. 'qd')."""
    return list(sp.symbols(f"{name}1:{n + 1}", real=True))


def symbolic_parameters(n):
    """Fully symbolic parameters: {'a1': a1, ..., 'm1', 'c1' (com), 'I1', 'gx', 'gy', 'gz'}.

    a_i, m_i positive; c_i real (the CoM may lie outside the link); I_i nonnegative;
    gravity components real.
    """
    out = {}
    for i in range(1, n + 1):
        out[f"a{i}"] = sp.Symbol(f"a{i}", positive=True)
    for i in range(1, n + 1):
        out[f"m{i}"] = sp.Symbol(f"m{i}", positive=True)
    for i in range(1, n + 1):
        out[f"c{i}"] = sp.Symbol(f"c{i}", real=True)
    for i in range(1, n + 1):
        out[f"I{i}"] = sp.Symbol(f"I{i}", nonnegative=True)
    for axis in "xyz":
        out[f"g{axis}"] = sp.Symbol(f"g{axis}", real=True)
    return out


def symbolic_link_parameters(n):
    """(lengths, masses, coms, inertias, gravity) lists from symbolic_parameters(n)."""
    p = symbolic_parameters(n)
    r = range(1, n + 1)
    return ([p[f"a{i}"] for i in r], [p[f"m{i}"] for i in r], [p[f"c{i}"] for i in r],
            [p[f"I{i}"] for i in r], [p["gx"], p["gy"], p["gz"]])


def _is_array(x):
    return isinstance(x, np.ndarray)


def paper_coriolis(D3, qd):
    """c_i = sum_k sum_m D_ikm qd_k qd_m   (paper eq. 10 with its q_k corrected to qd_k)."""
    if _is_array(D3):
        qd = np.asarray(qd, dtype=float)
        return np.einsum("ikm,k,m->i", D3, qd, qd)
    n = len(D3)
    return [sp.Add(*[D3[i][k][m] * qd[k] * qd[m] for k in range(n) for m in range(n)])
            for i in range(n)]


def paper_coriolis_matrix(D3, qd):
    """Christoffel Coriolis matrix C_ik = sum_m D_ikm qd_m; C qd = paper_coriolis(D3, qd).

    Because D_ikm = Gamma_{i,km} (Christoffel symbols of the first kind of H, first index
    = equation index), dH/dt - 2C is skew-symmetric.
    """
    if _is_array(D3):
        return np.einsum("ikm,m->ik", D3, np.asarray(qd, dtype=float))
    n = len(D3)
    return [[sp.Add(*[D3[i][k][m] * qd[m] for m in range(n)]) for k in range(n)]
            for i in range(n)]
