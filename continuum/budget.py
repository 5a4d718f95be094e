"""The lateral-force budget of a free-path solution: the lateral grip its gait needs.

The maxima over the run of the distributed lateral reaction |f(s, t)| [N/m] (eqs2) and of the end
loads (the point forces -H(0) at the tail and +H(L) at the head [N], the tail couple M(0) [N m]),
with the Coulomb coefficients they call for: mu_lat_required = max |f| / (rhoA g).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .rod import G_ACCEL, require

#: default number of instants of the time grid, uniform on [0, t_final]
SAMPLES = 201


@dataclass(frozen=True)
class LateralBudget:
    """Maxima of the lateral loads of one free-path solution over a time grid (SI units).

    f is sampled on the uniform body grid of FreePathSolution.fields (n_panels + 1 points) at every
    instant of times; the end loads are Fields.end_loads() at the same instants. status is the
    solution's: for a 'stalled' run the created path's k_s = alpha_t(L)/s0' grows without bound as
    s0' -> 0, and so does f near the head in the last instants.
    """

    tail: str                 # the problem's tail variant, 'paper' or 'free'
    status: str               # the solution's status, 'completed' or 'stalled'
    times: np.ndarray         # the instants sampled, s
    n_panels: int             # body grid of each sample
    max_f: float              # max |f(s, t)|, N/m
    t_max_f: float            # where it occurs: t [s] and s [m]
    s_max_f: float
    max_tail_force: float     # max |H(0, t)|, N (the point force -H(0) on the tail)
    max_head_force: float     # max |H(L, t)|, N (the point force +H(L) on the head)
    max_tail_couple: float    # max |M(0, t)|, N m (M(0) = EJ (k(s0) - alpha(0, t)))
    weight_per_length: float  # rhoA g, N/m
    weight: float             # m g, N

    @property
    def mu_lat_required(self) -> float:
        """max |f| / (rhoA g): the lateral Coulomb coefficient the distributed reaction needs."""
        return self.max_f / self.weight_per_length

    @property
    def tail_force_per_weight(self) -> float:
        """max |H(0)| / (m g)."""
        return self.max_tail_force / self.weight

    @property
    def head_force_per_weight(self) -> float:
        """max |H(L)| / (m g)."""
        return self.max_head_force / self.weight

    def to_dict(self) -> dict:
        return {"tail": self.tail, "status": self.status, "t0": float(self.times[0]), "t1": float(self.times[-1]),
                "n_times": int(len(self.times)), "n_panels": self.n_panels,
                "max_f": self.max_f, "t_max_f": self.t_max_f, "s_max_f": self.s_max_f,
                "max_tail_force": self.max_tail_force, "max_head_force": self.max_head_force,
                "max_tail_couple": self.max_tail_couple, "weight_per_length": self.weight_per_length,
                "weight": self.weight, "mu_lat_required": self.mu_lat_required,
                "tail_force_per_weight": self.tail_force_per_weight,
                "head_force_per_weight": self.head_force_per_weight}


def lateral_budget(sol, times=None, samples: int = SAMPLES, n_panels: int = 400) -> LateralBudget:
    """The lateral-force budget of a solved free-path problem (FreePathSolution), for its own tail
    variant (problem.tail: 'paper' or 'free'; for 'free' f includes the tail layer's k D).

    Parameters
    ----------
    sol : FreePathSolution
    times : array of instants in [0, sol.t_final], s; default `samples` instants uniform on
        [0, sol.t_final] (201: every t_final/200, 21.7 ms over the paper's serpentine period).
    n_panels : body grid of each instant (FreePathSolution.fields).
    """
    require(isinstance(samples, int) and samples >= 2, "samples", samples, "an integer >= 2")
    ts = np.linspace(0.0, sol.t_final, samples) if times is None else np.atleast_1d(np.asarray(times, float))
    require(ts.size >= 1, "times", times, "at least one instant")
    max_f, t_f, s_f = -1.0, 0.0, 0.0
    tail = head = couple = 0.0
    for t in ts:
        fl = sol.fields(float(t), n_panels=n_panels)
        a = np.abs(fl.f)
        j = int(a.argmax())
        if a[j] > max_f:
            max_f, t_f, s_f = float(a[j]), float(t), float(fl.s[j])
        tail = max(tail, abs(float(fl.H[0])))
        head = max(head, abs(float(fl.H[-1])))
        couple = max(couple, abs(float(fl.M[0])))
    rod = sol.rod
    return LateralBudget(tail=getattr(sol.problem, "tail", "paper"), status=sol.status, times=ts, n_panels=n_panels, max_f=max_f,
                         t_max_f=t_f, s_max_f=s_f, max_tail_force=tail, max_head_force=head,
                         max_tail_couple=couple, weight_per_length=rod.rhoA * G_ACCEL, weight=rod.m * G_ACCEL)
