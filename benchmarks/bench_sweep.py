"""A 16-member c_lat sweep at N = 64 (mujoco-native, serpentine-bend): batched through
mujoco.rollout (run_specs(batch=True), the path `activerod sweep` takes) against the same sweep
through the local process pool. Prints wall times and their ratio (measured in one run).

Run: python benchmarks/bench_sweep.py [--links 64] [--members 16] [--t-end 1.0] [--jobs 2]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from activerod.comparisons.cache import RunCache
from activerod.comparisons.cases import get_case
from activerod.comparisons.executors import make_executor
from activerod.comparisons.study import make_spec, run_specs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--links", type=int, default=64)
    ap.add_argument("--members", type=int, default=16)
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    case = get_case("serpentine-bend")
    c_lats = np.logspace(4, 6, a.members)
    specs = [make_spec(case, "mujoco-native", a.links, "uniform", "quick", None, None, {"c_lat": float(c)}, a.t_end)
             for c in c_lats]
    t0 = time.perf_counter()
    batched = run_specs(specs, RunCache(disabled=True), batch=True)
    t_batch = time.perf_counter() - t0
    ex = make_executor(a.jobs)
    try:
        run_specs(specs[:1], RunCache(disabled=True), ex)      # start the workers outside the timing
        t0 = time.perf_counter()
        pooled = run_specs(specs, RunCache(disabled=True), ex)
        t_pool = time.perf_counter() - t0
    finally:
        ex.close()
    worst = max(float(np.max(np.abs(np.asarray(b["trajectory"]["s0"]) - np.asarray(p["trajectory"]["s0"]))))
                for b, p in zip(batched, pooled))
    print(f"{a.members} members, N = {a.links}, t_end = {a.t_end} s: batched {t_batch:.2f} s, "
          f"process pool ({a.jobs} jobs) {t_pool:.2f} s, pool / batched = {t_pool / t_batch:.2f}; "
          f"largest s0 difference {worst:.2e} m")


if __name__ == "__main__":
    main()
