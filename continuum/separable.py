"""Separable actuations, alpha_s(s, t) = sum_j c_j(t) phi_j(s): the protocol and its known forms.

The free-path solver evaluates the basis phi_j once at fixed quadrature nodes and the coefficients
c_j(t) for many instants at once; the steering term uses the base gait's form for its end values.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .actuation import AlphaAct, AlphaBend, SumActuation, TravellingWave, Zero


@runtime_checkable
class SeparableForm(Protocol):
    """alpha_s(s, t) = sum_j c_j(t) phi_j(s); see separable_form for the optional members
    (vectorized, fill_derivatives with kmax)."""

    nb: int

    def fill_basis(self, s: np.ndarray, out: np.ndarray) -> None:
        """out[j] = phi_j(s) for ascending s in [0, L]."""

    def evaluate(self, T: np.ndarray) -> tuple:
        """(C, alpha(0, T), alpha(L, T), alpha_t(L, T)) with C[i, j] = c_j(T[i])."""


def actuation_breakpoints(actuation) -> list[float]:
    """Body coordinates where an actuation is less smooth (e.g. L - delta of a steering term).

    Looks for a breakpoints() method, and into the two parts of a sum of actuations.
    """
    out = []
    bp = getattr(actuation, "breakpoints", None)
    if callable(bp):
        out.extend(float(b) for b in bp())
    elif isinstance(actuation, SumActuation):
        out.extend(actuation_breakpoints(actuation.a))
        out.extend(actuation_breakpoints(actuation.b))
    elif getattr(actuation, "delta", None) is not None and getattr(actuation, "L", None) is not None:
        out.append(float(actuation.L - actuation.delta))
    return sorted(set(out))


# ------------------------------------------------------------------------------------------
# Separable actuations: alpha_s(s, t) = sum_j c_j(t) phi_j(s) (the solver's fast path)
# ------------------------------------------------------------------------------------------
class _TrigForm:
    """alpha_s = c_0(t) sin(kk s) + c_1(t) cos(kk s): the phase V t/lam enters the coefficients by
    angle addition, so the basis is evaluated once at fixed quadrature nodes."""

    nb = 2

    def __init__(self, kk: float):
        self._kk = self.kmax = float(kk)

    def fill_basis(self, s, out):
        ks = self._kk * s
        np.sin(ks, out=out[0])
        np.cos(ks, out=out[1])

    def fill_derivatives(self, s, out):
        """out[n, j] = d^n phi_j/ds^n at s, n < len(out)."""
        kk, n = self._kk, np.arange(len(out))
        ks = kk * s
        cycle = np.stack([np.sin(ks), np.cos(ks), -np.sin(ks), -np.cos(ks)])   # d^n sin(x)/dx^n, n mod 4
        f = (kk ** n.astype(float))[:, None]
        out[:, 0] = f * cycle[n % 4]
        out[:, 1] = f * cycle[(n + 1) % 4]


class _AlphaActForm(_TrigForm):
    """alpha_act = c cos(phi), phi = (s + V t)/lam + phase0 (alphaact)."""

    def __init__(self, act, L):
        super().__init__(1.0 / act.lam)
        self.c, self.lam, self.V, self.phase0, self.L = act.c, act.lam, act.V, act.phase0, float(L)

    def evaluate(self, T):
        # alpha_s = -(c/lam) sin(s/lam + B) = -(c/lam) [sin(s/lam) cos B + cos(s/lam) sin B]
        c, lam, V, ph = self.c, self.lam, self.V, self.phase0
        B = V * T / lam + ph
        g = -c / lam
        p0, pL = (0.0 + V * T) / lam + ph, (self.L + V * T) / lam + ph   # as AlphaAct.phi
        return (np.stack([g * np.cos(B), g * np.sin(B)], axis=1), c * np.cos(p0), c * np.cos(pL),
                V * (-c * np.sin(pL) / lam))


class _AlphaBendForm(_AlphaActForm):
    """alpha_bend = zeta sin(phi) + c cos(phi) (alphabend)."""

    def __init__(self, act, L):
        super().__init__(act, L)
        self.zeta = act.zeta

    def evaluate(self, T):
        # lam alpha_s = zeta cos(x + B) - c sin(x + B), x = s/lam
        z, c, lam, V, ph = self.zeta, self.c, self.lam, self.V, self.phase0
        B = V * T / lam + ph
        cB, sB = np.cos(B), np.sin(B)
        p0, pL = (0.0 + V * T) / lam + ph, (self.L + V * T) / lam + ph
        sL, cL = np.sin(pL), np.cos(pL)
        return (np.stack([(-z * sB - c * cB) / lam, (z * cB - c * sB) / lam], axis=1),
                z * np.sin(p0) + c * np.cos(p0), z * sL + c * cL, V * ((z * cL - c * sL) / lam))


class _TravellingWaveForm(_TrigForm):
    """alpha = r(t) [A sin(kw (s + c t) + phase) + bias] (continuum.actuation.TravellingWave)."""

    def __init__(self, act, L):
        super().__init__(act.kw)
        self.act, self.L = act, float(L)

    def evaluate(self, T):
        a = self.act
        if a.ramp_time > 0:
            # the C^2 smoothstep of continuum.actuation, vectorised
            tau = np.clip(T / a.ramp_time, 0.0, 1.0)
            r = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
            dr = 30 * tau ** 2 * (1 - tau) ** 2 / a.ramp_time
        else:
            r, dr = np.ones_like(T), np.zeros_like(T)
        B = a.kw * a.c * T + a.phase
        g = r * a.A * a.kw
        arg0, argL = a.kw * (0.0 + a.c * T) + a.phase, a.kw * (self.L + a.c * T) + a.phase
        sL = np.sin(argL)
        return (np.stack([-g * np.sin(B), g * np.cos(B)], axis=1), r * (a.A * np.sin(arg0) + a.bias),
                r * (a.A * sL + a.bias), dr * (a.A * sL + a.bias) + r * a.A * a.kw * a.c * np.cos(argL))


class _ZeroForm:
    nb = 0
    kmax = 0.0

    def __init__(self, act=None, L=None):
        pass

    def fill_basis(self, s, out):
        pass

    def fill_derivatives(self, s, out):
        pass

    def evaluate(self, T):
        z = np.zeros_like(T)
        return np.zeros((len(T), 0)), z, z, z


class _SumForm:
    """alpha = a + b: the bases stacked, the coefficients concatenated, the end values added."""

    def __init__(self, a, b):
        self.a, self.b = a, b
        self.nb = a.nb + b.nb
        self.vectorized = getattr(a, "vectorized", True) and getattr(b, "vectorized", True)
        if hasattr(a, "fill_derivatives") and hasattr(b, "fill_derivatives"):
            self.kmax = max(a.kmax, b.kmax)
            self.fill_derivatives = self._fill_derivatives

    def fill_basis(self, s, out):
        self.a.fill_basis(s, out[: self.a.nb])
        self.b.fill_basis(s, out[self.a.nb:])

    def _fill_derivatives(self, s, out):
        self.a.fill_derivatives(s, out[:, : self.a.nb])
        self.b.fill_derivatives(s, out[:, self.a.nb:])

    def evaluate(self, T):
        ca, x0, xL, xtL = self.a.evaluate(T)
        cb, y0, yL, ytL = self.b.evaluate(T)
        return np.concatenate([ca, cb], axis=1), x0 + y0, xL + yL, xtL + ytL


_FORMS = {AlphaAct: _AlphaActForm, AlphaBend: _AlphaBendForm, TravellingWave: _TravellingWaveForm, Zero: _ZeroForm}


def separable_form(actuation, L: float):
    """The separable form of an actuation, alpha_s(s, t) = sum_j c_j(t) phi_j(s), or None.

    The form has nb (the number of basis functions), fill_basis(s, out) (out[j] = phi_j(s) for
    ascending s in [0, L]) and evaluate(T) for an array of instants T: (C, alpha(0, T), alpha(L, T),
    alpha_t(L, T)) with C[i, j] = c_j(T[i]). Optionally: vectorized (False if evaluate must be
    called one instant at a time), and fill_derivatives(s, out) (out[n, j] = d^n phi_j/ds^n at s
    within one panel, n < len(out)) with kmax, the largest wavenumber of the basis (0 for
    polynomials; the basis must be analytic within a panel): the solver then expands the basis at
    the nodes of a split panel in powers of the breakpoint's displacement. It lets the free-path
    solver evaluate the basis once at fixed quadrature nodes and the coefficients for many steps at once, so a force evaluation
    costs one matrix-vector product instead of the actuation's own numpy calls. Known: AlphaAct,
    AlphaBend, TravellingWave, Zero (these exact classes: a subclass may redefine alpha) and sums
    of separable actuations; any other actuation may provide a method alpha_s_form() returning
    such an object (or None). Without a form, the solver calls alpha_s itself.
    """
    own = getattr(actuation, "alpha_s_form", None)
    if callable(own):
        return own()
    cls = type(actuation)
    if isinstance(actuation, SumActuation) and all(getattr(cls, m) is getattr(SumActuation, m)
                                                   for m in ("alpha", "alpha_s", "alpha_t")):
        a, b = separable_form(actuation.a, L), separable_form(actuation.b, L)
        return None if a is None or b is None else _SumForm(a, b)
    make = _FORMS.get(cls)
    return None if make is None else make(actuation, L)
