"""The channel solver (continuum.channel) against closed forms, energy balances and exact stick/slip.

Cases (Section 3): passive spiral K = 8, L = 0.5 m, EJ = 1e-3 N m^2, m = 0.5 kg, from rest at
s0 = xi1 = 0.3 m to xi2 = 1.0 m; spiral alpha_1, alpha_2 with gamma = 0.3 N/m, V = 0.05 m/s inward
from s_in = 1.0 m to s0 = 0.2 m; sinusoid alpha_bend, alpha_act (Rod.snake(), zeta = 18.5 1/m,
n = 3, V = 0.1 m/s, s0(0) = 0) over one period T = 2 pi lam / V.
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from activerod.continuum import closed_forms as cf
from activerod.continuum.actuation import Alpha1, Alpha2, AlphaAct, AlphaBend, UserActuation, Zero, smoothstep
from activerod.continuum.channel import ChannelModel, SolverError, solve_channel
from activerod.continuum.paths import SampledPath, Sinusoid, Spiral
from activerod.continuum.rod import ParameterError, Rod

K = 8.0
XI1, XI2 = 0.3, 1.0
V_SP, S_IN, S_STOP = 0.05, 1.0, 0.2
ZETA, NW, V_SIN = 18.5, 3, 0.1


# ---- passive spiral -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def passive():
    rod = Rod.spiral()
    sol = solve_channel(rod, Spiral(K), Zero(), XI1, 0.0, 100.0, s0_stop=XI2)
    return rod, sol


def test_passive_spiral_exit_speed(passive):
    """The system shall release a passive rod at xi1 and deliver it at xi2 with the speed V of (V)."""
    rod, sol = passive
    assert sol.status == "target"
    s0, v, a, phi_f = sol.state(sol.t_final)
    assert s0 == pytest.approx(XI2, abs=1e-9)
    V = float(cf.spiral_V(XI1, XI2, rod, K))
    assert abs(v / V - 1) < 1e-5
    assert a == pytest.approx(float(cf.spiral_minus_dU(XI2, rod, K)) / rod.m, rel=1e-9)
    assert phi_f == 0.0


def test_passive_spiral_conserves_energy(passive):
    """The system shall conserve m s0'^2/2 + U(s0) along the passive motion (alpha = gamma = 0)."""
    rod, sol = passive
    t = np.linspace(0, sol.t_final, 301)
    s0, v, _ = sol.sample(t)
    E = 0.5 * rod.m * v ** 2 + cf.spiral_U(s0, rod, K)
    assert np.max(np.abs(E / E[0] - 1)) < 1e-9
    assert np.all(np.diff(s0) > 0)
    assert sol.model.n_evaluations < 3000       # cost regression guard: ~1e3 evaluations today


# ---- spiral alpha_1, alpha_2 ----------------------------------------------------------------
SPIRAL_CASES = {
    "alpha_1": (Alpha1, cf.H_1, cf.N_1, cf.f_1),
    "alpha_2": (Alpha2, cf.H_2, cf.N_2, cf.f_2),
}


@pytest.fixture(scope="module", params=list(SPIRAL_CASES))
def spiral_active(request):
    rod = Rod.spiral(gamma=0.3)
    cls, H, N, f = SPIRAL_CASES[request.param]
    act = cls(rod, K, V_SP, S_IN)
    sol = solve_channel(rod, Spiral(K), act, S_IN, -V_SP, 16.5, s0_stop=S_STOP)
    return rod, act, sol, (H, N, f)


def test_spiral_actuations_keep_prescribed_motion(spiral_active):
    """The system shall move the rod driven by alpha_1 / alpha_2 as s0 = s_in - V t to 1e-5 L, reaching
    s0 = 0.2 m at t = 16 s."""
    rod, act, sol, _ = spiral_active
    assert sol.status == "target"
    assert sol.t_final == pytest.approx((S_IN - S_STOP) / V_SP, abs=1e-6)
    t = np.linspace(0, sol.t_final, 401)
    s0, v, a = sol.sample(t)
    assert np.max(np.abs(s0 - (S_IN - V_SP * t))) < 1e-5 * rod.L
    assert np.max(np.abs(v + V_SP)) < 1e-6 * V_SP
    assert sol.transitions == []


