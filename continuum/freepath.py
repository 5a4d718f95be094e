"""Direct free-path problem of Section 4 (no lateral slip): s0(t) and the path the head creates.

The created curvature is stored against its own arc length xi as cubic Hermite pieces; s0 obeys
m s0'' = F, F of (s0snake) integrated by parts, advanced with a fixed step by a method of
continuum.time_methods (RK4, AB4); separable actuations (continuum.separable) take a faster path.
SI units; rhoJ = 0 only.
"""
from __future__ import annotations

import bisect
import copy
import math
from dataclasses import dataclass, is_dataclass, replace
from types import SimpleNamespace

import numpy as np

from .actuation import TravellingWave
from .channel import SolverError
from .fields import Fields, reconstruct
from .numerics import gauss_legendre
from .paths import Path, PathDomainError, Straight
from .problems import FreePathProblem
from .rod import Rod, ParameterError, require, require_finite
from .separable import SeparableForm, actuation_breakpoints, separable_form   # noqa: F401 (re-exported)
from .time_methods import FixedStepMethod, get_method

_GL6 = gauss_legendre(6)
_GL6_PAIRS = tuple(zip(_GL6[0].tolist(), _GL6[1].tolist()))


# ------------------------------------------------------------------------------------------
# The created path
# ------------------------------------------------------------------------------------------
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
        """For created-part points x (1-D): arrays h, k0, d0, k1, d1, x0, th0, p0 (n x 2)."""
        b, n = self._b, self._n
        xi = b["xi"][:n]
        j = np.clip(np.searchsorted(xi, x, side="right") - 1, 0, max(n - 2, 0))
        on_head = np.zeros(x.shape, dtype=bool)
        if self._head is not None:
            on_head = x > xi[n - 1]
        if n >= 2:
            x0, x1 = xi[j], xi[j + 1]
            out = {"x0": x0, "h": x1 - x0, "k0": b["k"][j], "d0": b["dk"][j], "k1": b["k"][j + 1],
                   "d1": b["dk"][j + 1], "th0": b["th"][j], "p0": np.stack([b["px"][j], b["py"][j]], -1)}
        else:
            z = np.zeros(x.shape)
            out = {"x0": z + xi[0], "h": z + 1.0, "k0": z + b["k"][0], "d0": z + b["dk"][0],
                   "k1": z + b["k"][0], "d1": z + b["dk"][0], "th0": z + b["th"][0],
                   "p0": np.stack([z + b["px"][0], z + b["py"][0]], -1)}
        if on_head.any():
            hp = self._head
            for key in ("x0", "h", "k0", "d0", "k1", "d1", "th0"):
                out[key] = np.where(on_head, hp[key], out[key])
            out["p0"] = np.where(on_head[:, None], np.array([hp["px0"], hp["py0"]])[None, :], out["p0"])
        return out

    def _eval(self, xi, what):
        x = np.asarray(xi, dtype=float)
        self.check_domain(x)
        flat = np.atleast_1d(x).ravel()
        # the junction node itself is read from the initial path (a lone node has no piece)
        init = flat <= self.xi_j
        shape2 = what == "point"
        out = np.empty(flat.shape + ((2,) if shape2 else ()))
        if init.any():
            f = {"k": self.initial.k, "k_s": self.initial.k_s, "k_ss": self.initial.k_ss,
                 "theta": self.initial.theta, "point": self.initial.point}[what]
            out[init] = f(flat[init])
        cr = ~init
        if cr.any():
            xc = flat[cr]
            p = self._pieces(xc)
            tau = (xc - p["x0"]) / p["h"]
            args = (p["h"], p["k0"], p["d0"], p["k1"], p["d1"])
            if what in ("k", "k_s", "k_ss"):
                out[cr] = self._hermite(tau, *args, {"k": 0, "k_s": 1, "k_ss": 2}[what])
            elif what == "theta":
                out[cr] = p["th0"] + self._hermite(tau, *args, -1)
            else:
                xg, wg = _GL6
                tg = tau[:, None] * xg[None, :]
                th = p["th0"][:, None] + self._hermite(tg, *(a[:, None] for a in args), -1)
                d = (xc - p["x0"])[:, None]
                out[cr] = p["p0"] + np.stack([(d * wg * np.cos(th)).sum(1), (d * wg * np.sin(th)).sum(1)], -1)
        return out.reshape(x.shape + ((2,) if shape2 else ()))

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


# Theta_piece(tau) = th0 + h (B0 k0 + B1 h d0 + B2 k1 + B3 h d1) at the 6 Gauss points and at tau = 1
# (CreatedPath._hermite with deriv = -1, its polynomial factors evaluated once)
def _theta_factors(tau):
    t2 = tau * tau
    t3 = t2 * tau
    t4 = t3 * tau
    return (tau - t3 + 0.5 * t4, 0.5 * t2 - 2 * t3 / 3 + 0.25 * t4, t3 - 0.5 * t4, -t3 / 3 + 0.25 * t4)


_GL6_THETA = tuple((w,) + _theta_factors(tau) for tau, w in _GL6_PAIRS)
_THETA_1 = _theta_factors(1.0)


class _NodeStore:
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


# ------------------------------------------------------------------------------------------
# The model: driving force of (s0snake), integrated by parts
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class FreePathForce:
    """Terms of the driving force [N]: m s0'' = tail + active + friction."""

    tail: float       # (EJ/2)(k(s0) - alpha(0,t))^2  (0 when tail = 'free')
    active: float     # EJ int_0^L alpha_s (alpha - k(s0+s)) ds
    friction: float   # -gamma L
    k_tail: float     # k(s0), 1/m
    alpha_tail: float  # alpha(0, t), 1/m
    tail_drag: float = 0.0   # the tail term left out when tail = 'free' (0 for 'paper')

    @property
    def total(self) -> float:
        return self.tail + self.active + self.friction


