"""Cost of the free-path solver: time per step at two horizons, and the time of 10^4 steps.

Run: python benchmarks/bench_freepath.py [--orders] [--fields] [--budget]  (from the repository
root). Prints figures; asserts nothing. --orders: the observed dt order of every time method in
continuum.time_methods.METHODS; --fields: f over the whole body against the serpentine's closed form
for several dt; --budget: the lateral-force budget (continuum.budget) of the serpentine cases and
its cost. The cost per step should not grow with the horizon (the created path behind the tail is
not searched, the quadrature has a fixed size); the goal is 10^4 steps in under a second.
The machine line (numpy.sin of 256 points plus two operations) gives a scale for comparing the
figures between machines: the cost is numpy call overhead, not arithmetic.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import timeit

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from types import SimpleNamespace

from activerod.continuum import closed_forms as cf
from activerod.continuum.actuation import UserActuation
from activerod.continuum.freepath import solve_free_path
from activerod.continuum.paths import Sinusoid
from activerod.continuum.problems import FreePathProblem
from activerod.continuum.rod import Rod
from activerod.continuum.steering import serpentine
from activerod.continuum.time_methods import METHODS

SERPENTINE = SimpleNamespace(zeta=18.5, n=3, V=0.1)     # the paper's serpentine (closed_forms params)

DT = 1e-3


def problem(t_end, V=0.1, generic=False):
    rod = Rod.snake()
    act = serpentine(rod, 18.5, 3, V)
    if generic:
        # the same alpha without a separable form: the solver calls alpha_s at every evaluation
        act = UserActuation(act.alpha, act.alpha_s, act.alpha_ss, act.alpha_t, name="generic")
    return FreePathProblem(rod, Sinusoid.with_waves(18.5, rod.L, 3), act, s0dot_init=V, t_end=t_end)


def run(t_end, method, generic=False):
    """(solution, wall time, cpu time) of one solve."""
    pb = problem(t_end, generic=generic)
    w0, c0 = time.perf_counter(), time.process_time()
    sol = solve_free_path(pb, dt=DT, method=method)
    return sol, time.perf_counter() - w0, time.process_time() - c0


def machine_scale() -> float:
    x = np.linspace(0.0, 1.0, 256)
    n = 20000
    return min(timeit.repeat(lambda: np.sin(x) * 2.0 + 1.0, number=n, repeat=5)) / n


def main():
    print(f"serpentine (alpha_act + min-norm steering), Rod.snake(), zeta = 18.5 1/m, n = 3, V = 0.1 m/s, "
          f"dt = {DT:g} s")
    print(f"machine: numpy.sin of 256 points + 2 operations takes {1e6 * machine_scale():.1f} us")
    print(f"{'method':>6} {'horizon':>8} {'steps':>6} {'wall us/step':>13} {'cpu us/step':>12} "
          f"{'evals/step':>10} {'us/eval':>8} {'tail s0 [m]':>11} {'window nodes':>12}")
    late = None
    for method in METHODS:
        for t_end in (2.0, 20.0):
            sol, wall, cpu = run(t_end, method)
            evals = sol.model.n_force / sol.n_steps
            print(f"{method:>6} {t_end:>7.0f}s {sol.n_steps:>6d} {1e6 * wall / sol.n_steps:>13.1f} "
                  f"{1e6 * cpu / sol.n_steps:>12.1f} {evals:>10.2f} {1e6 * cpu / sol.model.n_force:>8.1f} "
                  f"{sol.s0[-1]:>11.3f} {sol.max_window_nodes:>12d}")
            if method == "rk4" and t_end == 20.0:
                late = sol
    print("  (the tail reaches the created path at t = L/V = 13 s: the 20 s runs spend 7 s there, where "
          "no panel is split at the junction)")
    # the reference implementation of the same force (sorted nodes, the actuation's alpha_s,
    # CreatedPath objects): what FreePathSolution.state uses between steps
    for t in (1.0, 19.0):
        s0 = late.state(t)[0]
        path = late.path_at(t)
        n = 500
        c = timeit.timeit(lambda: late.model.force(t, s0, path), number=n) / n
        print(f"reference FreePathModel.force at t = {t:4.1f} s (s0 = {s0:.2f} m, head piece, "
              f"{path.n_nodes} nodes stored): {1e6 * c:.0f} us")
    sol, wall, cpu = run(2.0, "rk4", generic=True)
    print(f"generic actuation (no separable form), rk4 2 s: {1e6 * wall / sol.n_steps:.1f} us/step wall")
    for method in METHODS:
        sol, wall, cpu = run(10.0, method)
        print(f"10^4 steps ({method}): {wall:.2f} s wall, {cpu:.2f} s cpu  (goal < 1 s)"
              f"{'' if wall < 1 else '  -- goal not met'}")


def orders():
    """Observed dt order of every registered method: alpha_bend + steering, s0'(0) = 1.05 V, 1 s,
    against RK4 at dt = 1e-3 s (as tests/test_time_methods.py)."""
    rod = Rod.snake()
    pb = FreePathProblem(rod, Sinusoid.with_waves(18.5, rod.L, 3), serpentine(rod, 18.5, 3, 0.1, base="bend"),
                         s0dot_init=0.1, t_end=1.0, perturb=0.05)
    ref = solve_free_path(pb, dt=1e-3)
    dts = (0.04, 0.02, 0.01)
    for name, cls in METHODS.items():
        errs = [np.abs(s.s0 - ref.sample(s.t)[0]).max() for s in (solve_free_path(pb, dt=d, method=name) for d in dts)]
        slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
        print(f"{name}: declared order {cls.order}, observed {slope:.2f}; max |s0 - s0_ref| = "
              + ", ".join(f"{e:.2e}" for e in errs) + f" m at dt = {dts} s")


def fields():
    """max |f - f_closed| / max |f| over the whole body at the paper's snapshots, RK4, one period."""
    rod = Rod.snake()
    lam = rod.L / (6 * math.pi)
    T = 2 * math.pi * lam / 0.1
    times = (2 * math.pi / 3 * lam / 0.1, 4 * math.pi / 3 * lam / 0.1, 0.40037, T)
    print("whole-body f error / max|f| at t = " + ", ".join(f"{t:.4f}" for t in times) + " s")
    for dt in (2e-3, 1e-3, 5e-4, 2.5e-4):
        sol = solve_free_path(problem(T), dt=dt)
        errs = []
        for t in times:
            fl = sol.fields(t)
            ref = cf.f_serpentine(fl.s, t, rod, SERPENTINE, sol.actuation.steering, sol.actuation.delta)
            errs.append(np.abs(fl.f - ref).max() / np.abs(fl.f).max())
        print(f"  dt = {dt:g} s: " + ", ".join(f"{e:.2e}" for e in errs))