def field_errors(fields, rod, gait, H, N, f):
    s, t = fields.s, fields.t
    out = {}
    for name, ref in (("H", H(s, t, rod, gait)), ("N", N(s, t, rod, gait)), ("f", f(s, t, rod, gait))):
        out[name] = float(np.max(np.abs(getattr(fields, name) - ref)) / np.max(np.abs(ref)))
    return out


@pytest.mark.parametrize("t", [0.0, 8.0, 16.0])
def test_spiral_fields_match_closed_forms(spiral_active, t):
    """The system shall reconstruct H, N, f along the solved motion equal to H_i, N_i, f_i (with the
    rhoA V^2 term) to 1e-5 of each field's maximum, with residual_L ~ 0."""
    rod, act, sol, (H, N, f) = spiral_active
    F = sol.fields(t, n_panels=400)
    err = field_errors(F, rod, act, H, N, f)
    assert max(err.values()) < 1e-5, err
    assert abs(F.residual_L) < 1e-8


# ---- sinusoid alpha_bend, alpha_act ---------------------------------------------------------
SIN_CASES = {"alpha_bend": (AlphaBend, cf.H_bend, cf.N_bend, cf.f_bend),
             "alpha_act": (AlphaAct, cf.H_act, cf.N_act, cf.f_act)}


@pytest.fixture(scope="module", params=list(SIN_CASES))
def sinusoid(request):
    rod = Rod.snake()
    path = Sinusoid.with_waves(ZETA, rod.L, NW)
    cls, H, N, f = SIN_CASES[request.param]
    act = cls(rod, ZETA, NW, V_SIN)
    T = 2 * math.pi * path.lam / V_SIN
    sol = solve_channel(rod, path, act, 0.0, V_SIN, T)
    return rod, path, act, sol, T, (H, N, f)


def test_sinusoid_actuations_keep_prescribed_motion(sinusoid):
    """The system shall move the rod driven by alpha_bend / alpha_act as s0 = V t to 1e-5 L over a period."""
    rod, path, act, sol, T, _ = sinusoid
    assert sol.status == "completed" and sol.t_final == pytest.approx(T)
    t = np.linspace(0, T, 401)
    s0, v, a = sol.sample(t)
    assert np.max(np.abs(s0 - V_SIN * t)) < 1e-5 * rod.L
    assert np.max(np.abs(v - V_SIN)) < 1e-6 * V_SIN


@pytest.mark.parametrize("phase", [0.0, 2 * math.pi / 3, 4 * math.pi / 3])
def test_sinusoid_fields_match_closed_forms(sinusoid, phase):
    """The system shall reconstruct H, N, f at V t/lam = 0, 2 pi/3, 4 pi/3 equal to the corrected closed
    forms (with the rhoA V^2 term) to 1e-5 of each field's maximum, with residual_L ~ 0."""
    rod, path, act, sol, T, (H, N, f) = sinusoid
    t = phase * path.lam / V_SIN
    F = sol.fields(t, n_panels=400)
    err = field_errors(F, rod, act, H, N, f)
    assert max(err.values()) < 1e-5, err
    assert abs(F.residual_L) < 1e-8


