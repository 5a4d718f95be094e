"""The free-path time methods: every registered method shows its declared order in dt."""
import math

import numpy as np
import pytest

from activerod.continuum import time_methods
from activerod.continuum.freepath import solve_free_path
from activerod.continuum.paths import Sinusoid
from activerod.continuum.problems import FreePathProblem
from activerod.continuum.rod import ParameterError, Rod
from activerod.continuum.steering import serpentine
from activerod.continuum.time_methods import METHODS, FixedStepMethod, get_method

ROD = Rod.snake()
DTS = (0.04, 0.02, 0.01)


class Heun(FixedStepMethod):
    """Explicit trapezoidal rule (second order): a third method is one class and one registry line."""

    name, order, evaluations_per_step = "heun", 2, 2

    def step(self, accel, i, h, s, v, V, A):
        a2 = accel(i + 1, False, s + h * v, v + h * A[i])
        if a2 is None:
            return None
        return s + h * v + 0.5 * h * h * A[i], v + 0.5 * h * (A[i] + a2)


@pytest.fixture(scope="module")
def problem_and_reference():
    """alpha_bend + steering with s0'(0) = 1.05 V over 1 s: s0 departs from V t smoothly (the
    steering term is analytic in t), so the error is the time method's, not round-off. Reference:
    RK4 at dt = 1e-3 s, whose own error (~1e-13 m by the fitted law) is far below the errors fitted."""
    pb = FreePathProblem(ROD, Sinusoid.with_waves(18.5, ROD.L, 3), serpentine(ROD, 18.5, 3, 0.1, base="bend"),
                         s0dot_init=0.1, t_end=1.0, perturb=0.05)
    return pb, solve_free_path(pb, dt=1e-3)


def observed_order(pb, ref, method):
    errs = []
    for dt in DTS:
        sol = solve_free_path(pb, dt=dt, method=method)
        assert sol.status == "completed" and sol.method == method
        errs.append(np.abs(sol.s0 - ref.sample(sol.t)[0]).max())
    slope = np.polyfit(np.log(DTS), np.log(errs), 1)[0]
    return slope, errs


@pytest.mark.parametrize("name", list(METHODS) + ["heun"])
def test_observed_dt_order_equals_the_declared_order(problem_and_reference, monkeypatch, name):
    """Least-squares slope of log(max |s0 - s0_ref|) against log(dt) over dt = 0.04, 0.02, 0.01 s is
    the declared order to 0.25 (measured: rk4 4.02, ab4 3.95, heun 2.0; docs/freepath.md)."""
    monkeypatch.setitem(METHODS, "heun", Heun)
    pb, ref = problem_and_reference
    slope, errs = observed_order(pb, ref, name)
    assert min(errs) > 1e-11, errs           # far above the reference's error and round-off
    assert abs(slope - METHODS[name].order) < 0.25, (name, slope, errs)


def test_registry_declares_order_and_cost():
    for name, cls in METHODS.items():
        m = get_method(name)
        assert m.name == name and isinstance(cls.order, int) and cls.order >= 1
        assert cls.evaluations_per_step >= 1


@pytest.mark.parametrize("bad", ["euler", "RK4", None, 4])
def test_unknown_method_is_one_line_parameter_error(bad):
    with pytest.raises(ParameterError) as exc:
        get_method(bad)
    msg = str(exc.value)
    assert "\n" not in msg and "method" in msg and all(repr(k) in msg for k in METHODS)


def test_force_evaluations_per_step_as_declared(problem_and_reference):
    pb, _ = problem_and_reference
    for name in METHODS:
        sol = solve_free_path(pb, dt=0.01, method=name)
        m = METHODS[name]
        # AB4 starts with three RK4 steps; every method evaluates once more at t = 0
        start = 3 * (4 - m.evaluations_per_step) if name == "ab4" else 0
        assert sol.model.n_force == m.evaluations_per_step * sol.n_steps + start + 1, name
    assert math.isclose(time_methods.RK4.order, 4) and time_methods.AB4.order == 4
