"""The engine-independent chain discretisation: layouts, rest angles, placement, and the chain's own
energy balance against the continuum's closed-form exit speed on the passive spiral."""
import math

import numpy as np
import pytest

from activerod.continuum.actuation import AlphaBend, Zero
from activerod.continuum.paths import Circle, Sinusoid, Spiral
from activerod.continuum.rod import ParameterError, Rod
from activerod.multibody.chain import LAYOUTS, build_chain

ROD = Rod.spiral()


def spiral_V(rod=ROD, K=8.0, xi1=0.3, xi2=1.0):
    """Continuum exit speed of the passive spiral, V = sqrt(2 W / m), W = U(xi1) - U(xi2),
    U(s0) = EJ L K^2 / (2 s0 (s0 + L)) (Section 3(b))."""
    U = lambda s0: rod.EJ * rod.L * K ** 2 / (2 * s0 * (s0 + rod.L))
    return math.sqrt(2 * (U(xi1) - U(xi2)) / rod.m)


def test_spiral_V_is_the_papers_value():
    assert spiral_V() == pytest.approx(0.47329, abs=5e-6)


@pytest.mark.parametrize("N", [2, 3, 8, 33])
def test_weights_are_cells_of_the_rod(N):
    """end-corrected and tiled cells tile [0, L]; the uniform chain misses the two end half-cells."""
    L = ROD.L
    for layout in ("end-corrected", "tiled"):
        if layout == "tiled" and N < 3:
            continue
        ch = build_chain(ROD, N, layout)
        assert ch.joint_weight.sum() == pytest.approx(L, rel=1e-14)
        assert ch.link_lengths.sum() == pytest.approx(L, rel=1e-14)
        assert ch.node_s[-1] == L
    ch = build_chain(ROD, N, "uniform")
    assert ch.joint_weight.sum() == pytest.approx(L - L / N, rel=1e-14)


def test_end_stiffness():
    N = 10
    EJ, L = ROD.EJ, ROD.L
    ec = build_chain(ROD, N, "end-corrected")
    ds = L / N
    assert ec.joint_stiffness[0] / (EJ / ds) == pytest.approx(1.5, rel=1e-14)
    assert ec.joint_stiffness[-1] / (EJ / ds) == pytest.approx(1.5, rel=1e-14)
    assert np.allclose(ec.joint_stiffness[1:-1], EJ / ds, rtol=1e-14)
    ti = build_chain(ROD, N, "tiled")
    h = L / (N - 1)
    assert ti.link_lengths[0] == pytest.approx(h / 2) and ti.link_lengths[-1] == pytest.approx(h / 2)
    assert ti.joint_stiffness[0] / (EJ / h) == pytest.approx(16 / 9, rel=1e-14)
    assert ti.joint_stiffness[-1] / (EJ / h) == pytest.approx(16 / 9, rel=1e-14)
    un = build_chain(ROD, N, "uniform")
    assert np.allclose(un.joint_stiffness, EJ / ds, rtol=1e-14)


def test_rest_angles_are_alpha_at_the_joint_times_turning_length():
    rod = Rod.snake()
    act = AlphaBend(rod, 18.5, 3, 0.1)
    for layout in LAYOUTS:
        ch = build_chain(rod, 12, layout)
        t = 0.37
        expect = act.alpha(ch.joint_s, t) * 0.5 * (ch.link_lengths[:-1] + ch.link_lengths[1:])
        assert np.allclose(ch.rest_angles(act, t), expect, rtol=1e-14, atol=0)
    assert np.all(build_chain(rod, 12).rest_angles(Zero(), 1.0) == 0)


def test_bad_parameters_are_named():
    with pytest.raises(ParameterError, match="N"):
        build_chain(ROD, 1)
    with pytest.raises(ParameterError, match="N"):
        build_chain(ROD, 4.0)
    with pytest.raises(ParameterError, match="layout"):
        build_chain(ROD, 8, "zigzag")
    with pytest.raises(ParameterError, match="node_mass_fraction"):
        build_chain(ROD, 8).masses(1.0)
    with pytest.raises(ParameterError, match="fit"):
        build_chain(ROD, 8).placement(Circle(1.0), 0.0, fit="spline")


def test_masses_conserve_the_rod():
    ch = build_chain(ROD, 16, "tiled")
    for f in (0.0, 0.5, 0.9):
        mL, IL, mN = ch.masses(f)
        assert mL.sum() + mN.sum() == pytest.approx(ROD.m, rel=1e-14)
        assert np.all(IL > 0)
        assert mN.sum() == pytest.approx(f * ROD.m, rel=1e-14)


