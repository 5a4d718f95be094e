"""The chain-run driver: the step loop's bookkeeping shared by every engine.

ChainDriver owns what a run records and checks (time series every `record_dt`, snapshots with
time-averaged forces, the energy balance E = T + U - W_act + D, drift and blow-up checks, the stop
event s0 = s0_stop, a stall speed, progress, the partial trajectory on failure); an engine's prepared
run subclasses it and implements the physics in private hooks. scipy's OdeSolver is the model:
the public step() does the bookkeeping around the engine's private _step_impl(). SI units.

Contract for an engine's subclass
---------------------------------
Call ``ChainDriver.__init__`` (keywords below), then implement the hooks. Step n is at t_n = n dt;
``self.n``, ``self.t`` hold the step whose state the hooks see. The first step() call does the
bookkeeping at t_0 only; every later one calls _step_impl() (from t_n to t_n + dt), sets n + 1
and does the bookkeeping at t_{n+1}; run() calls step() until the run ends (the horizon, the stop
event, or s0' <= stall_speed after t_0: status 'stalled'). The bookkeeping calls, in this order:

- ``_observe() -> float``: every step, first. Read the engine's state at t_n, do the per-step work
  that both the records and the next step need (e.g. projections on the path), return s0(t_n).
- ``_s0_dot() -> float``: s0'(t_n), on record steps (every step when ``stall_speed`` is set).
- ``_head() -> (x, y)``: the head's position at t_n [m] (a tuple), on record steps.
- ``_slip() -> float``: only when the class sets ``records_slip = True``; on record steps.
- ``_energy() -> (T, U, g, rest, P)``: on energy steps (every `energy_dt`, the stop and the last
  step): kinetic and bending energy [J] at t_n; g = dU/d(rest) (N-1,) and the rest angles in force
  (N-1,) [rad] (both None for a passive chain), from which the driver integrates the actuation work
  W_act = int g . d(rest) by the trapezoidal rule; P the dissipation rate >= 0 [W] (None: none), D
  = int P dt likewise. An engine that accumulates W_act or D itself inside _step_impl adds to
  ``self.energy.work`` / ``self.energy.dissipation`` and returns None for those terms; one that
  measures the balance against another scale replaces ``self.energy`` by an EnergyLedger subclass.
- ``_forces() -> dict``: on force steps (``self.force_steps``, the averaging windows of the
  snapshots): any of 'f_link' (N,) [N/m], 'F_node' (N+1,) [N], 'tension' (N,) [N]; each
  snapshot holds the mean over its window. An engine that must prepare something one step ahead
  reads ``(self.n + 1) in self.force_steps`` inside _step_impl.
- ``_shape() -> dict``: on snapshot steps: 'x', 'y' (N+1,) node positions [m], 'link_angle' (N,).
- ``_check() -> (state, drifts)``: every `check_every` steps and at the last step: an array whose
  entries must all be finite (None: no NaN check) and a sequence of :class:`Drift`; a value beyond
  its bound (or NaN) raises SimulationError naming it, t and the step; the largest value of each
  drift over the run goes into the diagnostics under the drift's name (e.g. 'max_joint_gap').
- ``_step_impl()``: advance the engine from t_n to t_{n+1} (forces, drive, the engine's step).
- ``_params() -> dict``, ``_diagnostics() -> dict``: the trajectory's params and the engine's own
  diagnostics (merged over the driver's: steps, wall_seconds, energy_*, drift maxima).
Any hook may raise SimulationError itself; the driver adds t, step and the partial trajectory.

Records: at t_0, at every step n with n % round(record_dt / dt) == 0 (every step for record_dt
None), at the last step; at the stop event the last record is interpolated to s0 = s0_stop.
Snapshot at time t_s: shape at the nearest step (>= first_shape_step), forces averaged over the
steps within +-force_window/2 of it (>= first_force_step: a force needs one step of momentum).
"""
from __future__ import annotations

import math
import sys
import time as _time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..continuum.rod import require
from .record import Snapshot, SimulationError, Trajectory

ENERGY_DT = 1e-3        # s, spacing of the energy-balance samples
CHECK_EVERY = 25        # steps between the drift and NaN checks
PROGRESS_EVERY = 500    # steps between progress-bar updates
PROGRESS_DELAY = 3.0    # s: the bar appears only for runs longer than this


@dataclass(frozen=True)
class Drift:
    """One measured drift of a run: value and bound in the same unit; where: a message (or a
    callable giving it, called only on failure) saying what and where, e.g. 'joint gap at link 3'."""

    name: str
    value: float
    bound: float
    where: Any = ""

    def message(self) -> str:
        return self.where() if callable(self.where) else str(self.where)


