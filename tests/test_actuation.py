"""Actuations alpha(s, t): analytic derivatives against finite differences; alpha_1, alpha_2 solve
(spir); alpha_bend, alpha_act satisfy (alphachannel) and minimise I_bend, I_act under it."""
import math

import numpy as np
import pytest

from activerod.continuum.actuation import (Alpha1, Alpha2, AlphaAct, AlphaBend, TravellingWave, UserActuation, Zero,
                                 smoothstep)
from activerod.continuum.numerics import integrate
from activerod.continuum.paths import Sinusoid
from activerod.continuum.rod import ParameterError, Rod

K, V_SP, S_IN = 8.0, 0.05, 1.0
ZETA, NW, V = 18.5, 3, 0.1
SPIRAL_ROD = Rod.spiral(gamma=0.3)
SNAKE = Rod.snake()


def actuations():
    tw = TravellingWave(12.0, 0.43, 0.1, phase=0.3, bias=2.0, ramp_time=1.5)
    return {
        "alpha_1": (Alpha1(SPIRAL_ROD, K, V_SP, S_IN), (0.0, 7.0, 15.0)),
        "alpha_2": (Alpha2(SPIRAL_ROD, K, V_SP, S_IN), (0.0, 7.0, 15.0)),
        "alpha_bend": (AlphaBend(SNAKE, ZETA, NW, V), (0.0, 0.9, 3.1)),
        "alpha_act": (AlphaAct(SNAKE, ZETA, NW, V, phase0=0.7), (0.0, 0.9, 3.1)),
        "wave_in_ramp": (tw, (0.2, 0.75, 1.3)),
        "wave_after_ramp": (tw, (1.6, 4.0)),
        "sum": (AlphaAct(SNAKE, ZETA, NW, V) + tw, (0.5, 2.0)),
        "user": (UserActuation(lambda s, t: np.sin(3 * s - t) * t ** 2,
                               lambda s, t: 3 * np.cos(3 * s - t) * t ** 2,
                               lambda s, t: -9 * np.sin(3 * s - t) * t ** 2,
                               lambda s, t: -np.cos(3 * s - t) * t ** 2 + 2 * t * np.sin(3 * s - t)), (0.3, 1.1)),
    }


@pytest.mark.parametrize("name", list(actuations()))
def test_analytic_derivatives_match_finite_differences(name):
    """The system shall give alpha_s, alpha_ss, alpha_t equal to central differences of alpha (h = 1e-4,
    truncation error h^2/6 times the next derivative; tolerance 1e-6 of each derivative's scale)."""
    act, times = actuations()[name]
    s = np.linspace(0.01, 0.49, 41)
    h = 1e-4
    for t in times:
        a_s = act.alpha_s(s, t)
        fd_s = (act.alpha(s + h, t) - act.alpha(s - h, t)) / (2 * h)
        assert np.max(np.abs(a_s - fd_s)) < 1e-6 * max(1.0, np.max(np.abs(a_s)))
        a_ss = act.alpha_ss(s, t)
        fd_ss = (act.alpha_s(s + h, t) - act.alpha_s(s - h, t)) / (2 * h)
        assert np.max(np.abs(a_ss - fd_ss)) < 1e-6 * max(1.0, np.max(np.abs(a_ss)))
        a_t = act.alpha_t(s, t)
        fd_t = (act.alpha(s, t + h) - act.alpha(s, t - h)) / (2 * h)
        assert np.max(np.abs(a_t - fd_t)) < 1e-6 * max(1.0, np.max(np.abs(a_t)))


def test_fallback_derivatives_of_a_user_function():
    """The system shall differentiate a user alpha without derivatives by central differences
    (steps 1e-6 m, 1e-6 s; the nested alpha_ss has a roundoff floor ~1e-16 |alpha| / (1e-6 * 1e-4))."""
    user = UserActuation(lambda s, t: 5 * np.sin(3 * s - t) * (1 + t))
    exact = actuations()["user"][0]
    s = np.linspace(0, 1, 21)
    for t in (0.3, 1.1):
        ref_s = 15 * np.cos(3 * s - t) * (1 + t)
        ref_ss = -45 * np.sin(3 * s - t) * (1 + t)
        ref_t = 5 * (-np.cos(3 * s - t) * (1 + t) + np.sin(3 * s - t))
        assert np.max(np.abs(user.alpha_s(s, t) - ref_s)) < 1e-7 * 15 * (1 + t)
        assert np.max(np.abs(user.alpha_ss(s, t) - ref_ss)) < 1e-4 * 45 * (1 + t)
        assert np.max(np.abs(user.alpha_t(s, t) - ref_t)) < 1e-7 * 10 * (1 + t)
    assert exact.alpha(np.zeros(3), 0.5).shape == (3,)
    assert np.all(Zero().alpha_t(s, 1.0) == 0) and np.all(Zero().alpha(s, 1.0) == 0)


