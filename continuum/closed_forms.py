"""Closed-form solutions of the channel problem (Section 3): spiral (U), (W), (V), the fields of
alpha_1, alpha_2, alpha_bend, alpha_act, and the printed forms that the paper gets wrong.

All fields follow from (eqc1)-(eqc3) with (BCc) and rhoJ = 0, for the prescribed motions
s0 = s_in - V t (spiral, sliding inward) and s0 = V t (sinusoid, n whole waves on the body).
Lateral force: f = k N + H_s - rhoA k s0'^2 of (eqc2); `inertial=False` drops the rhoA V^2
term, as the paper does for its figures. SI units; s is the body coordinate in [0, L] m, t in s.

`params` is any object with the gait's attributes: K, V, s_in for the spiral (e.g. an Alpha1 or
Alpha2 actuation, or SpiralInward); zeta, n, V and optionally phase0 for the sinusoid (e.g. an
AlphaBend or AlphaAct actuation, or SinusoidGait).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .rod import Rod, require, require_finite


@dataclass(frozen=True)
class SpiralInward:
    """Spiral gait of Section 3(b): k = K/xi, s0 = s_in - V t (V > 0 inward)."""

    K: float
    V: float
    s_in: float

    def __post_init__(self):
        for name in ("K", "V", "s_in"):
            require_finite(name, getattr(self, name))
        require(self.K > 0, "K", self.K, "> 0 (dimensionless: k = K/xi)")
        require(self.V > 0, "V", self.V, "> 0 m/s (inward speed)")
        require(self.s_in > 0, "s_in", self.s_in, "> 0 m")


@dataclass(frozen=True)
class SinusoidGait:
    """Sinusoid gait of Section 3(c): k = zeta sin(xi/lam), lam = L/(2 pi n), s0 = V t + lam phase0."""

    zeta: float
    n: int
    V: float
    phase0: float = 0.0

    def __post_init__(self):
        for name in ("zeta", "V", "phase0"):
            require_finite(name, getattr(self, name))
        require(self.zeta > 0, "zeta", self.zeta, "> 0 1/m")
        require(isinstance(self.n, int) and self.n >= 1, "n", self.n, "a positive integer (waves on the body)")


# --------------------------------------------------------------------------------------
# Spiral channel k(xi) = K/xi
# --------------------------------------------------------------------------------------
def spiral_U(s0, rod: Rod, K: float):
    """Elastic energy (EJ/2) int_0^L k^2 = EJ L K^2 / (2 (s0 + L) s0) [J], (formula) with alpha = 0."""
    s0 = np.asarray(s0, dtype=float)
    return rod.EJ * rod.L * K ** 2 / (2.0 * (s0 + rod.L) * s0)


def spiral_minus_dU(s0, rod: Rod, K: float):
    """Passive driving force -U'(s0) = (EJ/2)(k(s0)^2 - k(s0+L)^2) [N]."""
    s0 = np.asarray(s0, dtype=float)
    return 0.5 * rod.EJ * K ** 2 * (s0 ** -2 - (s0 + rod.L) ** -2)


def spiral_Q(s0, rod: Rod, K: float):
    """Q(s0) = int_0^L k^2(s0 + s) ds = K^2 (1/s0 - 1/(s0+L)) [1/m]  (RandQ)."""
    s0 = np.asarray(s0, dtype=float)
    return K ** 2 * (1.0 / s0 - 1.0 / (s0 + rod.L))


def spiral_W(xi1, xi2, rod: Rod, K: float):
    """Work to thread the rod from s0 = xi2 to s0 = xi1 < xi2: W = U(xi1) - U(xi2) [J]  (W)."""
    return spiral_U(xi1, rod, K) - spiral_U(xi2, rod, K)


def spiral_V(xi1, xi2, rod: Rod, K: float):
    """Exit speed at s0 = xi2 of a rod released from rest at xi1 (alpha = gamma = rhoJ = 0):
    V = sqrt(2 W / m) [m/s]  (V)."""
    return np.sqrt(2.0 * spiral_W(xi1, xi2, rod, K) / rod.m)


def spiral_s0(t, params):
    """Prescribed tail coordinate s0 = s_in - V t [m]."""
    return params.s_in - params.V * np.asarray(t, dtype=float)


