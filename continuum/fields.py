"""Reconstruction of the internal and external forces along the rod at one instant.

Given the path (prescribed, or created in the free-path case), s0, s0', s0'' and alpha:
  H from (eqc3)/(eqs3):  H = -EJ (k_s - alpha_s) + rhoJ (k s0'' + k_s s0'^2)
  N from (eqc1)/(eqs1) integrated from the boundary condition at s = 0 ((BCc)/(BCs)):
     N(s) = int_0^s [rhoA s0'' + phi_f + k H] dl - EJ (k(s0) - alpha(0,t)) k(s0)
  f from (eqc2)/(eqs2):  f = k N + H_s - rhoA k s0'^2
phi_f is the longitudinal friction term of (eqc1) in N/m: gamma Sgn(s0') when sliding, the
static value when stuck. The s = L condition, N(L) + EJ (k(s0+L) - alpha(L,t)) k(s0+L) = 0,
is not imposed: its value is returned as residual_L [N], a check of the solution.

Sign convention: the environment exerts -f b on the rod, b = e3 x R_s its left normal
(the paper's -f R_s^perp); f > 0 means the rod pushes the environment to its left.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .numerics import composite_nodes
from .rod import Rod


@dataclass
class Fields:
    """Fields along the body at time t; arrays over the body coordinate s [m]."""

    t: float
    s0: float
    s0_dot: float
    s0_ddot: float
    friction_density: float   # phi_f of (eqc1), N/m
    s: np.ndarray
    xi: np.ndarray            # path coordinate s0 + s, m
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray         # rad
    k: np.ndarray             # 1/m
    alpha: np.ndarray         # 1/m
    M: np.ndarray             # bending moment EJ (k - alpha), N m   (a01)
    N: np.ndarray             # tension, N
    H: np.ndarray             # shear force, N
    f: np.ndarray             # lateral multiplier, N/m
    residual_L: float         # N(L) + EJ (k - alpha) k at s = L, N
    extra: dict = field(default_factory=dict)

    def end_loads(self) -> dict:
        """Concentrated loads the environment applies on the rod at its ends for this solution to
        hold: at the tail the force -(N(0) a + H(0) b) and the couple -M(0); at the head N(L) a + H(L) b
        and the couple +M(L) (N(L) = M(L) = 0 in the free-path case, (BCs)). The lateral components
        (along b) are tail_force = -H(0) and head_force = +H(L) [N]; couples in N m, counter-clockwise."""
        return {"tail_force": float(-self.H[0]), "head_force": float(self.H[-1]),
                "tail_axial_force": float(-self.N[0]), "head_axial_force": float(self.N[-1]),
                "tail_couple": float(-self.M[0]), "head_couple": float(self.M[-1])}

    def to_dict(self) -> dict:
        d = {"t": self.t, "s0": self.s0, "s0_dot": self.s0_dot, "s0_ddot": self.s0_ddot}
        for name in ("s", "x", "y", "theta", "k", "alpha", "M", "N", "H", "f"):
            d[name] = np.asarray(getattr(self, name)).tolist()
        d["residual_L"] = self.residual_L
        d["end_loads"] = self.end_loads()
        d.update(self.extra)
        return d


@lru_cache(maxsize=16)
def _body_grid(L: float, n_panels: int, order: int = 8):
    """The uniform body grid s and the nodes and weights of numerics.cumulative_integral on it
    (read-only: shared by every reconstruction on the same grid)."""
    s = np.linspace(0.0, L, n_panels + 1)
    nodes, weights = composite_nodes(s, order)
    for a in (s, nodes, weights):
        a.setflags(write=False)
    return s, nodes, weights


def _jet(path, xi, names):
    """The path's values named in names at xi: one location of xi among the pieces where the path
    has it (CreatedPath.jet), else one call of each method."""
    jet = getattr(path, "jet", None)
    if jet is not None:
        return jet(xi, names)
    return tuple(getattr(path, w)(xi) for w in names)


def reconstruct(path, rod: Rod, actuation, t: float, s0: float, s0_dot: float, s0_ddot: float,
                friction_density: float, n_panels: int = 400) -> Fields:
    """N, H, f, M and the body's shape at time t on a uniform grid of n_panels + 1 points."""
    EJ, rhoA, rhoJ, L = rod.EJ, rod.rhoA, rod.rhoJ, rod.L
    s, sn, wn = _body_grid(L, n_panels)

    def H_of(sv, k, ks):
        H = -EJ * (ks - actuation.alpha_s(sv, t))
        if rhoJ:
            H = H + rhoJ * (k * s0_ddot + ks * s0_dot ** 2)
        return H

    k0 = float(path.k(np.array([s0]))[0])
    a0 = float(actuation.alpha(np.array([0.0]), t)[0])
    N0 = -EJ * (k0 - a0) * k0
    # int_0^s dN by numerics.cumulative_integral's arithmetic, on the cached nodes sn of s
    kn, ksn = _jet(path, s0 + sn, ("k", "k_s"))
    dN = rhoA * s0_ddot + friction_density + kn * H_of(sn, kn, ksn)
    N = np.empty_like(s)
    N[0] = 0.0
    np.cumsum((wn * dN).reshape(n_panels, -1).sum(axis=1), out=N[1:])
    N = N0 + N
    xi = s0 + s
    k, ks, kss, theta, pts = _jet(path, xi, ("k", "k_s", "k_ss", "theta", "point"))
    alpha = actuation.alpha(s, t)
    H = H_of(s, k, ks)
    Hs = -EJ * (kss - actuation.alpha_ss(s, t))
    if rhoJ:
        Hs = Hs + rhoJ * (ks * s0_ddot + kss * s0_dot ** 2)
    f = k * N + Hs - rhoA * k * s0_dot ** 2
    M = EJ * (k - alpha)
    residual_L = float(N[-1] + M[-1] * k[-1])
    return Fields(t=float(t), s0=float(s0), s0_dot=float(s0_dot), s0_ddot=float(s0_ddot),
                  friction_density=float(friction_density), s=s.copy(), xi=xi, x=pts[:, 0], y=pts[:, 1],
                  theta=theta, k=k, alpha=alpha, M=M, N=N, H=H, f=f, residual_L=residual_L)
