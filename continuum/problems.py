"""Direct problems of the continuum model, as frozen descriptions any solver or engine can read.

A ChannelProblem is Section 3's: a rod in a frictionless channel along a prescribed path.
A FreePathProblem is Section 4's: a rod on a plane without lateral slip; its initial shape
is the curve initial_path on [s0_init, s0_init + L] and the head creates the rest.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from .rod import Rod, ParameterError, require


@dataclass(frozen=True)
class ChannelProblem:
    rod: Rod
    path: object              # continuum.paths.Path
    actuation: object         # continuum.actuation.Actuation
    s0_init: float            # m
    s0dot_init: float         # m/s
    t_end: float              # s
    s0_stop: float | None = None   # stop when s0 reaches this value, m
    kind: str = field(default="channel", init=False)

    def __post_init__(self):
        require(math.isfinite(self.t_end) and self.t_end > 0, "t_end", self.t_end, "a finite time > 0 s")
        require(math.isfinite(self.s0_init), "s0_init", self.s0_init, "finite")
        require(math.isfinite(self.s0dot_init), "s0dot_init", self.s0dot_init, "finite")


@dataclass(frozen=True)
class FreePathProblem:
    rod: Rod
    initial_path: object      # the curve the rod lies on at t = 0: K(s) = k(s0_init + s)
    actuation: object
    s0dot_init: float         # m/s, > 0 (head first, (headfirst))
    t_end: float              # s
    s0_init: float = 0.0      # m, coordinate of the tail on initial_path
    tail: str = "paper"       # 'paper': (s0snake) as derived; 'free': without the tail term
    perturb: float = 0.0      # stability studies: s0'(0) = s0dot_init (1 + perturb), which breaks
                              # the compatibility (extra) K_s(L) s0'(0) = alpha_t(L, 0) on purpose;
                              # the one value the solver reads (solve_free_path's perturb= replaces it)
    kind: str = field(default="free-path", init=False)

    def __post_init__(self):
        require(math.isfinite(self.t_end) and self.t_end > 0, "t_end", self.t_end, "a finite time > 0 s")
        require(math.isfinite(self.s0dot_init) and self.s0dot_init > 0, "s0dot_init", self.s0dot_init,
                "> 0 m/s (the free-path boundary conditions hold for head-first motion, (headfirst))")
        require(self.tail in ("paper", "free"), "tail", self.tail, "'paper' or 'free'")
        require(math.isfinite(self.perturb) and self.perturb > -1, "perturb", self.perturb,
                "a finite number > -1 (s0'(0) = s0dot_init (1 + perturb) stays > 0)")
        if self.rod.rhoA <= 0:
            raise ParameterError(
                "invalid parameter rhoA = 0: the quasi-static free-path problem (F = 0) is ill-posed for "
                "these actuations (double roots appear); give the rod a mass")

    @property
    def v0(self) -> float:
        """The initial speed actually imposed, s0dot_init (1 + perturb) [m/s]."""
        return self.s0dot_init * (1.0 + self.perturb)