def _spiral_x(s, t, params):
    s0 = float(spiral_s0(t, params))
    return s0, s0 + np.asarray(s, dtype=float)


def H_1(s, t, rod: Rod, params):
    """Shear force under alpha_1: H_1 = 2 gamma (s0 + s)/K [N]  (eqc3)."""
    _, x = _spiral_x(s, t, params)
    return 2.0 * rod.gamma * x / params.K


def N_1(s, t, rod: Rod, params):
    """Tension under alpha_1: N_1 = gamma (s0 + s) [N]  ((eqc1) from (BCc) at s = 0)."""
    _, x = _spiral_x(s, t, params)
    return rod.gamma * x


def f_1(s, t, rod: Rod, params, inertial: bool = True):
    """Lateral force under alpha_1: f_1 = gamma (K + 2/K) - rhoA V^2 K/(s0 + s) [N/m]  (eqc2).

    The paper's constant gamma (K + 2/K) is the value with rhoA V^2 = 0."""
    _, x = _spiral_x(s, t, params)
    f = rod.gamma * (params.K + 2.0 / params.K) + 0.0 * x
    if inertial:
        f = f - rod.rhoA * params.V ** 2 * params.K / x
    return f


def spiral_C(t, rod: Rod, params):
    """C = (EJ K^2/2)(s0^-2 - (s0+L)^-2) + gamma L [N]: alpha_2 = C (s0+s)^2 / (EJ K L)."""
    s0 = float(spiral_s0(t, params))
    return float(spiral_minus_dU(s0, rod, params.K)) + rod.gamma * rod.L


def H_2(s, t, rod: Rod, params):
    """Shear force under alpha_2: H_2 = EJ K/x^2 + 2 C x/(K L), x = s0 + s [N]  (eqc3)."""
    _, x = _spiral_x(s, t, params)
    C, K = spiral_C(t, rod, params), params.K
    return rod.EJ * K / x ** 2 + 2.0 * C * x / (K * rod.L)


def N_2(s, t, rod: Rod, params):
    """Tension under alpha_2 [N]  ((eqc1) from (BCc) at s = 0):
    N_2 = C s0/L + (2C/L - gamma) s - (EJ K^2/2)(s0^-2 + x^-2)."""
    s0, x = _spiral_x(s, t, params)
    C, K, L = spiral_C(t, rod, params), params.K, rod.L
    s = np.asarray(s, dtype=float)
    return C * s0 / L + (2.0 * C / L - rod.gamma) * s - 0.5 * rod.EJ * K ** 2 * (s0 ** -2 + x ** -2)


def f_2(s, t, rod: Rod, params, inertial: bool = True):
    """Lateral force under alpha_2 [N/m]  (eqc2):
    f_2 = (K/x) N_2 + 2C/(K L) - 2 EJ K/x^3 - rhoA V^2 K/x."""
    _, x = _spiral_x(s, t, params)
    C, K = spiral_C(t, rod, params), params.K
    f = (K / x) * N_2(s, t, rod, params) + 2.0 * C / (K * rod.L) - 2.0 * rod.EJ * K / x ** 3
    if inertial:
        f = f - rod.rhoA * params.V ** 2 * K / x
    return f


# --------------------------------------------------------------------------------------
# Sinusoidal channel k(xi) = zeta sin(xi/lam), L = 2 pi n lam
# --------------------------------------------------------------------------------------
def sinusoid_lam(rod: Rod, params) -> float:
    """Wavelength parameter lam = L/(2 pi n) [m] (n whole waves on the body)."""
    return rod.L / (2.0 * math.pi * params.n)


def _phases(s, t, rod, params):
    lam = sinusoid_lam(rod, params)
    p0 = params.V * float(t) / lam + getattr(params, "phase0", 0.0)
    return lam, np.asarray(s, dtype=float) / lam + p0, p0


def q_multiplier(rod: Rod, params) -> float:
    """Lagrange multiplier of (alphabend): q = gamma L / int_0^L k_s^2 ds = 2 gamma lam^2 / zeta^2 [N m^3],
    since int_0^L k_s^2 ds = pi n zeta^2 / lam for n whole waves."""
    lam = sinusoid_lam(rod, params)
    return 2.0 * rod.gamma * lam ** 2 / params.zeta ** 2


