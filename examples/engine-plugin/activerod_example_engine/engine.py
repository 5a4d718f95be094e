"""The chain-scipy engine: the N-link chain of activerod.multibody.chain with its nodes held on a
channel's centreline, reduced to the tail coordinate s0 and integrated by scipy's solve_ivp, registered
through the entry point `activerod.engines` (contract 1); its Options and what the suite calls. SI units."""
from __future__ import annotations

import math
from dataclasses import dataclass

import scipy

from activerod.continuum.rod import require
from activerod.multibody.chain import build_chain
from activerod.multibody.engine import Engine, option

from .placement import inscribe
from .run import ChainScipyRun

METHODS = ("DOP853", "RK45", "Radau", "LSODA")
# every channel case of the suite runs at N = 16 (the plain comparison's quick tier), 32 (full) and 64
# in under 10 s each; below N = 16 most chains do not fit the cases' curvature (inscribe refuses them)
MAX_LINKS = 64


@dataclass(frozen=True)
class ChainScipyOptions:
    """Settings of the scipy chain engine.

    rtol, atol : solve_ivp tolerances (atol in m and m/s, on s0 and s0'); method : a solve_ivp method
    (DOP853 default); record_dt [s] : spacing of the records (the solver is adaptive);
    friction_speed [m/s] : v_f of the regularised friction tanh(u / v_f); node_mass_fraction : share of
    each link's mass moved to its end nodes (0: rigid links of mass rhoA l, inertia rhoA l^3/12 + rhoJ l;
    0.5: the pymunk groove model's split)."""

    rtol: float = option(1e-10, "solve_ivp's relative tolerance")
    atol: float = option(1e-12, "solve_ivp's absolute tolerance", unit="m, m/s", cli=False)
    method: str = option("DOP853", "the solve_ivp method", choices=METHODS)
    record_dt: float = 2e-2
    friction_speed: float = 1e-3
    node_mass_fraction: float = 0.0

    def __post_init__(self):
        for name in ("rtol", "atol", "record_dt", "friction_speed"):
            v = getattr(self, name)
            require(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0,
                    name, v, "a finite number > 0")
        require(self.rtol < 1e-3, "rtol", self.rtol, "< 1e-3 (a reference engine runs tight)")
        require(self.method in METHODS, "method", self.method, "one of " + ", ".join(METHODS))
        require(0.0 <= self.node_mass_fraction < 1.0, "node_mass_fraction", self.node_mass_fraction, "in [0, 1)")


class ChainScipyEngine(Engine):
    """The inscribed chain's one-degree-of-freedom equation of motion, by scipy (N <= MAX_LINKS)."""

    name = "chain-scipy"
    kinds = ("channel",)
    default_layout = "end-corrected"
    Options = ChainScipyOptions
    max_links = MAX_LINKS
    Run = ChainScipyRun         # what prepare() builds
    dt_limit_reason = "the ODE solver is adaptive; dt only sets the record spacing"

    def versions(self) -> dict:
        return {"scipy": scipy.__version__}

    def stable_dt(self, problem, settings, options) -> float:
        return math.inf

    def default_dt(self, problem, settings, options) -> float:
        return options.record_dt

    def check(self, problem, settings, options) -> None:
        super().check(problem, settings, options)
        require(problem.rod.rhoA > 0, "rod.rhoA", problem.rod.rhoA, "> 0 kg/m (the chain needs mass)")
        inscribe(build_chain(problem.rod, settings.N, settings.layout), problem.path, problem.s0_init)

    def prepare(self, problem, settings, options) -> ChainScipyRun:
        self.check(problem, settings, options)
        return self.Run(problem, build_chain(problem.rod, settings.N, settings.layout), settings, options)