class FreePathModel:
    """Driving force of the free-path problem on a created path.

    F = (EJ/2)(k(s0) - alpha(0,t))^2 + EJ int_0^L alpha_s (alpha - k(s0+s)) ds - gamma L, equal to
    the right-hand side of (s0snake) with rhoJ = 0 once k(s0+L) = alpha(L,t) (steering_wheel):
    integrate EJ int alpha k_s by parts. It needs neither k_s nor the history of alpha_t.
    Quadrature: composite Gauss-Legendre on `panels` uniform panels over [0, L], with extra
    breakpoints where the integrand is less smooth: L - delta (steering term), the junction of the
    initial and created path, the last stored node (start of the head piece).

    force() evaluates this on any CreatedPath with the actuation's own alpha_s; solve_free_path
    uses a faster evaluation of the same quadrature on its node store (_stage_function).
    """

    def __init__(self, rod: Rod, actuation, tail: str = "paper", panels: int = 16, order: int = 8):
        require(tail in ("paper", "free"), "tail", tail, "'paper' or 'free'")
        require(isinstance(panels, int) and panels >= 1, "panels", panels, "a positive integer")
        require(isinstance(order, int) and 2 <= order <= 32, "order", order, "an integer in [2, 32]")
        self.rod, self.actuation, self.tail = rod, actuation, tail
        self.order = order
        L = rod.L
        br = np.unique(np.concatenate([np.linspace(0.0, L, panels + 1),
                                       [b for b in actuation_breakpoints(actuation) if 0 < b < L]]))
        # a breakpoint on a panel edge up to round-off must not make a sliver panel
        self.base_breaks = br[np.concatenate([[True], np.diff(br) > 1e-9 * L])]
        self.base_breaks[-1] = L
        self.xg, self.wg = gauss_legendre(order)
        self._base_list = [float(b) for b in self.base_breaks]
        self._base_nodes = self._make_nodes(self._base_list)  # no extra breakpoints: computed once
        self._0L = np.array([0.0, L])
        self._ends_cache: dict[float, tuple[float, float, float]] = {}
        self.n_force = 0      # number of force evaluations (cost accounting)

    def _make_nodes(self, edges):
        e = np.asarray(edges, dtype=float)
        h = e[1:] - e[:-1]
        nodes = np.empty(1 + len(h) * self.order)
        nodes[0] = 0.0
        nodes[1:] = (e[:-1, None] + h[:, None] * self.xg).ravel()
        weights = np.empty_like(nodes)
        weights[0] = 0.0
        weights[1:] = (h[:, None] * self.wg).ravel()
        return nodes, weights

    def extra_breaks(self, extra_breaks):
        """The extra breakpoints that split a panel, in order (one (almost) on an edge is skipped)."""
        L = self.rod.L
        eps = 1e-9 * L
        cur, added = self._base_list, None
        for b in extra_breaks:
            if eps < b < L - eps:
                i = bisect.bisect_left(cur, b)
                if cur[i - 1] < b - eps and cur[i] > b + eps:
                    if added is None:
                        cur, added = list(cur), []
                    cur.insert(i, b)
                    added.append(b)
        return added or [], cur

    def _nodes(self, extra_breaks):
        """Quadrature nodes with a leading s = 0 of weight 0 (where k(s0) is read), and weights."""
        added, br = self.extra_breaks(extra_breaks)
        return self._make_nodes(br) if added else self._base_nodes

    def ends(self, t: float):
        """alpha(0, t), alpha(L, t), alpha_t(L, t), cached for the last few t (RK4 reuses them)."""
        hit = self._ends_cache.get(t)
        if hit is None:
            ev = getattr(self.actuation, "end_values", None)
            if callable(ev):
                hit = tuple(float(x) for x in ev(t))
            else:
                a = self.actuation.alpha(self._0L, t)
                hit = (float(a[0]), float(a[1]), float(self.actuation.alpha_t(self._0L[1:], t)[0]))
            if len(self._ends_cache) >= 8:
                self._ends_cache.pop(next(iter(self._ends_cache)))
            self._ends_cache[t] = hit
        return hit

    def force(self, t: float, s0: float, path: CreatedPath) -> FreePathForce:
        """Driving force at time t with the tail at s0 on path (which must reach s0 + L).

        EJ int alpha_s alpha ds = (EJ/2)(alpha(L)^2 - alpha(0)^2) exactly, so only
        EJ int alpha_s k(s0 + s) ds is left to the quadrature.
        """
        rod = self.rod
        EJ = rod.EJ
        b, n = path._b, path._n
        s_nodes, w = self._nodes((path.xi_j - s0, b["xi"][n - 1] - s0))
        a0, aL, _ = self.ends(t)
        a_s = self.actuation.alpha_s(s_nodes, t)
        k = path.k_sorted(s0 + s_nodes)
        self.n_force += 1
        k0 = float(k[0])
        active = 0.5 * EJ * (aL * aL - a0 * a0) - EJ * float(np.dot(w, a_s * k))
        term = 0.5 * EJ * (k0 - a0) ** 2
        if self.tail == "paper":
            return FreePathForce(term, active, -rod.gamma * rod.L, k0, a0)
        return FreePathForce(0.0, active, -rod.gamma * rod.L, k0, a0, term)