def q_printed(rod: Rod, params) -> float:
    """The paper's printed q = gamma L/(n pi zeta). ERRATUM: it equals q_multiplier * zeta/lam, so
    it is the coefficient c EJ of the explicit form, not the multiplier of (alphabend)."""
    return rod.gamma * rod.L / (params.n * math.pi * params.zeta)


def c_coefficient(rod: Rod, params) -> float:
    """c = q k_s/(EJ cos phi) = gamma L/(n pi zeta EJ) = 2 gamma lam/(zeta EJ) [1/m]:
    alpha_bend = zeta sin(phi) + c cos(phi), alpha_act = c cos(phi)."""
    return rod.gamma * rod.L / (params.n * math.pi * params.zeta * rod.EJ)


def alpha_bend(s, t, rod: Rod, params):
    """alpha_bend = zeta sin(phi) + c cos(phi), phi = (s + V t)/lam  (alphabend) [1/m]."""
    _, phi, _ = _phases(s, t, rod, params)
    return params.zeta * np.sin(phi) + c_coefficient(rod, params) * np.cos(phi)


def alpha_act(s, t, rod: Rod, params):
    """alpha_act = c cos(phi)  (alphaact) [1/m]."""
    _, phi, _ = _phases(s, t, rod, params)
    return c_coefficient(rod, params) * np.cos(phi)


def H_bend(s, t, rod: Rod, params):
    """H_bend = -(2 gamma/zeta) sin(phi) [N]  (eqc3), as printed."""
    _, phi, _ = _phases(s, t, rod, params)
    return -2.0 * rod.gamma / params.zeta * np.sin(phi)


def N_bend(s, t, rod: Rod, params):
    """N_bend = (gamma L/(4 pi n)) (sin 2phi + sin 2phi0) [N]  ((eqc1), (BCc)), as printed."""
    _, phi, p0 = _phases(s, t, rod, params)
    return rod.gamma * rod.L / (4.0 * math.pi * params.n) * (np.sin(2 * phi) + np.sin(2 * p0))


def f_bend(s, t, rod: Rod, params, inertial: bool = True):
    """f_bend = zeta sin(phi) N_bend - gamma (4 pi n/(zeta L)) cos(phi) - rhoA V^2 zeta sin(phi)
    [N/m]  (eqc2), as printed."""
    _, phi, _ = _phases(s, t, rod, params)
    zeta, n, L = params.zeta, params.n, rod.L
    f = zeta * np.sin(phi) * N_bend(s, t, rod, params) - rod.gamma * 4.0 * math.pi * n / (zeta * L) * np.cos(phi)
    if inertial:
        f = f - rod.rhoA * params.V ** 2 * zeta * np.sin(phi)
    return f


def H_act(s, t, rod: Rod, params):
    """H_act = H_bend - EJ zeta (2 pi n/L) cos(phi) [N]  (eqc3). Corrected: the printed form lacks zeta."""
    _, phi, _ = _phases(s, t, rod, params)
    w = 2.0 * math.pi * params.n / rod.L
    return H_bend(s, t, rod, params) - rod.EJ * params.zeta * w * np.cos(phi)


def N_act(s, t, rod: Rod, params):
    """N_act = N_bend + (EJ zeta^2/4)(cos 2phi + cos 2phi0 - 2)
             = N_bend - (EJ zeta^2/2)(sin^2 phi + sin^2 phi0) [N]  ((eqc1), (BCc)).
    Corrected: the printed form lacks the constant -EJ zeta^2/2 and violates both (BCc)."""
    _, phi, p0 = _phases(s, t, rod, params)
    return N_bend(s, t, rod, params) + 0.25 * rod.EJ * params.zeta ** 2 * (np.cos(2 * phi) + np.cos(2 * p0) - 2.0)


def f_act(s, t, rod: Rod, params, inertial: bool = True):
    """f_act = f_bend + EJ zeta (2 pi n/L)^2 sin(phi) + (EJ zeta^3/4)(cos 2phi + cos 2phi0 - 2) sin(phi)
    [N/m]  (eqc2). Corrected: the printed form lacks the term -(EJ zeta^3/2) sin(phi)."""
    _, phi, p0 = _phases(s, t, rod, params)
    w = 2.0 * math.pi * params.n / rod.L
    zeta, EJ = params.zeta, rod.EJ
    return (f_bend(s, t, rod, params, inertial) + EJ * zeta * w ** 2 * np.sin(phi)
            + 0.25 * EJ * zeta ** 3 * (np.cos(2 * phi) + np.cos(2 * p0) - 2.0) * np.sin(phi))


