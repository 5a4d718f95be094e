"""The N-link chain held on a channel's centreline as a function of the tail coordinate s0: the
nodes placed by chords of the link lengths, and the s0-derivatives the Lagrangian needs (mass M(s0),
bending energy U(s0), the links' axial speeds). SI units."""
from __future__ import annotations

import math

import numpy as np

from activerod.continuum.paths import PathDomainError
from activerod.continuum.rod import ParameterError
from activerod.multibody.record import SimulationError

NEWTON_TOL = 1e-14              # chord error at which the placement's Newton stops, relative to L
ROUNDOFF_TOL = 1e-10            # ... or where it stops decreasing, below this (relative to L)
NEWTON_ITER = 40


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _dot(a, b):
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _second_order_placement(d, T, Nrm, k):
    """x1 = dxi/ds0, x2 = d2xi/ds0^2 of every node and the nodes' P2 = d2Gamma(xi)/ds0^2, by the
    chord conditions d_i.d_i = l_i^2 differentiated once, d.(T_{i+1} x1_{i+1} - T_i x1_i) = 0, and
    twice, |d'|^2 + d.d'' = 0 with d'' = k_{i+1} N_{i+1} x1_{i+1}^2 + T_{i+1} x2_{i+1} - P2_i.
    A recursion over the N + 1 nodes in plain floats (numpy's per-call cost dominates 2-vectors)."""
    n = len(k)
    dl, Tl, Nl, kl = d.tolist(), T.tolist(), Nrm.tolist(), k.tolist()
    x1, x2 = [1.0], [0.0]
    P2 = [(kl[0] * Nl[0][0], kl[0] * Nl[0][1])]          # xi_0 = s0: x1 = 1, x2 = 0
    for i in range(n - 1):
        (dx, dy), (tx, ty), (ux, uy) = dl[i], Tl[i], Tl[i + 1]
        dT1 = dx * ux + dy * uy
        a = x1[i] * (dx * tx + dy * ty) / dT1
        d1x, d1y = ux * a - tx * x1[i], uy * a - ty * x1[i]
        cx, cy = kl[i + 1] * Nl[i + 1][0] * a * a, kl[i + 1] * Nl[i + 1][1] * a * a
        b = -(d1x * d1x + d1y * d1y + dx * (cx - P2[i][0]) + dy * (cy - P2[i][1])) / dT1
        x1.append(a)
        x2.append(b)
        P2.append((cx + ux * b, cy + uy * b))
    return np.array(x1), np.array(x2), np.array(P2)