def test_sinusoid_force_slopes():
    """The system shall give the restoring slope dF/ds0 = -EJ zeta^2 L/(2 lam^2) for alpha_bend and zero
    slope for alpha_act (F = gamma L cos(d/lam) for a lag d), at s0 = V t."""
    rod = Rod.snake()
    path = Sinusoid.with_waves(ZETA, rod.L, NW)
    lam, gL = path.lam, rod.gamma * rod.L
    h, t = 1e-6, 0.7
    for cls, slope in ((AlphaBend, -rod.EJ * ZETA ** 2 * rod.L / (2 * lam ** 2)), (AlphaAct, 0.0)):
        cm = ChannelModel(rod, path, cls(rod, ZETA, NW, V_SIN))
        d = (cm.force(t, V_SIN * t + h, V_SIN).total - cm.force(t, V_SIN * t - h, V_SIN).total) / (2 * h)
        assert d == pytest.approx(slope, abs=1e-6 * rod.EJ * ZETA ** 2 * rod.L / lam ** 2)
        assert cm.force(t, V_SIN * t, V_SIN).total == pytest.approx(gL, rel=1e-12)
    cm = ChannelModel(rod, path, AlphaAct(rod, ZETA, NW, V_SIN))
    for lag in (0.01, 0.03):
        assert cm.force(t, V_SIN * t - lag, V_SIN).total == pytest.approx(gL * math.cos(lag / lam), rel=1e-10)


# ---- stick / slip ---------------------------------------------------------------------------
B, T_A, T_R = -40.0, 2.0, 3.0     # bias 1/m, ramp start s, ramp time s


def ramped_bias():
    """alpha = B r((t - T_A)/T_R), uniform in s: its active force EJ int alpha k_s pushes outward."""
    return UserActuation(lambda s, t: B * smoothstep((t - T_A) / T_R)[0] + 0.0 * s, name="ramped_bias")


def stuck_force(rod, s0, t):
    """Friction-free driving force on a rod at rest at s0: -U'(s0) - EJ B r K (1/s0 - 1/(s0+L))."""
    r = smoothstep((t - T_A) / T_R)[0]
    return float(cf.spiral_minus_dU(s0, rod, K)) - rod.EJ * B * r * K * (1 / s0 - 1 / (s0 + rod.L))


@pytest.fixture(scope="module")
def stick_slip():
    rod = Rod.spiral(gamma=0.3)
    s_init, v0 = 0.6, -0.2
    sol = solve_channel(rod, Spiral(K), ramped_bias(), s_init, v0, 15.0)
    return rod, s_init, v0, sol


def test_stick_slip_sequence_without_chattering(stick_slip):
    """The system shall slide inward, stick, restart outward when the ramped force exceeds gamma L, and
    stick again: exactly three transitions."""
    rod, s_init, v0, sol = stick_slip
    assert sol.status == "completed"
    assert [(a, b) for _, a, b in sol.transitions] == [(-1, 0), (0, 1), (1, 0)]
    assert [seg.mode for seg in sol.segments] == [-1, 0, 1, 0]


def test_stick_position_and_restart_time(stick_slip):
    """The system shall stop where the work-energy balance says and restart when F(t) = gamma L."""
    rod, s_init, v0, sol = stick_slip
    gL = rod.gamma * rod.L
    # alpha = 0 before T_A, so the inward slide is passive with friction: m v0^2/2 = dU + gamma L ds
    balance = lambda s: (cf.spiral_U(s, rod, K) - cf.spiral_U(s_init, rod, K) + gL * (s_init - s)
                         - 0.5 * rod.m * v0 ** 2)
    s_stop = brentq(balance, 0.3, s_init, xtol=1e-14)
    t_stick, t_restart = sol.transitions[0][0], sol.transitions[1][0]
    assert t_stick < T_A
    assert sol.state(t_stick)[0] == pytest.approx(s_stop, abs=1e-9)
    assert abs(stuck_force(rod, s_stop, t_stick)) < gL     # it sticks: static friction suffices
    t_ref = brentq(lambda t: stuck_force(rod, s_stop, t) - gL, T_A, T_A + T_R, xtol=1e-13)
    assert t_restart == pytest.approx(t_ref, abs=1e-8)