class _Schedule:
    """alpha_s coefficients and end values at the instants a fixed-step solver asks for: i h (step
    instants) and i h + h/2 (RK4 midpoints, if half), up to the last step n_steps.

    With a vectorised separable form they are computed for blocks of instants at once (the
    coefficients depend on t only, not on the state); with a form that is not vectorised
    (form.vectorized False, e.g. the 'paper' steering term, whose evaluations may warn) one
    instant at a time; without a form from FreePathModel.ends.
    """

    BLOCK = 2048

    def __init__(self, model: FreePathModel, form, h: float, n_steps: int):
        self.model, self.form, self.h, self.n_last = model, form, h, n_steps
        self.block = self.BLOCK if getattr(form, "vectorized", True) else 1
        self._range = {False: (0, 0), True: (0, 0)}
        self._rows = {False: [], True: []}

    def _fill(self, i, half):
        h = self.h
        i1 = max(i + 1, min(i + self.block, self.n_last + 1))
        idx = np.arange(i, i1, dtype=float)
        C, a0, aL, atL = self.form.evaluate(idx * h + 0.5 * h if half else idx * h)
        self._range[half] = (i, i1)
        self._rows[half] = list(zip(C, a0.tolist(), aL.tolist(), atL.tolist()))

    def at(self, i: int, half: bool):
        """(c, alpha(0), alpha(L), alpha_t(L)) at t = i h (+ h/2 if half); c is None without a form."""
        if self.form is None:
            return (None,) + self.model.ends(i * self.h + 0.5 * self.h if half else i * self.h)
        i0, i1 = self._range[half]
        if not i0 <= i < i1:
            self._fill(i, half)
            i0 = i
        return self._rows[half][i - i0]


class _NodeLayouts:
    """FreePathModel's quadrature rule laid out for the solver's fast force evaluation.

    The base nodes always come first (a panel split by a moving breakpoint keeps its nodes, at
    weight 0), the nodes of its two (or three) sub-panels after them, so the array is not sorted.
    With a separable actuation the matrix w phi(s) of the base nodes is computed once per layout,
    and only the sub-panels' columns at each call: from an expansion in powers of the breakpoint's
    displacement when the form has derivatives, else directly.
    """

    def __init__(self, model: FreePathModel, form):
        self.model, self.form = model, form
        self.L = model.rod.L
        self.eps = 1e-9 * self.L
        self.br = model._base_list
        g = self.g = model.order
        s, w = model._base_nodes
        self.base_s, self.base_w, self.n0 = s, w, len(s)
        # [a, h] @ M gives a + h x_g (nodes) and h w_g (weights) of the sub-panel [a, a + h]
        self._Mn = np.vstack([np.ones(g), model.xg])
        self._Mw = np.vstack([np.zeros(g), model.wg])
        self._layouts = {}
        self.base = self._layout(-1, -1, 0)
        self._last_call = (None, None, self.base)   # the breakpoints of the last call and its layout
        # expansions of a split panel's nodes and weighted basis in powers of the breakpoint's
        # displacement d = b - b*, re-centred when |d| exceeds the radius (see _expansion)
        self._expand = form is not None and hasattr(form, "fill_derivatives")
        if self._expand:
            self._radius = 0.3 / form.kmax if form.kmax > 0 else math.inf
            self._powers = np.arange(self.N_TERMS, dtype=float)
            self._expansions = {}
            self._n_split = self._n_centre = 0

    def _layout(self, pj, pl, K):
        """Layout with panels pj, pl (-1: none) split into K sub-panels in all."""
        key = (pj, pl, K)
        lay = self._layouts.get(key)
        if lay is not None:
            return lay
        g, n0, form = self.g, self.n0, self.form
        s = np.concatenate([self.base_s, np.zeros(K * g)])
        w = np.concatenate([self.base_w, np.zeros(K * g)])
        for p in (pj, pl):
            if p >= 0:
                w[1 + p * g:1 + (p + 1) * g] = 0.0
        phiw = None
        if form is not None:
            phiw = np.zeros((form.nb, len(s)))
            form.fill_basis(self.base_s, phiw[:, :n0])
            phiw[:, :n0] *= w[:n0]
        lay = SimpleNamespace(s=s, w=w, phiw=phiw, s_sub=s[n0:], s_sub2=s[n0:].reshape(K, g),
                              w_sub=w[n0:], w_sub2=w[n0:].reshape(K, g),
                              phiw_sub=None if phiw is None else phiw[:, n0:])
        self._layouts[key] = lay
        return lay

    #: terms of the expansions: with kmax |d| <= 0.3 the first term left out, 0.3^16/16!, is 2e-22
    #: of the basis' scale; a polynomial basis of degree <= 14 (times the weights, linear in b) is
    #: reproduced exactly
    N_TERMS = 16

    def _expansion(self, p, b):
        """(b*, E) for panel p split at b: [nodes, w phi] of its two sub-panels = sum_n d^n E[n],
        d = b - b*; a new centre b* = b when |d| > radius."""
        ex = self._expansions.get(p)
        if ex is not None and abs(b - ex[0]) <= self._radius:
            return ex
        self._n_centre += 1
        g, nb, M = self.g, self.form.nb, self.N_TERMS
        xg, wg = self.model.xg, self.model.wg
        e0, e1 = self.br[p], self.br[p + 1]
        # sub-panels [e0, b], [b, e1]: nodes N* + d N1, weights W* + d W1
        Ns = np.concatenate([e0 + (b - e0) * xg, b + (e1 - b) * xg])
        N1 = np.concatenate([xg, 1.0 - xg])
        Ws = np.concatenate([(b - e0) * wg, (e1 - b) * wg])
        W1 = np.concatenate([wg, -wg])
        D = np.empty((M, nb, 2 * g))
        self.form.fill_derivatives(Ns, D)
        fact = np.cumprod(np.concatenate([[1.0], np.arange(1.0, M)]))
        A = D * (N1[None, :] ** np.arange(M)[:, None] / fact[:, None])[:, None, :]   # Taylor terms
        Pw = A * Ws
        Pw[1:] += A[:-1] * W1
        E = np.zeros((M, 2 * g + nb * 2 * g))
        E[0, :2 * g], E[1, :2 * g] = Ns, N1
        E[:, 2 * g:] = Pw.reshape(M, -1)
        ex = (b, E)
        self._expansions[p] = ex
        return ex

    def _panel(self, b):
        """The base panel a breakpoint b (body coordinate) splits, or -1 (outside (0, L) or on an
        edge up to 1e-9 L, as FreePathModel.extra_breaks)."""
        eps, br = self.eps, self.br
        if eps < b < self.L - eps:
            i = bisect.bisect_left(br, b)
            if br[i - 1] < b - eps and br[i] > b + eps:
                return i - 1
        return -1

    def layout(self, bj, bl):
        """The node layout for the breakpoints at the junction (bj) and the last stored node (bl)."""
        last = self._last_call
        if bj == last[0] and bl == last[1]:
            return last[2]              # the same sub-panels (RK4's two midpoint stages, often)
        pj, pl = self._panel(bj), self._panel(bl)
        if pl >= 0 and pj >= 0 and abs(bl - bj) <= self.eps:
            pl = -1                                   # (almost) on the junction: not a new edge
        if pj < 0 and pl < 0:
            return self.base
        br = self.br
        if pj != pl and self._expand:
            self._n_split += 1
            # one breakpoint per panel: the expansions (unless they re-centre too often, when the
            # breakpoint moves by more than the radius between calls)
            if self._n_split < 64 or 8 * self._n_centre < self._n_split:
                lay = self._layout(pj, pl, (pj >= 0) * 2 + (pl >= 0) * 2)
                g2 = 2 * self.g
                off = 0
                for p, b in ((pj, bj), (pl, bl)) if pj < pl else ((pl, bl), (pj, bj)):
                    if p < 0:
                        continue
                    bs, E = self._expansion(p, b)
                    y = np.power(b - bs, self._powers).dot(E)
                    lay.s_sub[off:off + g2] = y[:g2]
                    lay.phiw_sub[:, off:off + g2] = y[g2:].reshape(-1, g2)
                    off += g2
                self._last_call = (bj, bl, lay)
                return lay
        if pj == pl:
            lo_b, hi_b = (bj, bl) if bj < bl else (bl, bj)
            e0, e1 = br[pj], br[pj + 1]
            ah = [(e0, lo_b - e0), (lo_b, hi_b - lo_b), (hi_b, e1 - hi_b)]
            lay = self._layout(pj, -1, 3)
        elif pj < 0 or pl < 0:
            p, b = (pl, bl) if pj < 0 else (pj, bj)
            e0, e1 = br[p], br[p + 1]
            ah = [(e0, b - e0), (b, e1 - b)]
            lay = self._layout(pj, pl, 2)
        else:
            (p, b), (q, c) = ((pj, bj), (pl, bl)) if pj < pl else ((pl, bl), (pj, bj))
            e0, e1, f0, f1 = br[p], br[p + 1], br[q], br[q + 1]
            ah = [(e0, b - e0), (b, e1 - b), (f0, c - f0), (c, f1 - c)]
            lay = self._layout(pj, pl, 4)
        ah = np.array(ah)
        np.dot(ah, self._Mn, out=lay.s_sub2)
        np.dot(ah, self._Mw, out=lay.w_sub2)
        if self.form is not None:
            ph = lay.phiw_sub
            self.form.fill_basis(lay.s_sub, ph)
            np.multiply(ph, lay.w_sub, out=ph)
        self._last_call = (bj, bl, lay)
        return lay


