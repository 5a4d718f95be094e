"""The created path: the initial path, then the cubic Hermite curvature pieces the head lays down
(steering_wheel), with Theta exact per piece and Gamma by 6-point Gauss-Legendre.
"""
from __future__ import annotations

import numpy as np

from ..numerics import gauss_legendre
from ..paths import Path, PathDomainError
from .node_store import PieceTable

_GL6 = gauss_legendre(6)
_DERIV = {"k": 0, "k_s": 1, "k_ss": 2}


class CreatedPath(Path):
    """The curve the rod lies on: the initial path on [xi_min, xi_j], then the created part.

    The created part is a cubic Hermite interpolant of nodes (xi_i, k_i, k_s_i) laid down by the
    head (steering_wheel): k = alpha(L, t), k_s = alpha_t(L, t)/s0'. Theta (theta_s = k) is exact
    on each piece (a quartic); Gamma is the per-piece 6-point Gauss integral of (cos, sin) Theta,
    accumulated node by node from the initial path's Theta and Gamma at the junction xi_j.

    A head piece (xi_n, k_n, k_s_n) -> (xe, ke, k_s_e) beyond the last stored node can be
    attached (with_head) to represent the path at an instant between two nodes.
    """

    name = "created"

    def __init__(self, initial_path, xi_min: float, xi_j: float, buffers: dict, n: int, head=None):
        self.initial = initial_path
        self.xi_min, self.xi_ref = float(xi_min), float(xi_min)
        self.xi_j = float(xi_j)
        self._b = buffers
        self._n = int(n)          # number of valid nodes
        self._head = None
        if head is not None:
            self._head = self._head_piece(*head)
        last = self._head["x1"] if self._head is not None else self._b["xi"][self._n - 1]
        self.xi_max = float(last)
        #: first node of the window searched by k_sorted (nodes behind the tail are skipped)
        self.lo = 0

    @property
    def theta_ref(self) -> float:
        return float(self.initial.theta(np.array([self.xi_min]))[0])

    @property
    def origin(self):
        return tuple(np.asarray(self.initial.point(np.array([self.xi_min]))[0], dtype=float))

    # -- construction helpers ---------------------------------------------------------
    def _head_piece(self, xe, ke, dke):
        b, n = self._b, self._n
        x0 = b["xi"][n - 1]
        h = float(xe) - x0
        if not h > 0:
            return None
        k0, d0 = b["k"][n - 1], b["dk"][n - 1]
        slope = (float(ke) - k0) / h
        piece = {"x0": x0, "x1": float(xe), "h": h, "k0": k0, "k1": float(ke), "d0": d0, "d1": float(dke),
                 "th0": b["th"][n - 1], "px0": b["px"][n - 1], "py0": b["py"][n - 1],
                 "c2": (3 * slope - 2 * d0 - dke) / h, "c3": (d0 + dke - 2 * slope) / h ** 2}
        return piece

    def with_head(self, xe: float, ke: float, dke: float) -> "CreatedPath":
        """The same path extended by a head piece to xe, where k = ke and k_s = dke."""
        out = CreatedPath(self.initial, self.xi_min, self.xi_j, self._b, self._n, head=(xe, ke, dke))
        out.lo = self.lo
        return out

    @property
    def n_nodes(self) -> int:
        return self._n

    def nodes(self):
        """Arrays xi, k, k_s, Theta, x, y of the created nodes (copies)."""
        n = self._n
        return tuple(self._b[key][:n].copy() for key in ("xi", "k", "dk", "th", "px", "py"))

    # -- evaluation ------------------------------------------------------------------------
    @staticmethod
    def _hermite(tau, h, k0, d0, k1, d1, deriv):
        t2 = tau * tau
        t3 = t2 * tau
        if deriv == 0:
            return ((2 * t3 - 3 * t2 + 1) * k0 + (t3 - 2 * t2 + tau) * h * d0
                    + (-2 * t3 + 3 * t2) * k1 + (t3 - t2) * h * d1)
        if deriv == 1:
            return ((6 * t2 - 6 * tau) * k0 + (3 * t2 - 4 * tau + 1) * h * d0
                    + (-6 * t2 + 6 * tau) * k1 + (3 * t2 - 2 * tau) * h * d1) / h
        if deriv == 2:
            return ((12 * tau - 6) * k0 + (6 * tau - 4) * h * d0
                    + (-12 * tau + 6) * k1 + (6 * tau - 2) * h * d1) / h ** 2
        # deriv == -1: the integral from the piece's start, h int_0^tau (basis)
        t4 = t3 * tau
        return h * ((tau - t3 + 0.5 * t4) * k0 + (0.5 * t2 - 2 * t3 / 3 + 0.25 * t4) * h * d0
                    + (t3 - 0.5 * t4) * k1 + (-t3 / 3 + 0.25 * t4) * h * d1)

    def _pieces(self, x):
        """For created-part points x (1-D): the dict of columns h, k0, d0, k1, d1, x0, th0, px0, py0
        (PieceTable) of the piece of each point."""
        b, n = self._b, self._n
        xi = b["xi"][:n]
        if n >= 2:
            j = np.searchsorted(xi, x, side="right") - 1
            np.minimum(j, n - 2, out=j)
            np.maximum(j, 0, out=j)
            table = b.get("pieces")
            if table is None:      # buffers not from a NodeStore
                table = b["pieces"] = PieceTable(b)
            rows = table.upto(n).take(j, axis=0)
        else:
            k0, d0 = b["k"][0], b["dk"][0]
            row = (xi[0], 1.0, k0, d0, k0, d0, b["th"][0], b["px"][0], b["py"][0])
            rows = np.zeros((x.size, 9)) + np.array(row)
        hp = self._head
        if hp is not None:
            on_head = x > xi[n - 1]
            if on_head.any():
                rows[on_head] = [hp[key] for key in PieceTable.COLUMNS]
        return dict(zip(PieceTable.COLUMNS, rows.T))

    def _check(self, x):
        """check_domain without its NaN-aware reductions where x has no NaN (min, max are then the same)."""
        if x.size:
            lo, hi = x.min(), x.max()
            if lo < self.xi_min - 1e-12 or hi > self.xi_max + 1e-12 or lo != lo:
                self.check_domain(x)

    @staticmethod
    def _created(what, xc, tau, p, args):
        """what at created-part points xc (tau, p, args of _pieces)."""
        if what in _DERIV:
            return CreatedPath._hermite(tau, *args, _DERIV[what])
        if what == "theta":
            return p["th0"] + CreatedPath._hermite(tau, *args, -1)
        xg, wg = _GL6
        tg = tau[:, None] * xg[None, :]
        th = p["th0"][:, None] + CreatedPath._hermite(tg, *(a[:, None] for a in args), -1)
        d = (xc - p["x0"])[:, None]
        p0 = np.stack([p["px0"], p["py0"]], -1)
        return p0 + np.stack([(d * wg * np.cos(th)).sum(1), (d * wg * np.sin(th)).sum(1)], -1)

    def jet(self, xi, names):
        """The values named in names ('k', 'k_s', 'k_ss', 'theta', 'point') at xi, as a tuple, from
        one location of xi among the pieces; each is the array its own method returns."""
        x = np.asarray(xi, dtype=float)
        self._check(x)
        flat = np.atleast_1d(x).ravel()
        # the junction node itself is read from the initial path (a lone node has no piece)
        init = flat <= self.xi_j
        outs = [np.empty(flat.shape + ((2,) if w == "point" else ())) for w in names]
        if init.any():
            xin = flat[init]
            for w, o in zip(names, outs):
                o[init] = getattr(self.initial, w)(xin)
        cr = ~init
        if cr.any():
            xc = flat[cr]
            p = self._pieces(xc)
            tau = (xc - p["x0"]) / p["h"]
            args = (p["h"], p["k0"], p["d0"], p["k1"], p["d1"])
            for w, o in zip(names, outs):
                o[cr] = self._created(w, xc, tau, p, args)
        return tuple(o.reshape(x.shape + ((2,) if w == "point" else ())) for w, o in zip(names, outs))

    def _eval(self, xi, what):
        return self.jet(xi, (what,))[0]

    def k_sorted(self, x):
        """k at an ascending 1-D array x inside the domain, without checks (solver's hot path).

        Only the nodes from self.lo on are searched, so the cost does not grow with the length of
        the path created behind the tail.
        """
        b, n = self._b, self._n
        out = np.empty_like(x)
        ij = int(x.searchsorted(self.xi_j))     # the method: no wrapper overhead on the hot path
        if ij:
            out[:ij] = self.initial.k(x[:ij])
        if ij == len(x):
            return out
        xn = b["xi"][n - 1]
        iN = int(x.searchsorted(xn, side="right"))
        if iN > ij:
            xc = x[ij:iN]
            if n >= 2:
                lo = min(self.lo, n - 2)
                j = b["xi"][lo:n].searchsorted(xc, side="right")
                j += lo - 1
                # xc >= xi[lo] (the window starts behind the tail); the last node belongs to piece n-2
                np.minimum(j, n - 2, out=j)
                np.maximum(j, lo, out=j)
                d = xc - b["xi"][j]
                out[ij:iN] = b["k"][j] + d * (b["dk"][j] + d * (b["c2"][j] + d * b["c3"][j]))
            else:
                out[ij:iN] = b["k"][0]
        if iN < len(x):
            hp = self._head
            if hp is None:
                raise PathDomainError(f"created path: xi = {x[-1]:.9g} m is beyond the last node {xn:.9g} m")
            d = x[iN:] - hp["x0"]
            out[iN:] = hp["k0"] + d * (hp["d0"] + d * (hp["c2"] + d * hp["c3"]))
        return out

    def k(self, xi):
        return self._eval(xi, "k")

    def k_s(self, xi):
        return self._eval(xi, "k_s")

    def k_ss(self, xi):
        return self._eval(xi, "k_ss")

    def theta(self, xi):
        return self._eval(xi, "theta")

    def point(self, xi):
        return self._eval(xi, "point")
