"""Where a study's runs execute: in this process, a local process pool, or a Dask cluster.

Every executor has map_unordered(fn, items) -> iterator of (item, fn(item)) and close().
"""
from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor, as_completed

from .cache import run_key


class SerialExecutor:
    """Runs in this process (jobs = 1)."""

    def map_unordered(self, fn, items):
        for it in items:
            yield it, fn(it)

    def close(self):
        pass


class PoolExecutor:
    """A local process pool (concurrent.futures, spawn start method)."""

    def __init__(self, jobs: int):
        self.pool = ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"))

    def map_unordered(self, fn, items):
        futs = {self.pool.submit(fn, it): i for i, it in enumerate(items)}
        for f in as_completed(futs):
            yield items[futs[f]], f.result()

    def close(self):
        self.pool.shutdown()


class DaskExecutor:
    """Runs on an existing dask.distributed cluster (optional extra: pip install 'activerod[dask]')."""

    def __init__(self, address: str):
        try:
            from distributed import Client
        except ImportError as exc:
            raise RuntimeError("--scheduler needs dask.distributed: pip install 'activerod[dask]'") from exc
        self.client = Client(address)

    def map_unordered(self, fn, items):
        from distributed import as_completed as dask_completed
        futs = {}
        for i, it in enumerate(items):
            futs[self.client.submit(fn, it, pure=False, key=f"activerod-{run_key(it)[:12]}-{i}")] = i
        for f in dask_completed(list(futs)):
            yield items[futs[f]], f.result()

    def close(self):
        self.client.close()


def make_executor(jobs: int = 1, scheduler: str | None = None):
    if scheduler:
        return DaskExecutor(scheduler)
    if jobs and jobs > 1:
        return PoolExecutor(jobs)
    return SerialExecutor()