# ------------------------------------------------------------------------------------------
# Solution
# ------------------------------------------------------------------------------------------
class FreePathSolution:
    """Solution of a free-path problem (same protocol as continuum.channel.ChannelSolution).

    status: 'completed' (reached t_end) or 'stalled' (s0' reached 0: the head-first assumption
    (headfirst) fails); message says more. The solution up to t_final is kept in both cases.
    """

    def __init__(self, problem, model: FreePathModel, store: _NodeStore, t, s0, v, a, terms,
                 status: str, message: str, dt: float, v0: float):
        self.problem, self.model, self._store = problem, model, store
        self.rod, self.actuation = problem.rod, problem.actuation
        self.t, self.s0, self.s0_dot, self.s0_ddot = t, s0, v, a
        self._terms = terms
        self.status, self.message, self.dt, self.s0dot_initial = status, message, dt, v0
        self.xi_j = problem.s0_init + problem.rod.L
        self.n_steps = len(t) - 1

    @property
    def t_final(self) -> float:
        return float(self.t[-1])

    @property
    def created_path(self) -> CreatedPath:
        """The whole path: initial path from s0_init, then every node the head created."""
        return CreatedPath(self.problem.initial_path, self.problem.s0_init, self.xi_j, self._store.b,
                           self._store.n)

    @property
    def driving_terms(self) -> dict:
        """Driving force split in time at the step instants: arrays t, tail, active, friction [N].

        m s0'' = tail + active + friction. tail_drag [N] is (EJ/2)(k(s0) - alpha(0))^2 when
        tail = 'free' (the term left out, taken by the tail layer's drag), zero for 'paper'.
        """
        return {"t": self.t.copy(), "tail": self._terms[0].copy(), "active": self._terms[1].copy(),
                "friction": self._terms[2].copy(), "tail_drag": self._terms[3].copy()}

    def _check_t(self, t):
        require(math.isfinite(t) and -1e-12 <= t <= self.t_final + 1e-9 * max(1.0, self.t_final), "t", t,
                f"within the solved interval [0, {self.t_final:.9g}] s")

    def _interp(self, t):
        """s0, s0' at t by cubic Hermite interpolation between steps, and the step index."""
        self._check_t(t)
        t = min(max(t, 0.0), self.t_final)
        i = int(min(max(np.searchsorted(self.t, t, side="right") - 1, 0), self.n_steps - 1 if self.n_steps else 0))
        if self.n_steps == 0:
            return float(self.s0[i]), float(self.s0_dot[i]), i, True
        # an instant within round-off of a step is the step: a head piece of length ~1e-16 m
        # would carry k_ss ~ (round-off of k)/length^2
        h = self.t[i + 1] - self.t[i]
        if t - self.t[i] <= 1e-9 * h:
            return float(self.s0[i]), float(self.s0_dot[i]), i, True
        if self.t[i + 1] - t <= 1e-9 * h:
            return float(self.s0[i + 1]), float(self.s0_dot[i + 1]), i + 1, True
        tau = (t - self.t[i]) / h
        s = CreatedPath._hermite(tau, h, self.s0[i], self.s0_dot[i], self.s0[i + 1], self.s0_dot[i + 1], 0)
        v = CreatedPath._hermite(tau, h, self.s0_dot[i], self.s0_ddot[i], self.s0_dot[i + 1],
                                 self.s0_ddot[i + 1], 0)
        return float(s), float(v), i, False

    def path_at(self, t: float) -> CreatedPath:
        """The path as it is at time t: nodes laid down until t, plus the head piece to s0(t) + L."""
        s0, v, i, on_step = self._interp(t)
        path = CreatedPath(self.problem.initial_path, self.problem.s0_init, self.xi_j, self._store.b, i + 1)
        if on_step:
            return path
        # the end values the solver uses (FreePathModel.ends: a steering term's head values from its
        # condition, not from the sum of its large coefficients, whose round-off k_ss would amplify)
        _, aL, atL = self.model.ends(t)
        return path.with_head(s0 + self.rod.L, aL, atL / v)

    def state(self, t: float):
        """(s0, s0', s0'', friction_density) at time t; friction_density = gamma (sliding head first).

        Between steps s0, s0' are cubic Hermite interpolants and s0'' = F/m is evaluated there.
        """
        s0, v, i, on_step = self._interp(t)
        if on_step:
            a = float(self.s0_ddot[i])
        else:
            a = self.model.force(t, s0, self.path_at(t)).total / self.rod.m
        return s0, v, a, self.rod.gamma

    def sample(self, times):
        """Arrays s0, s0', s0'' at the given times."""
        out = np.array([self.state(float(t))[:3] for t in np.atleast_1d(times)])
        return out[:, 0], out[:, 1], out[:, 2]

    def s0_at(self, times):
        """Arrays s0, s0' at the given times: state()'s cubic Hermite interpolants evaluated for all
        times at once (no s0'', whose force integral between steps dominates sample()'s cost)."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        bad = ~(np.isfinite(t) & (t >= -1e-12) & (t <= self.t_final + 1e-9 * max(1.0, self.t_final)))
        if bad.any():
            self._check_t(float(t[bad][0]))
        t = np.clip(t, 0.0, self.t_final)
        if self.n_steps == 0:
            return np.full(t.shape, float(self.s0[0])), np.full(t.shape, float(self.s0_dot[0]))
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.n_steps - 1)
        t0, t1 = self.t[i], self.t[i + 1]
        h = t1 - t0
        a, b = self.s0[i], self.s0[i + 1]
        va, vb = self.s0_dot[i], self.s0_dot[i + 1]
        tau = (t - t0) / h
        s = CreatedPath._hermite(tau, h, a, va, b, vb, 0)
        v = CreatedPath._hermite(tau, h, va, self.s0_ddot[i], vb, self.s0_ddot[i + 1], 0)
        lo, hi = t - t0 <= 1e-9 * h, t1 - t <= 1e-9 * h        # an instant within round-off of a step
        s = np.where(lo, a, np.where(hi, b, s))
        v = np.where(lo, va, np.where(hi, vb, v))
        return s, v

    def fields(self, t: float, n_panels: int = 400) -> Fields:
        """N, H, f, M and the body's shape at t (continuum.fields.reconstruct on the created path).

        tail = 'free': the tail term is taken by a longitudinal drag D = (EJ/2)(k(s0) - alpha(0))^2
        at the tail (see docs/freepath.md), so N(0) = -EJ (k(s0) - alpha(0)) k(s0) + D: N and f are
        shifted by D and k D; extra['tail_drag'] holds D.
        """
        s0, v, a, phi = self.state(t)
        path = self.path_at(t)
        fl = reconstruct(path, self.rod, self.actuation, t, s0, v, a, phi, n_panels=n_panels)
        D = 0.0
        if self.problem.tail == "free":
            D = 0.5 * self.rod.EJ * (fl.k[0] - fl.alpha[0]) ** 2
            N = fl.N + D
            fl = replace(fl, N=N, f=fl.f + fl.k * D, residual_L=float(N[-1] + fl.M[-1] * fl.k[-1]))
        fl.extra.update({"tail": self.problem.tail, "tail_drag": float(D)})
        return fl

    def head_xy(self, times) -> np.ndarray:
        """Head positions Gamma(s0(t) + L) at the given times, shape (len(times), 2) [m]."""
        out = []
        for t in np.atleast_1d(times):
            s0 = self._interp(float(t))[0]
            out.append(self.path_at(float(t)).point(np.array([s0 + self.rod.L]))[0])
        return np.array(out)

    def body_xy(self, t: float, n: int = 201) -> np.ndarray:
        """The body's centreline at t, shape (n, 2) [m] (s uniform on [0, L])."""
        s0 = self._interp(float(t))[0]
        return self.path_at(t).point(s0 + np.linspace(0.0, self.rod.L, n))