class ChainOnPath:
    """The chain inscribed in a path as a function of s0: node placement by Newton on all chord
    conditions |Gamma(xi_{i+1}) - Gamma(xi_i)| = l_i at once (a lower-bidiagonal Jacobian), and the
    first and second s0-derivatives of everything the Lagrangian needs."""

    def __init__(self, chain, path, node_mass_fraction: float = 0.0):
        self.chain, self.path = chain, path
        self.l = chain.link_lengths
        self.c = chain.joint_stiffness
        self.mL, self.IL, self.mN = chain.masses(node_mass_fraction)
        # the last placement (s0, xi) and dxi/ds0 there: the next Newton's first guess
        self._last = None

    def _frame(self, xi):
        th = self.path.theta(xi)
        T = np.stack([np.cos(th), np.sin(th)], axis=-1)
        Nrm = np.stack([-T[:, 1], T[:, 0]], axis=-1)
        return self.path.point(xi), T, Nrm

    def nodes(self, s0: float) -> tuple:
        """xi_0 = s0 < xi_1 < ... < xi_N with every chord equal to its link length, and the path's
        point, tangent and normal there (P, T, Nrm)."""
        if self._last is None:         # the first placement: one node at a time, from above
            xi = inscribe(self.chain, self.path, s0)
            self._last = (float(xi[0]), xi, np.ones_like(xi))
        s_prev, xi_prev, x1_prev = self._last
        xi = xi_prev + x1_prev * (s0 - s_prev)      # first order in the change of s0
        xi[0] = s0
        tol = NEWTON_TOL * self.chain.rod.L
        prev = math.inf
        for _ in range(NEWTON_ITER):
            P, T, Nrm = self._frame(xi)
            d = np.diff(P, axis=0)
            g = np.hypot(d[:, 0], d[:, 1])
            F = g - self.l
            err = float(np.max(np.abs(F)))
            # converged, or stalled at the round-off of a path whose points come from a table
            if err < tol or (err < ROUNDOFF_TOL * self.chain.rod.L and err > 0.25 * prev):
                self._last = (s0, xi, self._last[2])
                return xi, P, T, Nrm
            prev = err
            a = (_dot(d, T[:-1]) / g).tolist()     # -dF_i/dxi_i
            b = (_dot(d, T[1:]) / g).tolist()      # dF_i/dxi_{i+1}
            step = [0.0]                           # xi_0 = s0 is given
            for Fi, ai, bi in zip(F.tolist(), a, b):   # forward substitution (N scalars: plain floats)
                step.append((-Fi + ai * step[-1]) / bi)
            xi = xi + np.array(step)
        raise SimulationError(f"the chain's chord placement did not converge at s0 = {s0:.9g} m "
                              f"(largest chord error {np.max(np.abs(F)):.3g} m)")

    def geometry(self, s0: float) -> dict:
        """Placement and its s0-derivatives: x1 = dxi/ds0, x2 = d2xi/ds0^2 (from the chord conditions
        d.d = l^2 differentiated once and twice), node and centre derivatives P1, P2, c1, c2, link
        angles theta with th1, th2, joint angles phi (signed, link j+1 against link j)."""
        xi, P, T, Nrm = self.nodes(s0)
        k = self.path.k(xi)
        d = np.diff(P, axis=0)
        x1, x2, P2 = _second_order_placement(d, T, Nrm, k)
        self._last = (s0, xi, x1)
        P1 = T * x1[:, None]
        d1, d2 = np.diff(P1, axis=0), np.diff(P2, axis=0)
        g2 = _dot(d, d)
        th = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        return {"xi": xi, "P": P, "P1": P1, "P2": P2, "d": d, "chord": np.sqrt(g2),
                "c1": 0.5 * (P1[:-1] + P1[1:]), "c2": 0.5 * (P2[:-1] + P2[1:]),
                "theta": th, "th1": _cross(d, d1) / g2, "th2": _cross(d, d2) / g2,
                "phi": np.arctan2(_cross(d[:-1], d[1:]), _dot(d[:-1], d[1:]))}

    def mass(self, G) -> tuple:
        """M(s0) (kinetic energy M s0'^2 / 2) and M'(s0)."""
        M = (np.dot(self.mL, _dot(G["c1"], G["c1"])) + np.dot(self.IL, G["th1"] ** 2)
             + np.dot(self.mN, _dot(G["P1"], G["P1"])))
        dM = 2.0 * (np.dot(self.mL, _dot(G["c1"], G["c2"])) + np.dot(self.IL, G["th1"] * G["th2"])
                    + np.dot(self.mN, _dot(G["P1"], G["P2"])))
        return float(M), float(dM)

    def bending(self, G, rest) -> tuple:
        """U, dU/ds0 at fixed t, and dU/drest_j = -c_j (phi_j - rest_j)."""
        e = G["phi"] - rest
        U = 0.5 * float(np.dot(self.c, e * e))
        dU = float(np.dot(self.c * e, np.diff(G["th1"])))
        return U, dU, -self.c * e

    def axial(self, G) -> np.ndarray:
        """Each link's axial sliding speed per unit s0' (u_i = a_i s0')."""
        return _dot(G["c1"], G["d"]) / G["chord"]


def inscribe(chain, path, s0: float) -> np.ndarray:
    """The chain's nodes on the path with the tail at s0 (ChainGeometry.fit_nodes), or a
    ParameterError when links this long do not fit the path's curvature there: every arc between
    neighbouring nodes must be at least its chord and under twice it (a chord across a winding of a
    tight spiral satisfies the chord condition too, but it is not the chain in the channel)."""
    l = chain.link_lengths
    try:
        xi = chain.fit_nodes(path, s0)
        ok = bool(np.all(np.isfinite(xi)))
    except PathDomainError:
        ok, xi = False, None
    if ok:
        arc = np.diff(xi)
        ok = bool(np.all(arc >= l * (1 - 1e-12)) and np.all(arc < 2 * l))
    if not ok:
        k = float(abs(path.k(np.array([s0]))[0]))
        raise ParameterError(f"the chain of N = {chain.N} links ({chain.layout}, longest link {l.max():.4g} m) "
                             f"cannot be inscribed in the path at s0 = {s0:g} m (curvature {k:.4g} 1/m there, "
                             f"k l = {k * l.max():.3g}): use more links or start where the path is straighter")
    return xi