def budget():
    """The lateral-force budget of the serpentine cases over one period, both tails (AB4, 2 ms)."""
    from activerod.continuum.budget import lateral_budget
    rod = Rod.snake()
    T = 2 * math.pi * rod.L / (6 * math.pi) / 0.1
    for base in ("bend", "act"):
        for tail in ("paper", "free"):
            pb = FreePathProblem(rod, Sinusoid.with_waves(18.5, rod.L, 3), serpentine(rod, 18.5, 3, 0.1, base=base),
                                 s0dot_init=0.1, t_end=T, tail=tail)
            sol = solve_free_path(pb, dt=2e-3, method="ab4", panels=32)
            c0 = time.process_time()
            b = lateral_budget(sol)
            cpu = time.process_time() - c0
            print(f"alpha_{base} + steering, tail {tail} ({b.status}, to {b.times[-1]:.3f} s, {len(b.times)} "
                  f"instants): max|f| = {b.max_f:.4g} N/m at t = {b.t_max_f:.3f} s, s = {b.s_max_f:.3f} m; "
                  f"mu_lat_required = {b.mu_lat_required:.4g}; max|H(0)| = {b.max_tail_force:.4g} N "
                  f"({b.tail_force_per_weight:.3g} m g), max|H(L)| = {b.max_head_force:.4g} N "
                  f"({b.head_force_per_weight:.3g} m g), max|M(0)| = {b.max_tail_couple:.4g} N m; "
                  f"{cpu:.2f} s cpu ({1e3 * cpu / len(b.times):.2f} ms per instant)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--orders", action="store_true", help="observed dt order of every time method")
    ap.add_argument("--fields", action="store_true", help="whole-body f against the closed form")
    ap.add_argument("--budget", action="store_true", help="lateral-force budget of the serpentine cases")
    args = ap.parse_args()
    if not (args.orders or args.fields or args.budget):
        main()
    for flag, fun in ((args.orders, orders), (args.fields, fields), (args.budget, budget)):
        if flag:
            fun()
