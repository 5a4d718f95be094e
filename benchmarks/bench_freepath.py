"""Cost of the free-path solver: time per step at two horizons, and the time of 10^4 steps.

Run: python benchmarks/bench_freepath.py  (from the repository root). Prints figures; asserts
nothing. The cost per step should not grow with the horizon (the created path behind the tail is
not searched, the quadrature has a fixed size); the goal is 10^4 steps in under a second.
The machine line (numpy.sin of 256 points plus two operations) gives a scale for comparing the
figures between machines: the cost is numpy call overhead, not arithmetic.
"""
from __future__ import annotations

import os
import sys
import time
import timeit

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from activerod.continuum.actuation import UserActuation
from activerod.continuum.freepath import solve_free_path
from activerod.continuum.paths import Sinusoid
from activerod.continuum.problems import FreePathProblem
from activerod.continuum.rod import Rod
from activerod.continuum.steering import serpentine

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
    for method in ("rk4", "ab4"):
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
    for method in ("rk4", "ab4"):
        sol, wall, cpu = run(10.0, method)
        print(f"10^4 steps ({method}): {wall:.2f} s wall, {cpu:.2f} s cpu  (goal < 1 s)"
              f"{'' if wall < 1 else '  -- goal not met'}")


if __name__ == "__main__":
    main()