class _Stage:
    """The solver's force evaluation on its node store, and its state.

    stage(i, half, s, v) gives (m s0'', (tail, active, friction, tail_drag)) at the instant i h
    (+ h/2 if half) with the tail at s and speed v, or None if not head first. State: lo (first
    node of the search window, set by the solver), head_n (store.n while the last node's row of P
    holds a head piece), n_force (evaluations) and the schedule of actuation values.
    """

    def __init__(self, model: FreePathModel, store: _NodeStore, initial_path, xi_j: float, h: float,
                 n_steps: int, stall_speed: float):
        rod, act = model.rod, model.actuation
        L = rod.L
        form = separable_form(act, L)
        self.schedule = _Schedule(model, form, h, n_steps)
        drive = _NodeLayouts(model, form)
        self.layout, self.base_layout = drive.layout, drive.base
        self.store, self.xi_j, self.h, self.stall_speed = store, xi_j, h, stall_speed
        self.L, self.m, self.EJ = L, rod.m, rod.EJ
        self.friction, self.paper = -rod.gamma * L, model.tail == "paper"
        self.lo = self.head_n = self.n_force = 0
        self.b_min, self.b_max = 1e-9 * L, L - 1e-9 * L   # breakpoints outside (b_min, b_max) split nothing
        self.initial_k, self.alpha_s = initial_path.k, act.alpha_s
        self.clip_initial = math.isfinite(getattr(initial_path, "xi_max", math.inf))

    def __call__(self, i, half, s, v):
        """The path is the stored nodes plus, when the head is beyond the last node, a head piece to
        s + L (_set_head_piece); the force is FreePathModel.force's quadrature (_NodeLayouts)."""
        if not v > self.stall_speed:
            return None
        c, a0, aL, atL = self.schedule.at(i, half)
        if not self._set_head_piece(s, v, aL, atL):
            return None   # the head went back over created nodes: not head first
        self.n_force += 1
        lay, k = self._curvature(s)
        return self._terms(lay, k, c, a0, aL, i, half)

    def _set_head_piece(self, s, v, aL, atL) -> bool:
        """Write the head piece from the last node to xe = s + L into the last node's row of P:
        k = alpha(L, t), k_s = alpha_t(L, t)/v (steering_wheel); False if xe is behind that node."""
        store, L = self.store, self.L
        n, P = store.n, store.P
        x_last, k_last, d_last = store._last[:3]
        xe = s + L
        if xe > x_last + 1e-15 * L:
            hh = xe - x_last
            dke = atL / v
            slope = (aL - k_last) / hh
            P[n, 3] = (3 * slope - 2 * d_last - dke) / hh
            P[n, 4] = (d_last + dke - 2 * slope) / hh ** 2
            self.head_n = n
        elif xe < x_last - 1e-12 * L:
            return False
        elif self.head_n == n:
            P[n, 3] = P[n, 4] = 0.0
            self.head_n = 0
        return True

    def _curvature(self, s):
        """The node layout for the tail at s and k(s + node) of the path: one search in the window
        of created nodes and one gather of piece coefficients."""
        store, xi_j, L = self.store, self.xi_j, self.L
        n, P, lo = store.n, store.P, self.lo
        x_last = store._last[0]
        bj, bl = xi_j - s, x_last - s
        lay = self.base_layout if bj <= self.b_min and bl >= self.b_max else self.layout(bj, bl)
        x = lay.s + s
        if s + L <= xi_j:
            return lay, self.initial_k(x)
        # piece of node j = lo + jj - 1, in row lo + jj of P (x >= xi[lo]: the window starts
        # behind the tail, and no stage moves the tail back)
        jj = store.xi[lo:n].searchsorted(x, side="right")
        x0, k, dk, c2, c3 = P[lo:].take(jj, axis=0).T
        d = x - x0
        c3 *= d
        c3 += c2
        c3 *= d
        c3 += dk
        c3 *= d
        k += c3
        if s < xi_j:
            # nodes on the initial path, before the junction (the created-path values there
            # come from row 0 of P: finite, and discarded); clipped into its domain
            np.copyto(k, self.initial_k(np.minimum(x, xi_j) if self.clip_initial else x), where=x < xi_j)
        return lay, k

    def _terms(self, lay, k, c, a0, aL, i, half):
        """m s0'' and the terms of F (s0snake): EJ int alpha_s alpha = (EJ/2)(alpha(L)^2 - alpha(0)^2)
        exactly, EJ int alpha_s k by the quadrature (one matrix-vector product with a form)."""
        EJ = self.EJ
        if c is not None:
            q = float(c.dot(lay.phiw.dot(k)))
        else:
            h = self.h
            q = float(np.dot(lay.w, self.alpha_s(lay.s, i * h + 0.5 * h if half else i * h) * k))
        k0 = float(k[0])
        term = 0.5 * EJ * (k0 - a0) ** 2
        active = 0.5 * EJ * (aL * aL - a0 * a0) - EJ * q
        friction, m = self.friction, self.m
        if self.paper:
            return (term + active + friction) / m, (term, active, friction, 0.0)
        return (0.0 + active + friction) / m, (0.0, active, friction, term)