def test_ramp_starts_a_straight_rod_compatibly():
    """The system shall ramp a travelling wave C^2 from zero: alpha = alpha_t = 0 at t = 0 and the full
    wave after ramp_time, with r, r' continuous at both ends of the ramp."""
    tw = TravellingWave(12.0, 0.43, 0.1, bias=2.0, ramp_time=1.5)
    s = np.linspace(0, 1, 11)
    assert np.all(tw.alpha(s, 0.0) == 0) and np.all(tw.alpha_t(s, 0.0) == 0)
    full = TravellingWave(12.0, 0.43, 0.1, bias=2.0)
    assert np.allclose(tw.alpha(s, 1.5), full.alpha(s, 1.5), rtol=1e-14)
    assert np.allclose(tw.alpha_t(s, 1.5), full.alpha_t(s, 1.5), rtol=1e-13, atol=1e-13)
    for tau in (0.0, 1.0):
        r0, d0 = smoothstep(tau - 1e-9)
        r1, d1 = smoothstep(tau + 1e-9)
        assert abs(r1 - r0) < 1e-8 and abs(d1 - d0) < 1e-7
    # r'' = 60 tau - 180 tau^2 + 120 tau^3 vanishes at both ends: second differences of r are tiny
    h = 1e-4
    for tau in (0.0, 1.0):
        r = [smoothstep(tau + j * h)[0] for j in (-1, 0, 1)]
        assert abs(r[0] - 2 * r[1] + r[2]) / h ** 2 < 1e-2


def spir_residual(act, t):
    """Right side of (spir) for s0 = s_in - V t, relative to its potential term."""
    rod = SPIRAL_ROD
    s0 = S_IN - V_SP * t
    pot = 0.5 * rod.EJ * (K ** 2 / s0 ** 2 - K ** 2 / (s0 + rod.L) ** 2)
    active = rod.EJ * integrate(lambda s: act.alpha(s, t) * K / (s0 + s) ** 2, 0.0, rod.L, panels=64)
    return (pot + rod.gamma * rod.L - active) / pot


@pytest.mark.parametrize("cls", [Alpha1, Alpha2])
@pytest.mark.parametrize("t", [0.0, 3.0, 8.0, 12.5, 16.0])
def test_spiral_actuations_solve_spir(cls, t):
    """The system shall give alpha_1, alpha_2 that solve (spir) for s0 = s_in - V t."""
    act = cls(SPIRAL_ROD, K, V_SP, S_IN)
    assert act.s0(t) == pytest.approx(S_IN - V_SP * t)
    assert abs(spir_residual(act, t)) < 1e-13


def test_spir_residual_detects_a_wrong_actuation():
    """The system shall see a 1 % change of alpha_2 in the (spir) residual (the check can fail)."""
    a2 = Alpha2(SPIRAL_ROD, K, V_SP, S_IN)
    wrong = UserActuation(lambda s, t: 1.01 * a2.alpha(s, t))
    assert abs(spir_residual(wrong, 5.0)) > 1e-3


PATH = Sinusoid.with_waves(ZETA, SNAKE.L, NW)


def active_force(alpha, t):
    """EJ int_0^L alpha k_s(s + V t) ds, the active term of (formula) / left side of (alphachannel)."""
    return SNAKE.EJ * integrate(lambda s: alpha(s) * PATH.k_s(s + V * t), 0.0, SNAKE.L, panels=64)


def I_act(alpha):
    return 0.5 * integrate(lambda s: alpha(s) ** 2, 0.0, SNAKE.L, panels=64)


def I_bend(alpha, t):
    return 0.5 * SNAKE.EJ * integrate(lambda s: (PATH.k(s + V * t) - alpha(s)) ** 2, 0.0, SNAKE.L, panels=64)