class SnapshotPlan:
    """Steps at which each snapshot takes its shape (the nearest step) and averages its forces."""

    def __init__(self, times, dt: float, nsteps: int, window: float = 0.0, first_force_step: int = 1,
                 first_shape_step: int = 0):
        self.items = []
        half = int(round(0.5 * window / dt))
        self.force_steps = set()
        for ts in sorted(float(t) for t in times):
            require(math.isfinite(ts) and ts >= 0, "snapshot_times", ts, "finite times >= 0 s")
            nc = int(round(ts / dt))
            if nc > nsteps:
                if ts > (nsteps + 0.5) * dt + 1e-12:
                    continue
                nc = nsteps          # the horizon itself, when dt does not divide it exactly
            nc = max(nc, first_shape_step)
            lo = max(first_force_step, nc - half)
            hi = max(lo, min(nsteps, nc + half))
            self.items.append({"t": ts, "n": nc, "lo": lo, "hi": hi, "forces": {}, "shape": None})
            self.force_steps.update(range(lo, hi + 1))
        self.shape_steps = {}
        for it in self.items:
            self.shape_steps.setdefault(it["n"], []).append(it)

    def add_forces(self, n: int, forces: dict) -> None:
        for it in self.items:
            if it["lo"] <= n <= it["hi"]:
                for k, v in forces.items():
                    if v is not None:
                        it["forces"].setdefault(k, []).append(v)

    def snapshots(self, chain) -> list:
        out = []
        for it in self.items:
            if it["shape"] is None:
                continue
            t, shape = it["shape"]
            fo = {k: np.mean(v, axis=0) for k, v in it["forces"].items() if v}
            f = fo.get("f_link", np.full(chain.N, np.nan))
            Fn = fo.get("F_node")
            out.append(Snapshot(t=t, x=shape["x"], y=shape["y"], s_link=chain.link_centre_s.copy(), f_link=f,
                                tension=fo.get("tension"), link_angle=shape.get("link_angle"), F_node=Fn,
                                s_node=None if Fn is None else chain.node_s.copy()))
        return out

    def samples(self) -> dict:
        """Force samples averaged per snapshot, by snapshot time."""
        return {str(it["t"]): len(it["forces"].get("f_link", ())) for it in self.items}


class EnergyLedger:
    """E(t) - E0 with E = T + U - W_act + D, sampled; W_act and D by the trapezoidal rule between
    samples (or accumulated by the engine into .work / .dissipation). scale: the largest of T, U,
    |W_act|, D seen (the balance's relative measure)."""

    def __init__(self):
        self.work = self.dissipation = 0.0
        self.T = self.U = 0.0
        self.E0 = None
        self.scale = 0.0
        self.times, self.errors = [], []
        self._g = self._rest = None
        self._P = 0.0
        self._t = None

    def sample(self, t: float, T: float, U: float, g=None, rest=None, P=None) -> None:
        if g is not None:
            if self._g is not None:
                self.work += 0.5 * float(np.dot(self._g + g, rest - self._rest))
            self._g, self._rest = g, np.array(rest, dtype=float)
        if P is not None:
            P = float(P)
            if self._t is not None:
                self.dissipation += 0.5 * (self._P + P) * (t - self._t)
            self._P = P
        self._t = t
        self.T, self.U = T, U = float(T), float(U)       # Python floats: a blown-up inf - inf is nan, silently
        E = T + U - self.work + self.dissipation
        if self.E0 is None:
            self.E0 = E
        self.scale = max(self.scale, T, U, abs(self.work), self.dissipation)
        self.times.append(t)
        self.errors.append(E - self.E0)

    def diagnostics(self, keep: int = 1000) -> dict:
        err = np.asarray(self.errors, dtype=float)
        scale = self.scale if self.scale > 0 else 1.0
        idx = np.unique(np.linspace(0, len(err) - 1, min(len(err), keep)).round().astype(int)) if len(err) else []
        return {"energy_balance": float(np.max(np.abs(err)) / scale) if err.size else float("nan"),
                "energy_scale": float(scale),
                "energy_time": [float(self.times[i]) for i in idx],
                "energy_error": [float(err[i]) for i in idx],
                "kinetic_energy": float(self.T), "bending_energy": float(self.U),
                "work_actuation": float(self.work), "friction_dissipation": float(self.dissipation)}