def test_stuck_rod_stays_put_with_static_friction(stick_slip):
    """The system shall hold s0 fixed with s0' = 0 while stuck, with static friction F/L, |F| <= gamma L,
    and fields whose s = L condition holds (the static friction closes the balance)."""
    rod, s_init, v0, sol = stick_slip
    gL = rod.gamma * rod.L
    for seg in sol.segments:
        if seg.mode != 0:
            continue
        for t in np.linspace(seg.t0, seg.t1, 25, endpoint=False):
            s0, v, a, phi_f = sol.state(t)
            assert s0 == seg.s0_stuck and v == 0.0 and a == 0.0
            assert abs(phi_f * rod.L) <= gL * (1 + 1e-12)
            assert phi_f * rod.L == pytest.approx(stuck_force(rod, s0, t), rel=1e-10, abs=1e-14)
        assert abs(sol.fields(0.5 * (seg.t0 + seg.t1)).residual_L) < 1e-9
    # the final stick lasts to t_end although the force keeps acting
    last = sol.segments[-1]
    assert last.mode == 0 and last.t1 == pytest.approx(15.0)
    assert 0 < stuck_force(rod, last.s0_stuck, 15.0) < gL


def test_rod_reverses_without_sticking_when_force_exceeds_friction():
    """The system shall reverse (no stick) when the rod stops where |F| > gamma L."""
    rod = Rod.spiral(gamma=0.3)
    sol = solve_channel(rod, Spiral(K), Zero(), 0.3, -0.1, 2.0)
    assert [(a, b) for _, a, b in sol.transitions] == [(-1, 1)]
    t_rev = sol.transitions[0][0]
    s_rev = sol.state(t_rev)[0]
    assert float(cf.spiral_minus_dU(s_rev, rod, K)) > rod.gamma * rod.L
    assert sol.state(t_rev + 0.1)[1] > 0


def test_rod_at_rest_below_friction_never_moves():
    """The system shall keep a rod at rest when |F| <= gamma L throughout (no spurious start)."""
    rod = Rod.spiral(gamma=0.3)
    s0 = 0.6      # -U'(0.6) = 0.063 N < gamma L = 0.15 N
    sol = solve_channel(rod, Spiral(K), Zero(), s0, 0.0, 5.0)
    assert sol.transitions == [] and [seg.mode for seg in sol.segments] == [0]
    assert sol.state(5.0)[:2] == (s0, 0.0)


# ---- rotary inertia ---------------------------------------------------------------------------
RHOJ = 1e-3    # kg m: rhoJ Q(0.3) = 0.13 kg against m = 0.5 kg, a visible effect


@pytest.fixture(scope="module")
def rotary():
    rod = Rod.spiral().replace(rhoJ=RHOJ)
    full = solve_channel(rod, Spiral(K), Zero(), XI1, 0.0, 100.0, s0_stop=XI2, model="full")
    formula = solve_channel(rod, Spiral(K), Zero(), XI1, 0.0, 100.0, s0_stop=XI2, model="formula")
    return rod, full, formula


def energies(rod, sol):
    t = np.linspace(0, sol.t_final, 301)
    s0, v, _ = sol.sample(t)
    U = cf.spiral_U(s0, rod, K)
    # E = m s0'^2/2 + (rhoJ/2) int theta_t^2 ds + (EJ/2) int k^2, with theta_t = k s0'
    full = 0.5 * (rod.m + rod.rhoJ * cf.spiral_Q(s0, rod, K)) * v ** 2 + U
    return full, 0.5 * rod.m * v ** 2 + U


