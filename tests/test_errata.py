"""Errata of Section 3(c): the printed N_act, H_act, f_act and q against the equations of the paper.

Each test shows the printed form failing a condition the paper itself states, and the corrected
form (continuum.closed_forms) passing it. Parameters are the paper's: L = 1.3 m, m = 0.8 kg,
mu = 0.2, n = 3, zeta = 18.5 1/m, EJ = 1e-3 N m^2.
"""
import math

import numpy as np
import pytest

from activerod.continuum import closed_forms as cf
from activerod.continuum.actuation import AlphaAct
from activerod.continuum.fields import reconstruct
from activerod.continuum.numerics import integrate
from activerod.continuum.paths import Sinusoid
from activerod.continuum.rod import Rod

ZETA, NW, V = 18.5, 3, 0.1
ROD = Rod.snake()
GAIT = cf.SinusoidGait(ZETA, NW, V)
PATH = Sinusoid.with_waves(ZETA, ROD.L, NW)
LAM = PATH.lam
TIMES = [p * LAM / V for p in (0.0, 2 * math.pi / 3, 4 * math.pi / 3, 0.4)]


def bc_residuals(Nfun, t):
    """(BCc): N + EJ (k - alpha) k at s = 0 and s = L under alpha_act."""
    act = AlphaAct(ROD, ZETA, NW, V)
    ends = np.array([0.0, ROD.L])
    k = PATH.k(V * t + ends)
    return Nfun(ends, t, ROD, GAIT) + ROD.EJ * (k - act.alpha(ends, t)) * k


@pytest.mark.parametrize("t", TIMES)
def test_printed_N_act_violates_both_boundary_conditions(t):
    """The system shall show the printed N_act off by EJ zeta^2/2 (0.171 N) at both ends, the corrected one exact."""
    offset = ROD.EJ * ZETA ** 2 / 2
    assert offset == pytest.approx(0.171, abs=5e-4)
    printed = bc_residuals(cf.N_act_printed, t)
    assert np.allclose(printed, offset, rtol=1e-12)
    corrected = bc_residuals(cf.N_act, t)
    assert np.max(np.abs(corrected)) < 1e-13


@pytest.mark.parametrize("t", TIMES)
def test_printed_H_act_lacks_zeta(t):
    """The system shall show H_act_printed differing from (eqc3) by the factor zeta on its EJ term."""
    act = AlphaAct(ROD, ZETA, NW, V)
    s = np.linspace(0, ROD.L, 101)
    H_eqc3 = -ROD.EJ * (PATH.k_s(V * t + s) - act.alpha_s(s, t))
    assert np.max(np.abs(cf.H_act(s, t, ROD, GAIT) - H_eqc3)) < 1e-14
    extra_corr = cf.H_act(s, t, ROD, GAIT) - cf.H_bend(s, t, ROD, GAIT)
    extra_print = cf.H_act_printed(s, t, ROD, GAIT) - cf.H_bend(s, t, ROD, GAIT)
    assert np.max(np.abs(extra_print)) > 1e-4      # the term is not negligible at these parameters
    assert np.allclose(extra_corr, ZETA * extra_print, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("t", TIMES)
def test_printed_f_act_lacks_sin_term(t):
    """The system shall show f_act_printed - f_act = (EJ zeta^3/2) sin(phi), larger than max|f_act|
    when rhoA V^2 = 0, and the corrected f_act equal to (eqc2) by reconstruction."""
    act = AlphaAct(ROD, ZETA, NW, V)
    F = reconstruct(PATH, ROD, act, t, V * t, V, 0.0, ROD.gamma, n_panels=400)
    phi = (F.s + V * t) / LAM
    assert np.max(np.abs(cf.f_act(F.s, t, ROD, GAIT) - F.f)) < 1e-10 * np.max(np.abs(F.f))
    diff = cf.f_act_printed(F.s, t, ROD, GAIT) - cf.f_act(F.s, t, ROD, GAIT)
    amp = ROD.EJ * ZETA ** 3 / 2
    assert amp == pytest.approx(3.17, abs=0.01)
    assert np.allclose(diff, amp * np.sin(phi), rtol=1e-10, atol=1e-12)
    assert amp > np.max(np.abs(cf.f_act(F.s, t, ROD, GAIT, inertial=False)))


def active_integral(alpha, t):
    """EJ int_0^L alpha(s) k_s(s + V t) ds, the left side of (alphachannel) (should be gamma L)."""
    return ROD.EJ * integrate(lambda s: alpha(s) * PATH.k_s(s + V * t), 0.0, ROD.L, panels=64)


@pytest.mark.parametrize("kind", ["bend", "act"])
@pytest.mark.parametrize("t", TIMES)
def test_printed_q_clashes_with_alphabend(kind, t):
    """The system shall show the printed q = gamma L/(n pi zeta) equal to q zeta/lam, so that the general
    form q k_s/EJ (+ k) with it misses (alphachannel) by zeta/lam, while the explicit forms satisfy it."""
    qp, q = cf.q_printed(ROD, GAIT), cf.q_multiplier(ROD, GAIT)
    assert qp / q == pytest.approx(ZETA / LAM, rel=1e-13)
    gL = ROD.gamma * ROD.L
    wrong = active_integral(lambda s: cf.alpha_from_multiplier(s, t, ROD, GAIT, qp, kind), t)
    right = active_integral(lambda s: cf.alpha_from_multiplier(s, t, ROD, GAIT, q, kind), t)
    explicit_fun = cf.alpha_bend if kind == "bend" else cf.alpha_act
    explicit = active_integral(lambda s: explicit_fun(s, t, ROD, GAIT), t)
    assert right == pytest.approx(gL, rel=1e-12)
    assert explicit == pytest.approx(gL, rel=1e-12)
    assert wrong == pytest.approx(gL * ZETA / LAM, rel=1e-12)
    assert abs(wrong / gL - 1) > 100      # zeta/lam = 268 at these parameters
