"""A third chain engine for the tests: the example plugin's chain-scipy engine (examples/engine-plugin,
read from this repository, not installed) under the name chain-ode and limited to N <= 8 links. It
is the N-link chain of multibody.chain with its nodes held on a channel's centreline, reduced to the
tail coordinate s0 and integrated by scipy's solve_ivp: the Lagrangian, the chord placement and the
loads at the snapshots are in examples/engine-plugin/activerod_example_engine. SI units."""
from __future__ import annotations

import sys
from pathlib import Path

# the example plugin's package, from the repository (the tests do not need it installed)
_EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "engine-plugin"
if str(_EXAMPLE) not in sys.path:
    sys.path.insert(0, str(_EXAMPLE))

from activerod_example_engine.engine import METHODS, ChainScipyEngine, ChainScipyOptions  # noqa: E402,F401
from activerod_example_engine.placement import ChainOnPath, inscribe  # noqa: E402,F401
from activerod_example_engine.run import ChainScipyRun  # noqa: E402

N_MAX = 8                       # a test engine: a handful of links
ChainOdeOptions = ChainScipyOptions


class ChainOdeRun(ChainScipyRun):
    """A prepared chain-ode run (the example's, its records named chain-ode)."""

    engine = "chain-ode"


class ChainOdeEngine(ChainScipyEngine):
    """The inscribed chain's one-degree-of-freedom equation of motion, by scipy (N <= 8)."""

    name = "chain-ode"
    max_links = N_MAX
    Run = ChainOdeRun
