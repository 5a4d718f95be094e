"""FreePathSolution: s0(t) at the step instants, their cubic Hermite interpolants between steps,
the path as it was at any t, and the fields N, H, f, M reconstructed on it.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..fields import Fields, reconstruct
from ..rod import require
from .created_path import CreatedPath
from .forces import FreePathModel
from .node_store import NodeStore


class FreePathSolution:
    """Solution of a free-path problem (same protocol as continuum.channel.ChannelSolution).

    status: 'completed' (reached t_end) or 'stalled' (s0' reached 0: the head-first assumption
    (headfirst) fails); message says more. The solution up to t_final is kept in both cases.
    """

    def __init__(self, problem, model: FreePathModel, store: NodeStore, t, s0, v, a, terms,
                 status: str, message: str, dt: float, v0: float):
        self.problem, self.model, self._store = problem, model, store
        self.rod, self.actuation = problem.rod, problem.actuation
        self.t, self.s0, self.s0_dot, self.s0_ddot = t, s0, v, a
        self._terms = terms
        self.status, self.message, self.dt, self.s0dot_initial = status, message, dt, v0
        self.tail = model.tail       # the variant solved: problem.tail or solve_free_path's tail=
        self.xi_j = problem.s0_init + problem.rod.L
        self.n_steps = len(t) - 1

    @property
    def t_final(self) -> float:
        return float(self.t[-1])

    @property
    def created_path(self) -> CreatedPath:
        """The whole path: initial path from s0_init, then every node the head created."""
        return CreatedPath(self.problem.initial_path, self.problem.s0_init, self.xi_j, self._store.b,
                           self._store.n)

    @property
    def driving_terms(self) -> dict:
        """Driving force split in time at the step instants: arrays t, tail, active, friction [N].

        m s0'' = tail + active + friction. tail_drag [N] is (EJ/2)(k(s0) - alpha(0))^2 when
        tail = 'free' or 'layer' (the term left out, taken by the tail layer's drag), zero for 'paper';
        tail is (layertail) for 'layer'.
        """
        return {"t": self.t.copy(), "tail": self._terms[0].copy(), "active": self._terms[1].copy(),
                "friction": self._terms[2].copy(), "tail_drag": self._terms[3].copy()}

    def _check_t(self, t):
        require(math.isfinite(t) and -1e-12 <= t <= self.t_final + 1e-9 * max(1.0, self.t_final), "t", t,
                f"within the solved interval [0, {self.t_final:.9g}] s")

    def _interp(self, t):
        """s0, s0' at t by cubic Hermite interpolation between steps, and the step index."""
        self._check_t(t)
        t = min(max(t, 0.0), self.t_final)
        i = int(min(max(np.searchsorted(self.t, t, side="right") - 1, 0), self.n_steps - 1 if self.n_steps else 0))
        if self.n_steps == 0:
            return float(self.s0[i]), float(self.s0_dot[i]), i, True
        # an instant within round-off of a step is the step: a head piece of length ~1e-16 m
        # would carry k_ss ~ (round-off of k)/length^2
        h = self.t[i + 1] - self.t[i]
        if t - self.t[i] <= 1e-9 * h:
            return float(self.s0[i]), float(self.s0_dot[i]), i, True
        if self.t[i + 1] - t <= 1e-9 * h:
            return float(self.s0[i + 1]), float(self.s0_dot[i + 1]), i + 1, True
        tau = (t - self.t[i]) / h
        s = CreatedPath._hermite(tau, h, self.s0[i], self.s0_dot[i], self.s0[i + 1], self.s0_dot[i + 1], 0)
        v = CreatedPath._hermite(tau, h, self.s0_dot[i], self.s0_ddot[i], self.s0_dot[i + 1],
                                 self.s0_ddot[i + 1], 0)
        return float(s), float(v), i, False

    def path_at(self, t: float) -> CreatedPath:
        """The path as it is at time t: nodes laid down until t, plus the head piece to s0(t) + L."""
        return self._path(t, *self._interp(t))

    def _path(self, t, s0, v, i, on_step) -> CreatedPath:
        """path_at(t) from _interp(t)'s (s0, s0', step index, on_step)."""
        path = CreatedPath(self.problem.initial_path, self.problem.s0_init, self.xi_j, self._store.b, i + 1)
        if on_step:
            return path
        # the end values the solver uses (FreePathModel.ends: a steering term's head values from its
        # condition, not from the sum of its large coefficients, whose round-off k_ss would amplify)
        _, aL, atL = self.model.ends(t)
        layer = self.model.layer
        if layer is not None:       # the head piece the solver's stages used in this step (layerhead)
            aL, atL = layer.head(t, v, aL, atL, layer.rates[min(i, len(layer.rates) - 1)])
        return path.with_head(s0 + self.rod.L, aL, atL / v)

    def state(self, t: float):
        """(s0, s0', s0'', friction_density) at time t; friction_density = gamma (sliding head first).

        Between steps s0, s0' are cubic Hermite interpolants and s0'' = F/m is evaluated there.
        """
        return self._state(t)[0]

    def _state(self, t):
        """(state(t), path_at(t)), the path built once."""
        s0, v, i, on_step = self._interp(t)
        path = self._path(t, s0, v, i, on_step)
        if on_step:
            a = float(self.s0_ddot[i])
        else:
            a = self.model.force(t, s0, path, v).total / self.rod.m
        return (s0, v, a, self.rod.gamma), path

    def sample(self, times):
        """Arrays s0, s0', s0'' at the given times."""
        out = np.array([self.state(float(t))[:3] for t in np.atleast_1d(times)])
        return out[:, 0], out[:, 1], out[:, 2]

    def s0_at(self, times):
        """Arrays s0, s0' at the given times: state()'s cubic Hermite interpolants evaluated for all
        times at once (no s0'', whose force integral between steps dominates sample()'s cost)."""
        t = np.atleast_1d(np.asarray(times, dtype=float))
        bad = ~(np.isfinite(t) & (t >= -1e-12) & (t <= self.t_final + 1e-9 * max(1.0, self.t_final)))
        if bad.any():
            self._check_t(float(t[bad][0]))
        t = np.clip(t, 0.0, self.t_final)
        if self.n_steps == 0:
            return np.full(t.shape, float(self.s0[0])), np.full(t.shape, float(self.s0_dot[0]))
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.n_steps - 1)
        t0, t1 = self.t[i], self.t[i + 1]
        h = t1 - t0
        a, b = self.s0[i], self.s0[i + 1]
        va, vb = self.s0_dot[i], self.s0_dot[i + 1]
        tau = (t - t0) / h
        s = CreatedPath._hermite(tau, h, a, va, b, vb, 0)
        v = CreatedPath._hermite(tau, h, va, self.s0_ddot[i], vb, self.s0_ddot[i + 1], 0)
        lo, hi = t - t0 <= 1e-9 * h, t1 - t <= 1e-9 * h        # an instant within round-off of a step
        s = np.where(lo, a, np.where(hi, b, s))
        v = np.where(lo, va, np.where(hi, vb, v))
        return s, v

    def fields(self, t: float, n_panels: int = 400) -> Fields:
        """N, H, f, M and the body's shape at t (continuum.fields.reconstruct on the created path).

        tail = 'free': the tail term is taken by a longitudinal drag D = (EJ/2)(k(s0) - alpha(0))^2
        at the tail (see docs/freepath.md), so N(0) = -EJ (k(s0) - alpha(0)) k(s0) + D: N and f are
        shifted by D and k D; extra['tail_drag'] holds D. tail = 'layer': D is the tail term less
        (layertail), the layers themselves are not resolved (docs/tail-layer.md).
        """
        (s0, v, a, phi), path = self._state(t)
        fl = reconstruct(path, self.rod, self.actuation, t, s0, v, a, phi, n_panels=n_panels)
        D = 0.0
        if self.tail in ("free", "layer"):
            D = 0.5 * self.rod.EJ * (fl.k[0] - fl.alpha[0]) ** 2
            if self.tail == "layer":
                D -= self.model.layer.tail_force(t, v, float(fl.k[0]), float(fl.alpha[0]))
            N = fl.N + D
            fl = replace(fl, N=N, f=fl.f + fl.k * D, residual_L=float(N[-1] + fl.M[-1] * fl.k[-1]))
        fl.extra.update({"tail": self.tail, "tail_drag": float(D)})
        return fl

    def head_xy(self, times) -> np.ndarray:
        """Head positions Gamma(s0(t) + L) at the given times, shape (len(times), 2) [m]."""
        out = []
        for t in np.atleast_1d(times):
            s0 = self._interp(float(t))[0]
            out.append(self.path_at(float(t)).point(np.array([s0 + self.rod.L]))[0])
        return np.array(out)

    def body_xy(self, t: float, n: int = 201) -> np.ndarray:
        """The body's centreline at t, shape (n, 2) [m] (s uniform on [0, L])."""
        s0 = self._interp(float(t))[0]
        return self.path_at(t).point(s0 + np.linspace(0.0, self.rod.L, n))