def test_rotary_inertia_energy_conserved_by_full_model(rotary):
    """The system shall conserve E = m s0'^2/2 + (rhoJ/2) int theta_t^2 + (EJ/2) int k^2 with the full
    (s0channel) (its Euler-Lagrange equation), while (formula) conserves only m s0'^2/2 + U."""
    rod, full, formula = rotary
    E_full, E_trans = energies(rod, full)
    assert np.max(np.abs(E_full / E_full[0] - 1)) < 1e-9
    assert np.max(np.abs(E_trans / E_trans[0] - 1)) > 1e-2
    F_full, F_trans = energies(rod, formula)
    assert np.max(np.abs(F_trans / F_trans[0] - 1)) < 1e-9
    assert np.max(np.abs(F_full / F_full[0] - 1)) > 1e-2


def test_rotary_inertia_changes_the_motion(rotary):
    """The system shall slow the exit with rhoJ > 0: V = sqrt(2 W / (m + rhoJ Q(xi2))) for the full model."""
    rod, full, formula = rotary
    W = float(cf.spiral_W(XI1, XI2, rod, K))
    v_full = full.state(full.t_final)[1]
    v_formula = formula.state(formula.t_final)[1]
    assert v_full == pytest.approx(math.sqrt(2 * W / (rod.m + rod.rhoJ * float(cf.spiral_Q(XI2, rod, K)))),
                                   rel=1e-6)
    assert v_formula == pytest.approx(float(cf.spiral_V(XI1, XI2, rod, K)), rel=1e-6)
    assert full.t_final > formula.t_final * 1.01
    # only the full model's reconstruction closes the s = L condition with the rhoJ terms of (eqc3)
    t = 0.5 * formula.t_final
    assert abs(full.fields(t).residual_L) < 1e-9
    assert abs(formula.fields(t).residual_L) > 1e-6


def test_effective_mass_uses_Q():
    """The system shall use m + rhoJ Q(s0), Q of (RandQ), and -rhoJ R, R = s0'^2 (k^2(s0+L) - k^2(s0))/2."""
    rod = Rod.spiral().replace(rhoJ=RHOJ)
    cm = ChannelModel(rod, Spiral(K), Zero())
    for s0, v in ((0.3, 0.0), (0.05, 0.2), (2.0, -1.0)):
        F = cm.force(0.0, s0, v)
        assert F.mass == pytest.approx(rod.m + RHOJ * float(cf.spiral_Q(s0, rod, K)), rel=1e-12)
        R = 0.5 * v ** 2 * ((K / (s0 + rod.L)) ** 2 - (K / s0) ** 2)
        assert F.rotary == pytest.approx(-RHOJ * R, rel=1e-12, abs=1e-300)
    assert ChannelModel(rod, Spiral(K), Zero(), model="formula").force(0.0, 0.3, 0.2).mass == rod.m


# ---- domains and errors ---------------------------------------------------------------------
def test_leaving_the_inner_end_of_the_spiral():
    """The system shall stop with status 'left_domain' and say where when the tail reaches the channel's
    inner end."""
    rod = Rod.spiral(gamma=0.3)
    sol = solve_channel(rod, Spiral(K, xi_inner=0.1), Alpha1(rod, K, V_SP, S_IN), S_IN, -V_SP, 40.0)
    assert sol.status == "left_domain"
    assert "left the path's domain" in sol.message and "s0 = 0.1" in sol.message
    assert sol.t_final == pytest.approx((S_IN - 0.1) / V_SP, abs=1e-4)


def test_leaving_the_outer_end_of_a_finite_path():
    """The system shall stop with status 'left_domain' when the head reaches the end of a finite path."""
    rod = Rod.spiral()
    xi = np.linspace(0.2, 1.2, 201)
    path = SampledPath(xi, K / xi, dk=-K / xi ** 2)
    sol = solve_channel(rod, path, Zero(), XI1, 0.0, 50.0)
    assert sol.status == "left_domain"
    s0 = sol.state(sol.t_final)[0]
    assert s0 + rod.L == pytest.approx(1.2, abs=1e-5)
    assert "[0.2, 1.2]" in sol.message


