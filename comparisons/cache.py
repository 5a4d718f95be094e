"""On-disk cache of simulation runs, keyed by everything that affects their result.

The key hashes the run's full specification (case, every parameter, engine, N, layout, dt, horizon,
options), the versions of numpy, scipy, pymunk and MuJoCo, and a hash of the source of continuum/
and multibody/. Entries are JSON files written atomically (temporary file + os.replace), so an
interrupted study resumes and a changed parameter or code never reuses a stale result.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from functools import lru_cache
from pathlib import Path

DEFAULT_DIR = ".activerod-cache"


@lru_cache(maxsize=None)
def code_version(packages: tuple = ("continuum", "multibody")) -> str:
    """sha256 over the source files of the packages whose code decides a run's numbers (and, for
    the report's figures and tables, of comparisons/ too)."""
    import importlib
    h = hashlib.sha256()
    for pkg in (importlib.import_module(f"activerod.{name}") for name in packages):
        root = Path(pkg.__file__).parent
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root.parent)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


@lru_cache(maxsize=None)
def versions() -> dict:
    import platform

    import numpy
    import scipy
    out = {"numpy": numpy.__version__, "scipy": scipy.__version__, "python": platform.python_version(),
           "activerod_code": code_version()}
    try:
        import pymunk
        out["pymunk"] = pymunk.version
    except ImportError:  # pragma: no cover - a dependency
        out["pymunk"] = None
    try:
        import mujoco
        out["mujoco"] = mujoco.__version__
    except ImportError:  # pragma: no cover
        out["mujoco"] = None
    try:
        from importlib.metadata import version
        out["activerod"] = version("activerod")
    except Exception:
        out["activerod"] = None
    return out


def run_key(spec: dict) -> str:
    payload = json.dumps({"spec": spec, "versions": {k: v for k, v in versions().items() if k != "activerod"}},
                         sort_keys=True, default=repr)
    return hashlib.sha256(payload.encode()).hexdigest()


class RunCache:
    """A directory of cached runs. disabled=True turns it into a no-op."""

    def __init__(self, directory: str | os.PathLike | None = None, disabled: bool = False):
        self.dir = Path(directory or os.environ.get("ACTIVEROD_CACHE", DEFAULT_DIR))
        self.disabled = disabled

    def _path(self, key: str) -> Path:
        return self.dir / key[:2] / f"{key}.json"

    def get(self, key: str):
        if self.disabled:
            return None
        p = self._path(key)
        try:
            with open(p) as fh:
                return json.load(fh)
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def put(self, key: str, value: dict) -> None:
        if self.disabled:
            return
        p = self._path(key)
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=".tmp-", suffix=".json")
        try:
            with os.fdopen(fd, "w") as fh:
                json.dump(value, fh)
            os.replace(tmp, p)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise


def artifact_key(kind: str, payload) -> str:
    """Key of a post-processed artifact (a study's tables and figures, a continuum check): its
    inputs, the library versions and the source of all three packages."""
    text = json.dumps({"kind": kind, "payload": payload, "versions": versions(),
                       "code": code_version(("continuum", "multibody", "comparisons"))},
                      sort_keys=True, default=repr)
    return "a" + hashlib.sha256(text.encode()).hexdigest()[1:]