def _stage_function(model: FreePathModel, store: _NodeStore, initial_path, xi_j: float, h: float,
                    n_steps: int, stall_speed: float):
    """(stage, state) of the solver's force evaluation: the same _Stage object twice."""
    stage = _Stage(model, store, initial_path, xi_j, h, n_steps, stall_speed)
    return stage, stage


# ------------------------------------------------------------------------------------------
# The solver
# ------------------------------------------------------------------------------------------
def check_compatibility(problem, s0dot: float | None = None, rtol: float = 1e-6, samples: int = 257):
    """Check the compatibility conditions (extra) at t = 0 and return their relative defects.

    K(L) = alpha(L, 0) and K_s(L) s0'(0) = alpha_t(L, 0), with K(s) = k(s0_init + s) of the initial
    path. The defects are relative to scales sampled on the body: max(|K|, |alpha(., 0)|, 1/L) for
    the first, and max(|K_s| s0', |alpha_t(., 0)|, that scale times s0'/L) for the second.
    Raises ParameterError naming the violated condition if a defect exceeds rtol.
    """
    rod, path, act = problem.rod, problem.initial_path, problem.actuation
    L = rod.L
    v0 = problem.s0dot_init if s0dot is None else s0dot
    s = np.linspace(0.0, L, samples)
    xi = problem.s0_init + s
    try:
        K, Ks = path.k(xi), path.k_s(xi)
    except PathDomainError as exc:
        raise ParameterError(f"invalid parameter initial_path: it must cover [s0_init, s0_init + L] = "
                             f"[{xi[0]:g}, {xi[-1]:g}] m ({exc})") from None
    a0, at0 = act.alpha(s, 0.0), act.alpha_t(s, 0.0)
    scale_k = max(np.abs(K).max(), np.abs(a0).max(), 1.0 / L)
    d1 = abs(K[-1] - a0[-1]) / scale_k
    scale_d = max(np.abs(Ks).max() * v0, np.abs(at0).max(), scale_k * v0 / L)
    d2 = abs(Ks[-1] * v0 - at0[-1]) / scale_d
    if d1 > rtol:
        raise ParameterError(
            f"incompatible initial data (extra): K(L) = {K[-1]:.9g} 1/m but alpha(L, 0) = {a0[-1]:.9g} 1/m; "
            f"they differ by {abs(K[-1] - a0[-1]):.3g} 1/m = {d1:.3g} of the curvature scale {scale_k:.3g} 1/m "
            f"(tolerance {rtol:g}). The head must start with the curvature its actuation prescribes.")
    if d2 > rtol:
        raise ParameterError(
            f"incompatible initial data (extra): K_s(L) s0'(0) = {Ks[-1] * v0:.9g} 1/(m s) but alpha_t(L, 0) = "
            f"{at0[-1]:.9g} 1/(m s); they differ by {abs(Ks[-1] * v0 - at0[-1]):.3g} 1/(m s) = {d2:.3g} of the "
            f"scale {scale_d:.3g} 1/(m s) (tolerance {rtol:g}). Use perturb= to disturb s0'(0) on purpose.")
    return d1, d2