def test_approaching_the_spiral_centre_stops_with_a_message():
    """The system shall not hang when the driving force near the spiral's singular centre cannot be
    resolved: it raises SolverError naming t, s0 and the tail curvature once the budget is spent."""
    rod = Rod.spiral(gamma=0.3)
    with pytest.raises(SolverError, match=r"stalled after 8000 evaluations .* s0 = .* tail curvature"):
        solve_channel(rod, Spiral(K), Alpha1(rod, K, V_SP, S_IN), S_IN, -V_SP, 40.0, max_evaluations=8000)


def test_invalid_inputs_are_refused():
    """The system shall refuse bad parameters with a ParameterError naming them."""
    with pytest.raises(ParameterError, match="invalid parameter EJ "):
        Rod(L=0.5, EJ=-1e-3, rhoA=1.0)
    with pytest.raises(ParameterError, match="invalid parameter L "):
        Rod(L=0.0, EJ=1e-3, rhoA=1.0)
    rod = Rod.spiral()
    path = Spiral(K)
    bad = [(dict(s0_init=-0.1), "s0_init"), (dict(s0_init=math.nan), "s0_init"), (dict(t_end=0.0), "t_end"),
           (dict(t_end=math.inf), "t_end"), (dict(model="other"), "model"), (dict(s0dot_init=math.inf), "s0dot_init"),
           (dict(max_evaluations=0), "max_evaluations"), (dict(s0_stop=math.nan), "s0_stop")]
    for change, name in bad:
        kw = dict(s0_init=XI1, s0dot_init=0.0, t_end=1.0)
        kw.update(change)
        with pytest.raises(ParameterError, match=f"invalid parameter {name} "):
            solve_channel(rod, path, Zero(), **kw)
    with pytest.raises(ParameterError, match="rhoA"):
        solve_channel(Rod(L=0.5, EJ=1e-3, rhoA=0.0), path, Zero(), XI1, 0.0, 1.0)
    with pytest.raises(ParameterError, match="invalid parameter panels "):
        ChannelModel(rod, path, Zero(), panels=0)


def test_sampled_spiral_reproduces_the_analytic_passive_motion():
    """The system shall move a rod along a SampledPath of the spiral's k (Hermite, 561 knots) as along the
    analytic Spiral: exit speed within the interpolation error of (V) (Hermite, h = 2.5e-3 m:
    h^4 max|k|/384 ~ 8e-9 1/m on k ~ 27 1/m, i.e. ~3e-10 relative; measured 2e-10)."""
    rod = Rod.spiral()
    xi = np.linspace(0.2, 1.6, 561)
    path = SampledPath(xi, K / xi, dk=-K / xi ** 2)
    sol = solve_channel(rod, path, Zero(), XI1, 0.0, 100.0, s0_stop=XI2)
    assert sol.status == "target"
    V = float(cf.spiral_V(XI1, XI2, rod, K))
    assert abs(sol.state(sol.t_final)[1] / V - 1) < 1e-8
    cm = ChannelModel(rod, path, Zero())
    # the active integral sees the knots: exact for alpha = 1 against the spline's own k(b) - k(a)
    act_one = UserActuation(lambda s, t: np.ones_like(s))
    F = ChannelModel(rod, path, act_one).force(0.0, 0.31, 0.0)
    assert F.active == pytest.approx(rod.EJ * float(path.k(0.81) - path.k(0.31)), rel=1e-13)
    assert cm.force(0.0, 0.31, 0.0).active == 0.0


def test_numpy_scalars_are_valid_parameters():
    """The system shall accept numpy scalars as rod parameters and refuse booleans."""
    rod = Rod(L=np.float64(0.5), EJ=np.float32(1e-3), rhoA=np.int64(1))
    assert rod.m == pytest.approx(0.5)
    with pytest.raises(ParameterError, match="invalid parameter gamma "):
        Rod(L=0.5, EJ=1e-3, rhoA=1.0, gamma=True)