def f_serpentine(s, t, rod: Rod, params, steering, delta: float, inertial: bool = True):
    """The serpentine's f over the whole body [N/m], Section 4(b) with the corrected f_act:
    f = f_act + EJ zeta^2 sin(phi) int_0^s sin((xi + V t)/lam) alpha~_s dxi + EJ alpha~_ss, with the
    steering term alpha~ (continuum.steering.SteeringTerm: alpha_s, alpha_ss) zero before L - delta;
    the integral by 20-point Gauss-Legendre on 8 panels of [L - delta, s]."""
    s = np.asarray(s, dtype=float)
    lam, phi, p0 = _phases(s, t, rod, params)
    s1 = rod.L - delta
    xg, wg = np.polynomial.legendre.leggauss(20)
    integral = np.zeros_like(s)
    for j, sj in enumerate(s):
        if sj > s1:
            e = np.linspace(s1, sj, 9)
            x = (0.5 * (e[1:] - e[:-1])[:, None] * (xg + 1) + e[:-1, None]).ravel()
            w = (0.5 * (e[1:] - e[:-1])[:, None] * wg).ravel()
            integral[j] = np.dot(w, np.sin(x / lam + p0) * steering.alpha_s(x, t))
    return (f_act(s, t, rod, params, inertial) + rod.EJ * params.zeta ** 2 * integral * np.sin(phi)
            + rod.EJ * steering.alpha_ss(s, t))


# ---- the printed forms, kept only to document the errata ------------------------------
def H_act_printed(s, t, rod: Rod, params):
    """PRINTED (wrong): H_bend - EJ (2 pi n/L) cos(phi); the correct form has a factor zeta."""
    _, phi, _ = _phases(s, t, rod, params)
    return H_bend(s, t, rod, params) - rod.EJ * 2.0 * math.pi * params.n / rod.L * np.cos(phi)


def N_act_printed(s, t, rod: Rod, params):
    """PRINTED (wrong): N_bend + (EJ zeta^2/4)(cos 2phi + cos 2phi0); off by EJ zeta^2/2."""
    _, phi, p0 = _phases(s, t, rod, params)
    return N_bend(s, t, rod, params) + 0.25 * rod.EJ * params.zeta ** 2 * (np.cos(2 * phi) + np.cos(2 * p0))


def f_act_printed(s, t, rod: Rod, params, inertial: bool = True):
    """PRINTED (wrong): f_bend + EJ (2 pi n/L)^2 zeta sin(phi) + (EJ zeta^3/4)(cos 2phi + cos 2phi0) sin(phi)."""
    _, phi, p0 = _phases(s, t, rod, params)
    w = 2.0 * math.pi * params.n / rod.L
    zeta, EJ = params.zeta, rod.EJ
    return (f_bend(s, t, rod, params, inertial) + EJ * w ** 2 * zeta * np.sin(phi)
            + 0.25 * EJ * zeta ** 3 * (np.cos(2 * phi) + np.cos(2 * p0)) * np.sin(phi))


def alpha_from_multiplier(s, t, rod: Rod, params, q: float, kind: str = "bend"):
    """The general forms alpha_bend = (q/EJ) k_s + k  (alphabend) and alpha_act = (q/EJ) k_s
    (alphaact) for a given multiplier q. With q = q_multiplier they equal the explicit forms;
    with the printed q they are off by zeta/lam in the k_s term."""
    require(kind in ("bend", "act"), "kind", kind, "'bend' or 'act'")
    lam, phi, _ = _phases(s, t, rod, params)
    a = q / rod.EJ * (params.zeta / lam) * np.cos(phi)
    if kind == "bend":
        a = a + params.zeta * np.sin(phi)
    return a


# ---- lookup by case ---------------------------------------------------------------------
_FIELDS = {
    "alpha_1": {"H": H_1, "N": N_1, "f": f_1},
    "alpha_2": {"H": H_2, "N": N_2, "f": f_2},
    "bend": {"H": H_bend, "N": N_bend, "f": f_bend},
    "act": {"H": H_act, "N": N_act, "f": f_act},
}