@pytest.mark.parametrize("path,s0", [(Spiral(8), 0.3), (Sinusoid.with_waves(18.5, 1.3, 3), 0.05)])
def test_chord_placement_is_an_inscribed_rigid_motion(path, s0):
    rod = Rod(L=0.5, EJ=1e-3, rhoA=1.0)
    ch = build_chain(rod, 20, "end-corrected")
    pl = ch.placement(path, s0, 0.3, fit="chord")
    P = pl["node_xy"]
    d = np.diff(P, axis=0)
    assert np.allclose(np.hypot(d[:, 0], d[:, 1]), ch.link_lengths, rtol=0, atol=1e-13)
    assert np.allclose(path.point(pl["xi"]), P, atol=1e-15)
    assert pl["xi"][0] == s0
    # rigid links: no stretching rate, and link velocity/spin consistent with the node velocities
    V = pl["node_velocity"]
    dv = np.diff(V, axis=0)
    assert np.max(np.abs(np.sum(d * dv, axis=1))) < 1e-12
    perp = np.stack([-d[:, 1], d[:, 0]], axis=1)
    assert np.allclose(dv, pl["link_omega"][:, None] * perp, atol=1e-12)
    # the tail moves along the path at the requested speed
    assert np.allclose(V[0], 0.3 * path.tangent(np.array([s0]))[0], atol=1e-15)
    # the arc fit puts nodes at s0 + node_s instead: chords shorter than the links
    pa = ch.placement(path, s0, fit="arc")
    da = np.diff(pa["node_xy"], axis=0)
    assert np.all(np.hypot(da[:, 0], da[:, 1]) < ch.link_lengths)


def _order(N, err):
    return -np.polyfit(np.log(N), np.log(np.abs(err)), 1)[0]


def test_inscribed_energy_gives_the_first_and_second_order_chains():
    """The chain's own energy balance (no time stepping) reproduces the N error of the discrete model:
    uniform first order, end-corrected and tiled second order, over N = 32..128 (engines notes)."""
    path = Spiral(8)
    V = spiral_V()
    Ns = np.array([32, 64, 128])
    err = {}
    for layout in LAYOUTS:
        e = []
        for N in Ns:
            ch = build_chain(ROD, int(N), layout)
            U1, _ = ch.inscribed_energy(path, 0.3, node_mass_fraction=0.5)
            U2, M2 = ch.inscribed_energy(path, 1.0, node_mass_fraction=0.5)
            e.append(math.sqrt(2 * (U1 - U2) / M2) / V - 1)
        err[layout] = np.array(e)
    assert 0.85 < _order(Ns, err["uniform"]) < 1.15
    assert err["uniform"][1] == pytest.approx(-1.16e-2, rel=0.03)     # engines notes' table, N = 64
    for layout in ("end-corrected", "tiled"):
        assert _order(Ns, err[layout]) > 1.8
        assert abs(err[layout][1]) < 1e-3


# ---- the chain-run driver (multibody.driver) ------------------------------------------------------
from activerod.multibody.driver import ChainDriver, Drift  # noqa: E402
from activerod.multibody.record import SimulationError  # noqa: E402


class SlidingChain(ChainDriver):
    """A straight chain sliding along x, with Coulomb friction gamma per unit length and a viscous
    drag c [N s/m], integrated by explicit Euler: a real simulator whose answers are known. With
    friction alone it decelerates at a = gamma / rhoA exactly (the scheme is exact for constant
    force), and its discrete energy balance closes exactly; the drag is unstable for dt > 2 m / c."""

    engine = "sliding"

    def __init__(self, rod, N, dt, t_end, v0, drag=0.0, speed_bound=math.inf, **kw):
        super().__init__(build_chain(rod, N, "uniform"), dt, t_end, s0_init=0.0, s0dot_init=v0, **kw)
        self.m, self.F_c = rod.rhoA * rod.L, rod.gamma * rod.L
        # numpy floats: a blown-up run overflows to inf and nan (Python floats would raise)
        self.x, self.v, self.c, self.speed_bound = np.float64(0.0), np.float64(v0), float(drag), speed_bound

    def _observe(self):
        return self.x

    def _s0_dot(self):
        return self.v

    def _head(self):
        return self.x + self.chain.rod.L, 0.0

    def _energy(self):
        with np.errstate(over="ignore", invalid="ignore"):
            return 0.5 * self.m * self.v ** 2, 0.0, None, None, self.c * self.v ** 2 + self.F_c * abs(self.v)

    def _forces(self):
        return {"f_link": np.zeros(self.chain.N)}          # a straight chain carries no lateral load

    def _shape(self):
        n = self.chain.N + 1
        return {"x": self.x + self.chain.node_s, "y": np.zeros(n), "link_angle": np.zeros(n - 1)}

    def _check(self):
        return np.array([self.x, self.v]), (Drift("max_speed", abs(self.v), self.speed_bound, "the speed [m/s]"),)

    def _step_impl(self):
        with np.errstate(over="ignore", invalid="ignore"):
            F = -self.c * self.v - self.F_c * np.sign(self.v)
            self.x += self.v * self.dt
            self.v += F / self.m * self.dt