def _with_perturb(problem, perturb):
    """The problem whose initial speed the solver uses: problem itself, or (pass-through of
    solve_free_path's perturb) a copy with that perturb."""
    if perturb is None or perturb == getattr(problem, "perturb", 0.0):
        return problem
    require_finite("perturb", perturb)
    require(perturb > -1, "perturb", perturb, "> -1 (s0'(0) = s0dot_init (1 + perturb) must stay > 0)")
    if is_dataclass(problem):
        return replace(problem, perturb=float(perturb))
    out = copy.copy(problem)
    out.perturb = float(perturb)
    return out


def _check_options(problem, dt, extra_rtol, stall_speed, method) -> FixedStepMethod:
    """Refuse bad solver options and unsupported problems (ParameterError); the time method."""
    rod = problem.rod
    for nm, val in (("dt", dt), ("extra_rtol", extra_rtol), ("stall_speed", stall_speed)):
        require_finite(nm, val)
    require(dt > 0, "dt", dt, "> 0 s")
    require(extra_rtol > 0, "extra_rtol", extra_rtol, "> 0")
    require(stall_speed >= 0, "stall_speed", stall_speed, ">= 0 m/s")
    stepper = get_method(method)
    if rod.rhoA <= 0:
        raise ParameterError("invalid parameter rhoA = 0: the quasi-static free-path problem (F = 0) is "
                             "ill-posed for these actuations (double roots appear); give the rod a mass")
    if rod.rhoJ > 0:
        raise ParameterError(f"invalid parameter rhoJ = {rod.rhoJ!r}: solve_free_path supports rhoJ = 0 only "
                             f"(the rotary inertia terms R, Q of (s0snake) are not implemented)")
    require(problem.s0dot_init > 0, "s0dot_init", problem.s0dot_init, "> 0 m/s (head first, (headfirst))")
    tail = getattr(problem, "tail", "paper")
    require(tail in ("paper", "free"), "tail", tail, "'paper' or 'free'")
    perturb = getattr(problem, "perturb", 0.0)
    require_finite("perturb", perturb)
    require(perturb > -1, "perturb", perturb, "> -1 (s0'(0) = s0dot_init (1 + perturb) must stay > 0)")
    check_compatibility(problem, rtol=extra_rtol)
    return stepper


def _march(stepper: FixedStepMethod, stage: _Stage, store: _NodeStore, L: float, s0: float, v: float,
           h: float, n_steps: int, stall_speed: float):
    """Advance (s0, s0') by n_steps fixed steps of stepper, appending a created node per step.

    Returns the step instants' t, s0, s0', s0'', force terms, status, message (None when completed)
    and the largest search window (nodes). Stops with status 'stalled' when s0' <= stall_speed (headfirst).
    """
    def accel(i, half, s, vs):
        r = stage(i, half, s, vs)
        return None if r is None else r[0]

    t = 0.0
    a, term = stage(0, False, s0, v)
    status, message = "completed", None
    ts, S, Vv, A, terms = [t], [s0], [v], [a], [term]
    window, i = 1, 0
    while i < n_steps:
        new = stepper.step(accel, i, h, s0, v, Vv, A)
        if new is None or not new[1] > stall_speed:
            status, message = "stalled", _stall_message(new, stall_speed, t, s0, v, A[i])
            break
        s_new, v_new = new
        if not (math.isfinite(s_new) and math.isfinite(v_new)):
            raise SolverError(f"free-path integration produced a non-finite state at t = {t + h:.9g} s "
                              f"(step {i + 1}): s0 = {s_new!r}, s0' = {v_new!r}")
        i += 1
        t = i * h
        s0, v = s_new, v_new
        coef = stage.schedule.at(i, False)
        store.append(s0 + L, coef[2], coef[3] / v)        # (steering_wheel): k = alpha(L), k_s = alpha_t(L)/s0'
        xi_nodes, n, lo = store.xi, store.n, stage.lo
        while lo + 1 < n - 1 and xi_nodes[lo + 1] <= s0:
            lo += 1                                       # nodes behind the tail leave the window
        stage.lo = lo
        window = max(window, n - lo)
        a, term = stage(i, False, s0, v)
        for lst, val in ((ts, t), (S, s0), (Vv, v), (A, a), (terms, term)):
            lst.append(val)
        if not math.isfinite(a):
            raise SolverError(f"free-path driving force is not finite at t = {t:.9g} s (step {i})")
    return ts, S, Vv, A, terms, status, message, window


def _stall_message(new, stall_speed, t, s0, v, a) -> str:
    end = "" if new is None else f", s0' = {new[1]:.3g} m/s at the step's end"
    return (f"stalled: s0' fell to {stall_speed:g} m/s or below during the step from t = {t:.9g} s "
            f"(s0 = {s0:.9g} m, s0' = {v:.6g} m/s, s0'' = {a:.6g} m/s^2{end}): the head-first "
            f"assumption (headfirst) fails; the solution is kept up to t = {t:.9g} s")


