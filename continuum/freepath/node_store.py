"""The solver's preallocated node buffers of the created path, appended one node per step, with
Theta and Gamma of each new piece from its exact integrals; the table of complete pieces read by
CreatedPath.
"""
from __future__ import annotations

import math

import numpy as np

from ..numerics import gauss_legendre

_GL6 = gauss_legendre(6)
_GL6_PAIRS = tuple(zip(_GL6[0].tolist(), _GL6[1].tolist()))


# Theta_piece(tau) = th0 + h (B0 k0 + B1 h d0 + B2 k1 + B3 h d1) at the 6 Gauss points and at tau = 1
# (CreatedPath._hermite with deriv = -1, its polynomial factors evaluated once)
def _theta_factors(tau):
    t2 = tau * tau
    t3 = t2 * tau
    t4 = t3 * tau
    return (tau - t3 + 0.5 * t4, 0.5 * t2 - 2 * t3 / 3 + 0.25 * t4, t3 - 0.5 * t4, -t3 / 3 + 0.25 * t4)


_GL6_THETA = tuple((w,) + _theta_factors(tau) for tau, w in _GL6_PAIRS)
_THETA_1 = _theta_factors(1.0)


class PieceTable:
    """Rows (x0, h, k0, d0, k1, d1, th0, px0, py0) of the pieces between stored nodes, h = x1 - x0,
    filled on demand: a piece between two stored nodes never changes, so one gather of rows serves
    every later evaluation (CreatedPath._pieces). b: the node buffers (NodeStore.b).
    """

    COLUMNS = ("x0", "h", "k0", "d0", "k1", "d1", "th0", "px0", "py0")

    def __init__(self, b: dict):
        self.b, self.n, self.rows = b, 0, np.empty((0, 9))

    def upto(self, n: int) -> np.ndarray:
        """The rows of the pieces between the first n nodes (n >= 2), filling those not yet filled."""
        if n > self.n:
            if n - 1 > len(self.rows):
                rows = np.empty((max(n - 1, 2 * len(self.rows)), 9))
                rows[:len(self.rows)] = self.rows
                self.rows = rows
            a, b = max(self.n - 1, 0), self.b
            x0, x1 = b["xi"][a:n - 1], b["xi"][a + 1:n]
            r = self.rows[a:n - 1]
            r[:, 0], r[:, 1] = x0, x1 - x0
            r[:, 2], r[:, 3] = b["k"][a:n - 1], b["dk"][a:n - 1]
            r[:, 4], r[:, 5] = b["k"][a + 1:n], b["dk"][a + 1:n]
            r[:, 6], r[:, 7], r[:, 8] = b["th"][a:n - 1], b["px"][a:n - 1], b["py"][a:n - 1]
            self.n = n
        return self.rows


class NodeStore:
    """Preallocated node buffers of the created path, appended node by node.

    xi (contiguous, searched) and a table P whose row i + 1 holds (xi_i, k_i, k_s_i, c2_i, c3_i) of
    node i, the cubic of piece i being k = k_i + d (k_s_i + d (c2_i + d c3_i)), d = xi - xi_i, so
    that one gather (of rows: a gather of columns from a slice copies the slice) fetches every
    coefficient a quadrature node needs. Row 0 repeats node 0 with c2 = c3 = 0; the row of the
    last node carries the head piece while the solver evaluates an RK4 stage. b maps the names
    used by CreatedPath to the columns.
    """

    def __init__(self, capacity: int):
        self.n = 0
        self._alloc(capacity)

    def _alloc(self, capacity):
        self.xi, self.P = np.empty(capacity), np.zeros((capacity + 1, 5))
        self.th, self.px, self.py = np.empty(capacity), np.empty(capacity), np.empty(capacity)
        b = getattr(self, "b", None)
        if b is None:
            self.b = b = {}
        # the same dict object: CreatedPath instances made earlier see the new buffers
        Q = self.P[1:]
        b.update({"xi": self.xi, "k": Q[:, 1], "dk": Q[:, 2], "c2": Q[:, 3], "c3": Q[:, 4], "th": self.th,
                  "px": self.px, "py": self.py})

    def _grow(self):
        old = (self.xi, self.P, self.th, self.px, self.py)
        self._alloc(2 * len(self.xi))
        for new, o in zip((self.xi, self.P, self.th, self.px, self.py), old):
            new[:len(o)] = o

    def first(self, xi, k, dk, th, p):
        xi, k, dk, th = float(xi), float(k), float(dk), float(th)
        px, py = float(p[0]), float(p[1])
        self.xi[0] = xi
        self.P[0] = self.P[1] = (xi, k, dk, 0.0, 0.0)
        self.th[0], self.px[0], self.py[0] = th, px, py
        self._last = (xi, k, dk, th, px, py)
        self.n = 1
        # nodes from the first on are (re)written: a new table of their pieces
        self.b["pieces"] = PieceTable(self.b)

    def append(self, xi, k, dk):
        """Append a node; Theta and Gamma from the exact piece integrals."""
        if self.n >= len(self.xi):
            self._grow()
        i = self.n
        x0, k0, d0, th0, px0, py0 = self._last
        h = xi - x0
        b0, b1, b2, b3 = _THETA_1
        th1 = th0 + h * (b0 * k0 + b1 * h * d0 + b2 * k + b3 * h * dk)
        # Gamma increment: 6-point Gauss on the piece, in scalar arithmetic (one node per step)
        cx = cy = 0.0
        for w, b0, b1, b2, b3 in _GL6_THETA:
            th = th0 + h * (b0 * k0 + b1 * h * d0 + b2 * k + b3 * h * dk)
            cx += w * math.cos(th)
            cy += w * math.sin(th)
        slope = (k - k0) / h
        px, py = px0 + h * cx, py0 + h * cy
        P = self.P
        P[i, 3] = (3 * slope - 2 * d0 - dk) / h
        P[i, 4] = (d0 + dk - 2 * slope) / h ** 2
        P[i + 1] = (xi, k, dk, 0.0, 0.0)
        self.xi[i], self.th[i], self.px[i], self.py[i] = xi, th1, px, py
        self._last = (xi, k, dk, th1, px, py)
        self.n = i + 1
