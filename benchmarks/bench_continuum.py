"""Wall time of the channel continuum solves of Section 3 and of their field reconstruction.

Run from the repository root: python benchmarks/bench_continuum.py [--repeat R]
Prints, per case, the best of R wall times of solve_channel, the number of evaluations of
(s0channel), and the time to reconstruct the fields at 3 snapshots with 400 panels.
Goal: each solve well under a second.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from activerod.continuum.actuation import Alpha1, Alpha2, AlphaAct, AlphaBend, Zero  # noqa: E402
from activerod.continuum.channel import solve_channel  # noqa: E402
from activerod.continuum.paths import Sinusoid, Spiral  # noqa: E402
from activerod.continuum.rod import Rod  # noqa: E402


def cases():
    """(name, solve_channel arguments, snapshot times) of the channel cases."""
    K = 8.0
    passive = Rod.spiral()
    active = Rod.spiral(gamma=0.3)
    snake = Rod.snake()
    sin_path = Sinusoid.with_waves(18.5, snake.L, 3)
    T = 2 * math.pi * sin_path.lam / 0.1
    sin_times = [p * sin_path.lam / 0.1 for p in (0.0, 2 * math.pi / 3, 4 * math.pi / 3)]
    out = [("spiral-passive", (passive, Spiral(K), Zero(), 0.3, 0.0, 100.0), {"s0_stop": 1.0}, None)]
    for cls in (Alpha1, Alpha2):
        out.append((f"spiral-{cls.name.replace('_', '')}",
                    (active, Spiral(K), cls(active, K, 0.05, 1.0), 1.0, -0.05, 16.5), {"s0_stop": 0.2},
                    [0.0, 8.0, 16.0]))
    for cls in (AlphaBend, AlphaAct):
        out.append((f"sinusoid-{cls.name.split('_')[1]}",
                    (snake, sin_path, cls(snake, 18.5, 3, 0.1), 0.0, 0.1, T), {}, sin_times))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="repetitions; the best time is shown")
    args = ap.parse_args(argv)
    print(f"{'case':<18}{'solve [s]':>11}{'evals':>8}{'t_final [s]':>13}{'3 fields [s]':>14}  status")
    for name, a, kw, snaps in cases():
        best, sol = math.inf, None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            sol = solve_channel(*a, **kw)
            best = min(best, time.perf_counter() - t0)
        if snaps is None:
            snaps = [0.0, 0.5 * sol.t_final, sol.t_final]
        fbest = math.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            for t in snaps:
                sol.fields(t, n_panels=400)
            fbest = min(fbest, time.perf_counter() - t0)
        print(f"{name:<18}{best:>11.4f}{sol.model.n_evaluations:>8d}{sol.t_final:>13.4f}{fbest:>14.4f}  {sol.status}")


if __name__ == "__main__":
    main()
