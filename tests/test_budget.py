"""The lateral-force budget of the continuum (continuum/budget.py) on serpentine-bend, both tails."""
import math

import numpy as np
import pytest

from activerod.continuum.budget import lateral_budget
from activerod.continuum.freepath import solve_free_path
from activerod.continuum.paths import Sinusoid
from activerod.continuum.problems import FreePathProblem
from activerod.continuum.rod import G_ACCEL, ParameterError, Rod
from activerod.continuum.steering import serpentine

ROD = Rod.snake()
ZETA, N, V = 18.5, 3, 0.1
T = 2 * math.pi * ROD.L / (2 * math.pi * N) / V       # one wave period, 4.33 s
TIMES = (0.4, 1.7, 3.1)


@pytest.fixture(scope="module", params=["paper", "free"])
def bend(request):
    """serpentine-bend (alpha_bend + min-norm steering) over one period, AB4 at dt = 2e-3 s."""
    pb = FreePathProblem(ROD, Sinusoid.with_waves(ZETA, ROD.L, N), serpentine(ROD, ZETA, N, V, base="bend"),
                         s0dot_init=V, t_end=T, tail=request.param)
    sol = solve_free_path(pb, dt=2e-3, method="ab4")
    assert sol.status == "completed"
    return sol


def test_budget_equals_the_fields_at_the_sampled_times(bend):
    b = lateral_budget(bend, times=TIMES)
    fields = [bend.fields(t) for t in TIMES]
    assert b.tail == bend.problem.tail and b.status == "completed"
    assert b.max_f == max(np.abs(fl.f).max() for fl in fields)
    assert b.max_tail_force == max(abs(fl.end_loads()["tail_force"]) for fl in fields)
    assert b.max_head_force == max(abs(fl.end_loads()["head_force"]) for fl in fields)
    assert b.max_tail_couple == max(abs(fl.end_loads()["tail_couple"]) for fl in fields)
    assert b.t_max_f in TIMES and 0.0 <= b.s_max_f <= ROD.L
    assert b.mu_lat_required == pytest.approx(b.max_f / (ROD.rhoA * G_ACCEL), rel=1e-15)
    assert b.tail_force_per_weight == pytest.approx(b.max_tail_force / (ROD.m * G_ACCEL), rel=1e-15)
    assert b.to_dict()["mu_lat_required"] == b.mu_lat_required
    # the tail couple is M(0) = EJ (k(s0) - alpha(0, t)) of the solution
    fl = fields[0]
    assert abs(fl.M[0]) == pytest.approx(ROD.EJ * abs(fl.k[0] - fl.alpha[0]), rel=1e-12)


def test_default_grid_resolves_the_maximum(bend):
    """On the default grid (201 instants over the run) max |f| is within 1 % of the maximum found
    on a 10 times finer grid around the instant where it occurs."""
    b = lateral_budget(bend)
    assert len(b.times) == 201 and b.times[-1] == bend.t_final
    step = b.times[1] - b.times[0]
    fine = np.clip(b.t_max_f + np.linspace(-step, step, 21), 0.0, bend.t_final)
    local = lateral_budget(bend, times=fine)
    assert b.max_f <= local.max_f * (1 + 1e-12)
    assert b.max_f > 0.99 * local.max_f
    assert 0.5 < b.mu_lat_required < 5.0          # O(1): f is comparable to the rod's weight per length


def test_bad_samples_refused(bend):
    with pytest.raises(ParameterError, match="samples"):
        lateral_budget(bend, samples=1)


def test_fields_read_the_path_as_its_own_methods(bend):
    """reconstruct locates the body once among the created pieces (CreatedPath.jet): the values are
    those of k, k_s, k_ss, theta, point, to the last digit, head piece and junction included."""
    for t in (0.0, 0.4011, 1.7, bend.t_final):
        path, fl = bend.path_at(t), bend.fields(t)
        xi = fl.xi
        names = ("k", "k_s", "k_ss", "theta", "point")
        for name, value in zip(names, path.jet(xi, names)):
            np.testing.assert_array_equal(value, getattr(path, name)(xi))
        np.testing.assert_array_equal(fl.k, path.k(xi))
        np.testing.assert_array_equal(fl.theta, path.theta(xi))
        np.testing.assert_array_equal(np.stack([fl.x, fl.y], -1), path.point(xi))


def test_piece_table_filled_late_reads_as_a_fresh_one(bend):
    """The table of complete pieces, filled for the whole store, gives a shorter path (an earlier
    instant) the values of a table built for that path alone."""
    from activerod.continuum.freepath import CreatedPath
    cp = bend.created_path
    full = cp.k(np.linspace(cp.xi_min, cp.xi_max, 500))     # fills the table for every node
    assert full.size == 500
    n = cp.n_nodes // 3
    fresh = {key: v for key, v in cp._b.items() if key != "pieces"}
    a = CreatedPath(cp.initial, cp.xi_min, cp.xi_j, cp._b, n)
    b = CreatedPath(cp.initial, cp.xi_min, cp.xi_j, fresh, n)
    xi = np.linspace(a.xi_min, a.xi_max, 301)
    for name in ("k", "k_s", "k_ss", "theta", "point"):
        np.testing.assert_array_equal(getattr(a, name)(xi), getattr(b, name)(xi))