def test_driver_records_snapshots_and_the_stop_event():
    """No friction: s0 = v0 t. Records every record_dt, the last one interpolated to s0_stop (exact
    for a linear s0), a snapshot's shape at the nearest step and its forces over the window."""
    rod = Rod(L=0.2, EJ=1e-3, rhoA=1.0)
    run = SlidingChain(rod, 4, 1e-2, 1.0, 0.1, s0_stop=0.05, record_dt=0.1, snapshot_times=(0.2,),
                       force_window=0.05)
    tr = run.run()
    assert tr.status == "completed" and "s0_stop" in tr.message
    assert np.allclose(np.diff(tr.time[:-1]), 0.1, rtol=1e-9)
    assert tr.time[-1] == pytest.approx(0.5, abs=1e-12) and tr.s0[-1] == 0.05
    snap = tr.snapshots[0]
    assert snap.t == pytest.approx(0.2) and snap.x[0] == pytest.approx(0.02, abs=1e-15)
    assert tr.params["force_samples"] == {"0.2": 5}            # steps 18..22: +-round(0.025 / dt)
    assert np.allclose(tr.head[:, 0] - tr.s0, rod.L)
    assert tr.diagnostics["energy_balance"] < 1e-12           # no force: T is constant
    with pytest.raises(RuntimeError, match="ended"):
        run.step()


def test_driver_stall_and_energy_balance():
    """Coulomb friction alone: s0' falls linearly at gamma / rhoA and the run stops, 'stalled', within
    a step of v0 rhoA / gamma; T + D stays T(0) (the trapezoidal D is exact for a linear speed)
    except over the last step, where the speed crosses zero."""
    rod = Rod(L=0.2, EJ=1e-3, rhoA=1.0, gamma=0.5)
    dt, v0 = 1e-3, 0.1
    run = SlidingChain(rod, 4, dt, 1.0, v0, stall_speed=0.0, energy_dt=dt)
    steps = 0
    while run.step():
        steps += 1
        assert run.trajectory().status == "running"
    tr = run.trajectory()
    assert tr.status == "stalled" and "s0'" in tr.message
    assert abs(tr.time[-1] - v0 * rod.rhoA / rod.gamma) <= dt
    assert np.allclose(tr.s0_dot, v0 - rod.gamma / rod.rhoA * tr.time, atol=1e-12)
    E0 = 0.5 * rod.rhoA * rod.L * v0 ** 2
    err = np.abs(tr.diagnostics["energy_error"])
    assert np.max(err[:-1]) < 1e-12 * E0 and err[-1] < 1e-3 * E0


def test_driver_blow_up_stops_with_where_and_the_partial_trajectory():
    """The explicit drag at dt = 3 m / c: |v| grows by 2 a step; the speed bound catches it."""
    rod = Rod(L=0.2, EJ=1e-3, rhoA=1.0)
    m = rod.rhoA * rod.L
    run = SlidingChain(rod, 4, 3e-2, 10.0, 0.1, drag=m / 1e-2, speed_bound=10.0, check_every=1)
    with pytest.raises(SimulationError, match="the speed .* beyond the bound") as e:
        run.run()
    assert e.value.step == 7 and e.value.t == pytest.approx(0.21)    # 0.1 * 2^7 > 10 m/s
    part = e.value.partial
    # the records run to the failing step (recorded before it is checked)
    assert part.status == "failed" and len(part.time) == 8 and part.diagnostics["max_speed"] == pytest.approx(6.4)
    # a non-finite state is caught even when no drift says so
    run = SlidingChain(rod, 4, 3e-2, 100.0, 1e300, drag=m / 1e-2, check_every=1)
    with pytest.raises(SimulationError, match="non-finite state"):
        run.run()