@pytest.mark.parametrize("cls", [AlphaBend, AlphaAct])
@pytest.mark.parametrize("t", [0.0, 0.5, 1.7, 4.0])
def test_sinusoid_actuations_satisfy_alphachannel(cls, t):
    """The system shall give alpha_bend, alpha_act whose active force equals gamma L (alphachannel), with the
    potential term of (formula) zero for n whole waves."""
    act = cls(SNAKE, ZETA, NW, V)
    assert active_force(lambda s: act.alpha(s, t), t) == pytest.approx(SNAKE.gamma * SNAKE.L, rel=1e-12)
    assert float(PATH.k(V * t)) ** 2 == pytest.approx(float(PATH.k(V * t + SNAKE.L)) ** 2, abs=1e-9)


def admissible_directions(t):
    """Perturbations delta with int delta k_s = 0 (they keep (alphachannel)): generic functions minus their
    projection on k_s(s + V t)."""
    ks = lambda s: PATH.k_s(s + V * t)
    nks = integrate(lambda s: ks(s) ** 2, 0.0, SNAKE.L, panels=64)
    raw = [lambda s: np.ones_like(s), lambda s: s, lambda s: np.sin(2 * (s + V * t) / PATH.lam),
           lambda s: np.cos((s + V * t) / PATH.lam + 0.3), lambda s: np.exp(-((s - 0.4) / 0.1) ** 2)]
    out = []
    for d in raw:
        c = integrate(lambda s: d(s) * ks(s), 0.0, SNAKE.L, panels=64) / nks
        out.append(lambda s, d=d, c=c: d(s) - c * ks(s))
    return out


@pytest.mark.parametrize("which", ["bend", "act"])
@pytest.mark.parametrize("t", [0.0, 1.3])
def test_optimal_actuations_minimise_their_functional(which, t):
    """The system shall give alpha_bend (alpha_act) minimising I_bend (I_act) among alphas satisfying
    (alphachannel): every admissible perturbation increases the functional, with zero first variation."""
    act = (AlphaBend if which == "bend" else AlphaAct)(SNAKE, ZETA, NW, V)
    I = (lambda a: I_bend(a, t)) if which == "bend" else I_act
    a0 = lambda s: act.alpha(s, t)
    I0 = I(a0)
    for d in admissible_directions(t):
        assert active_force(lambda s: a0(s) + d(s), t) == pytest.approx(SNAKE.gamma * SNAKE.L, rel=1e-10)
        for eps in (0.05, -0.05, 0.5):
            assert I(lambda s: a0(s) + eps * d(s)) > I0
        Ip, Im = I(lambda s: a0(s) + 1e-3 * d(s)), I(lambda s: a0(s) - 1e-3 * d(s))
        assert abs(Ip - Im) < 1e-6 * abs(Ip + Im - 2 * I0) + 1e-18     # first variation ~ 0
    # each is worse than the other in the other's functional
    other = (AlphaAct if which == "bend" else AlphaBend)(SNAKE, ZETA, NW, V)
    assert I(lambda s: other.alpha(s, t)) > I0


def test_a_perturbation_along_ks_breaks_alphachannel():
    """The system shall see that adding k_s (the non-admissible direction) changes the active force."""
    act = AlphaAct(SNAKE, ZETA, NW, V)
    F = active_force(lambda s: act.alpha(s, 0.3) + 0.1 * PATH.k_s(s + V * 0.3) / ZETA, 0.3)
    assert abs(F / (SNAKE.gamma * SNAKE.L) - 1) > 1e-2


def test_actuation_parameters_validated():
    """The system shall refuse actuation parameters outside their ranges, naming them."""
    cases = [(lambda: Alpha1(SPIRAL_ROD, K, 0.0, S_IN), "V"), (lambda: Alpha2(SPIRAL_ROD, K, V_SP, -1.0), "s_in"),
             (lambda: AlphaBend(SNAKE, 0.0, NW, V), "zeta"), (lambda: AlphaAct(SNAKE, ZETA, 0, V), "n"),
             (lambda: AlphaAct(SNAKE, ZETA, 2.5, V), "n"), (lambda: AlphaBend(SNAKE, ZETA, NW, math.nan), "V"),
             (lambda: TravellingWave(1.0, 0.0, 0.1), "wavelength"),
             (lambda: TravellingWave(1.0, 0.3, 0.1, ramp_time=-1.0), "ramp_time")]
    for make, name in cases:
        with pytest.raises(ParameterError, match=f"invalid parameter {name} "):
            make()