def solve_free_path(problem, dt: float = 1e-3, perturb: float | None = None, panels: int = 16, order: int = 8,
                    extra_rtol: float = 1e-6, stall_speed: float = 0.0, method: str = "rk4") -> FreePathSolution:
    """Direct free-path problem: integrate m s0'' = F (s0snake) from t = 0 to problem.t_end.

    Parameters
    ----------
    problem : FreePathProblem
        rod (rhoA > 0, rhoJ = 0), initial_path (K(s) = k(s0_init + s)), actuation alpha(s, t),
        s0dot_init > 0, t_end, s0_init, tail ('paper': (s0snake); 'free': without the tail term),
        perturb (s0'(0) = s0dot_init (1 + perturb), for stability studies). The compatibility
        (extra) is checked with the undisturbed s0dot_init; the first created node takes
        k_s = alpha_t(L, 0)/s0'(0), so k_s jumps at the junction by K_s(L) perturb/(1 + perturb) (a
        point lateral force in f there; s0 is unaffected: F does not use k_s).
    dt : float
        Fixed time step, s. It is shortened so that t_end is a whole number of steps.
    perturb : float, optional
        A pass-through for problem.perturb: when given (and different), the problem is solved with
        this perturb instead (dataclasses.replace), and the solution's problem carries it.
    panels, order : int
        Composite Gauss-Legendre rule over the body (plus the breakpoints of FreePathModel).
    extra_rtol : float
        Relative tolerance of the compatibility check (extra); see check_compatibility.
    stall_speed : float
        The run stops ('stalled') when s0' <= stall_speed, m/s (default 0: (headfirst)).
    method : str
        A name in continuum.time_methods.METHODS: 'rk4' (classical Runge-Kutta, four force
        evaluations per step, the intermediate stages with a head piece from the last node to the
        stage's head) or 'ab4' (Adams-Bashforth 4 started by three RK4 steps, one evaluation per
        step, about 4 times cheaper; both fourth order).

    Returns
    -------
    FreePathSolution
        status 'completed', or 'stalled' with the solution up to the last step with s0' > 0.

    Raises
    ------
    ParameterError
        rhoA = 0 (the quasi-static problem F = 0 is ill-posed), rhoJ > 0 (not implemented: the
        rotary terms R, Q of (s0snake) are left out), s0'(0) <= 0, an unknown method, or (extra)
        violated.
    SolverError
        A non-finite state (NaN/inf) appeared; the message gives t and the step.
    """
    problem = _with_perturb(problem, perturb)
    stepper = _check_options(problem, dt, extra_rtol, stall_speed, method)
    rod, act, ip = problem.rod, problem.actuation, problem.initial_path
    L = rod.L
    t_end = float(problem.t_end)
    n_steps = max(1, int(math.ceil(t_end / dt - 1e-9)))
    require(n_steps < 50_000_000, "dt", dt, f"large enough for at most 5e7 steps to t_end = {t_end:g} s")
    h = t_end / n_steps
    model = FreePathModel(rod, act, tail=getattr(problem, "tail", "paper"), panels=panels, order=order)
    v0 = problem.s0dot_init * (1.0 + getattr(problem, "perturb", 0.0))
    s0_0 = float(problem.s0_init)
    xi_j = s0_0 + L
    x = np.array([xi_j])
    store = _NodeStore(min(n_steps + 2, 1 << 20))
    store.first(xi_j, float(ip.k(x)[0]), float(act.alpha_t(np.array([L]), 0.0)[0]) / v0,
                float(ip.theta(x)[0]), np.asarray(ip.point(x)[0], dtype=float))
    stage = _Stage(model, store, ip, xi_j, h, n_steps, stall_speed)
    ts, S, Vv, A, terms, status, message, window = _march(stepper, stage, store, L, s0_0, v0, h, n_steps,
                                                          stall_speed)
    model.n_force += stage.n_force
    if message is None:
        message = f"reached t_end = {t_end:g} s in {n_steps} steps of {h:.6g} s ({stepper.name})"
    sol = FreePathSolution(problem, model, store, np.array(ts), np.array(S), np.array(Vv), np.array(A),
                           np.array(terms, dtype=float).T.copy(), status, message, h, v0)
    sol.max_window_nodes = window
    sol.method = stepper.name
    return sol


# ------------------------------------------------------------------------------------------
# A turning case
# ------------------------------------------------------------------------------------------
def turn_problem(rod: Rod | None = None, V: float = 0.1, amplitude: float = 18.5, wavelength: float | None = None,
                 bias: float = 2.0, ramp_time: float = 1.0, t_end: float = 4.0, tail: str = "paper",
                 theta0: float = 0.0) -> FreePathProblem:
    """A straight rod launched head first at V, steered by a biased travelling wave.

    alpha = r(t) [amplitude sin(2 pi (s + V t)/wavelength) + bias] (continuum.actuation.TravellingWave,
    C^2 ramp r over ramp_time), so (extra) holds on the straight initial path (alpha(L, 0) = 0 and
    alpha_t(L, 0) = 0); the head's curvature carries the bias, and the created path turns.

    Parameters
    ----------
    rod : Rod, default Rod.snake(mu=0) (frictionless: see docs/freepath.md, a straight rod under the
        snake's friction stops within 0.1 s, before it has created any path)
    V : initial speed, m/s.  amplitude : 1/m.  wavelength : m, default L/3.  bias : 1/m.
    ramp_time : s.  t_end : s.  tail : 'paper' or 'free'.  theta0 : initial heading, rad.
    """
    rod = Rod.snake(mu=0.0) if rod is None else rod
    wavelength = rod.L / 3 if wavelength is None else wavelength
    act = TravellingWave(amplitude, wavelength, V, bias=bias, ramp_time=ramp_time)
    return FreePathProblem(rod, Straight(theta_ref=theta0), act, s0dot_init=V, t_end=t_end, tail=tail)