class ChainDriver:
    """Base of an engine's prepared run: step() and run() (module docstring for the hooks).

    Keywords: chain (multibody.chain.ChainGeometry), dt, t_end [s]; s0_init, s0dot_init [m, m/s];
    s0_stop [m] or None (the run stops when s0 reaches it); record_dt [s] or None (every step);
    snapshot_times [s]; force_window [s] (averaging window of snapshot forces, 0: one step);
    first_force_step, first_shape_step (see SnapshotPlan); energy_dt [s]; check_every [steps];
    stall_speed [m/s] or None (the run stops, status 'stalled', when s0' <= it after t_0);
    progress (tqdm bar on stderr, shown only on a terminal for a run longer than PROGRESS_DELAY);
    label (the bar's description)."""

    engine: ClassVar[str] = ""
    records_slip: ClassVar[bool] = False

    def __init__(self, chain, dt: float, t_end: float, *, s0_init: float, s0dot_init: float,
                 s0_stop: float | None = None, record_dt: float | None = None, snapshot_times=(),
                 force_window: float = 0.0, first_force_step: int = 1, first_shape_step: int = 0,
                 energy_dt: float = ENERGY_DT, check_every: int = CHECK_EVERY, stall_speed: float | None = None,
                 progress: bool = False, label: str = ""):
        if record_dt is not None:
            require(isinstance(record_dt, (int, float)) and math.isfinite(record_dt) and record_dt > 0,
                    "record_dt", record_dt, "> 0 s")
        require(force_window >= 0, "force_window", force_window, ">= 0 s")
        self.chain, self.dt, self.t_end = chain, float(dt), float(t_end)
        self.nsteps = int(math.ceil(self.t_end / self.dt - 1e-9))
        self.s0_init, self.s0dot_init, self.s0_stop = float(s0_init), float(s0dot_init), s0_stop
        self._sgn = 0.0 if s0_stop is None else math.copysign(1.0, s0_stop - s0_init)
        self.record_dt = record_dt
        self.record_steps = 1 if record_dt is None else max(1, int(round(record_dt / self.dt)))
        self.energy_steps = max(1, int(round(energy_dt / self.dt)))
        self.check_every = int(check_every)
        self.stall_speed = stall_speed
        self.plan = SnapshotPlan(snapshot_times, self.dt, self.nsteps, force_window, first_force_step,
                                 first_shape_step)
        self.force_steps = self.plan.force_steps
        self.energy = EnergyLedger()
        self.times, self.s0s, self.s0ds, self.heads, self.slips = [], [], [], [], []
        self.drift_max: dict[str, float] = {}
        self.progress, self.label = progress, label
        self.n, self.t = 0, 0.0
        self.status, self.message = "running", ""
        self._started = self.done = False
        self._bar = None
        self._wall0 = None
        self.wall_seconds = 0.0

    # ---- hooks (the engine's subclass) -------------------------------------------------------------
    def _observe(self) -> float:
        raise NotImplementedError

    def _s0_dot(self) -> float:
        raise NotImplementedError

    def _head(self):
        raise NotImplementedError

    def _slip(self) -> float:
        return math.nan

    def _energy(self):
        raise NotImplementedError

    def _forces(self) -> dict:
        return {}

    def _shape(self) -> dict:
        raise NotImplementedError

    def _check(self):
        return None, ()

    def _step_impl(self) -> None:
        raise NotImplementedError

    def _params(self) -> dict:
        return {}

    def _diagnostics(self) -> dict:
        return {}

    # ---- public --------------------------------------------------------------------------------------
    def step(self) -> bool:
        """Advance one step (the first call first does the bookkeeping at t_0). Returns False once
        the run has ended (horizon, stop event or stall); SimulationError on failure."""
        if self.done:
            raise RuntimeError(f"the run has ended ({self.message})")
        try:
            if not self._started:
                self._start()
            else:
                self._step_impl()
                self.n += 1
                self.t = self.n * self.dt
                self._bookkeep()
                bar = self._bar
                if bar is not None and self.n % PROGRESS_EVERY == 0:
                    bar.update(PROGRESS_EVERY)
        except SimulationError as exc:
            self._fail(exc)
            raise
        if self.done:
            self._close()
        return not self.done

    def run(self) -> Trajectory:
        """step() to the horizon (or the stop event, or a stall): the Trajectory."""
        step = self.step
        while step():
            pass
        return self.trajectory()

    def trajectory(self) -> Trajectory:
        """The record so far (status 'running' before the run has ended)."""
        diag = {"steps": int(self.n), "wall_seconds": float(self.wall_seconds)}
        diag.update(self.energy.diagnostics())
        diag.update({k: float(v) for k, v in self.drift_max.items()})
        diag.update(self._diagnostics())
        params = self._params()
        params["force_samples"] = self.plan.samples()
        return Trajectory(engine=self.engine, links=self.chain.N, layout=self.chain.layout, dt=self.dt,
                          params=params, time=np.asarray(self.times, dtype=float),
                          s0=np.asarray(self.s0s, dtype=float), s0_dot=np.asarray(self.s0ds, dtype=float),
                          snapshots=self.plan.snapshots(self.chain), diagnostics=diag,
                          head=np.asarray(self.heads, dtype=float).reshape(-1, 2),
                          slip=np.asarray(self.slips, dtype=float) if self.records_slip else None,
                          status=self.status, message=self.message)

    # ---- bookkeeping -------------------------------------------------------------------------------
    def _start(self):
        self._started = True
        self._wall0 = _time.perf_counter()
        if self.progress:
            from tqdm import tqdm
            # disable=None: no bar unless stderr is a terminal; delay: none for short runs
            self._bar = tqdm(total=self.nsteps, disable=None, delay=PROGRESS_DELAY, file=sys.stderr,
                             mininterval=0.5, desc=self.label or self.engine, unit="step", leave=False)
        self._bookkeep()

    def _bookkeep(self):
        """Everything at t_n: records, energy, forces, snapshots, checks, the end of the run."""
        n, t = self.n, self.t
        s0 = self._observe()
        hit = self._sgn != 0.0 and n > 0 and self._sgn * (s0 - self.s0_stop) >= 0
        last = hit or n >= self.nsteps
        sdot = None
        stalled = False
        if self.stall_speed is not None:
            sdot = self._s0_dot()
            stalled = n > 0 and not sdot > self.stall_speed and math.isfinite(sdot)
            last = last or stalled
        if n % self.energy_steps == 0 or last:
            self.energy.sample(t, *self._energy())
        if hit:
            self._record_stop(s0, self._s0_dot() if sdot is None else sdot)
        elif n % self.record_steps == 0 or last:
            self._record(t, s0, self._s0_dot() if sdot is None else sdot)
        if n in self.force_steps:
            self.plan.add_forces(n, self._forces())
        its = self.plan.shape_steps.get(n)
        if its is not None:
            shape = self._shape()
            for it in its:
                it["shape"] = (t, shape)
        if n % self.check_every == 0 or last:
            self._run_checks()
        if last:
            self.done = True
            if hit:
                self.status = "completed"
                self.message = f"s0 reached s0_stop = {self.s0_stop:g} m at t = {self.times[-1]:.9g} s"
            elif stalled:
                self.status = "stalled"
                self.message = (f"s0' = {sdot:.3g} m/s <= {self.stall_speed:g} m/s at t = {t:.6g} s "
                                f"(step {n})")
            else:
                self.status = "completed"
                self.message = f"reached t_end = {self.t_end:g} s"

    def _record(self, t, s0, sdot):
        self.times.append(t)
        self.s0s.append(s0)
        self.s0ds.append(sdot)
        self.heads.append(self._head())
        if self.records_slip:
            self.slips.append(self._slip())

    def _record_stop(self, s0, sdot):
        """The last record interpolated (linearly, from the previous record) to s0 = s0_stop."""
        stop = self.s0_stop
        w = (stop - self.s0s[-1]) / (s0 - self.s0s[-1])
        self._record(self.times[-1] + w * (self.t - self.times[-1]), stop, self.s0ds[-1] + w * (sdot - self.s0ds[-1]))

    def _run_checks(self):
        state, drifts = self._check()
        if state is not None and not np.all(np.isfinite(state)):
            raise SimulationError(f"{self.engine} chain N = {self.chain.N}: non-finite state (blow-up)",
                                  self.t, self.n)
        dm = self.drift_max
        for d in drifts:
            v = d.value
            if not v <= d.bound:
                what = "non-finite" if not math.isfinite(v) else f"{v:.3g}"
                raise SimulationError(f"{self.engine} chain N = {self.chain.N}: {d.message()} is {what}, "
                                      f"beyond the bound {d.bound:.3g}", self.t, self.n)
            if v > dm.get(d.name, -math.inf):
                dm[d.name] = v

    def _close(self):
        self.wall_seconds = _time.perf_counter() - self._wall0
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _fail(self, exc: SimulationError):
        if exc.t is None:
            exc.t = self.t
        if exc.step is None:
            exc.step = self.n
        self.done = True
        self.status, self.message = "failed", str(exc)
        if self._wall0 is not None:
            self._close()
        if exc.partial is None:
            exc.partial = self.trajectory()
