"""activerod: a validation suite for the continuum theory of snake-like locomotion.

Installed, the code is ``activerod.continuum`` (the rod model of Cicconofri & DeSimone 2015),
``activerod.multibody`` (N-link chains in pymunk and MuJoCo) and ``activerod.comparisons`` (cases,
metrics, studies, report). The functions below are the Python API; see the README's "From Python".
"""
from __future__ import annotations

import os as _os

# In a source checkout the three packages are folders beside this one (the design's layout);
# installed, they are subpackages of this folder. Either way they import as activerod.<name>.
_here = _os.path.dirname(_os.path.abspath(__file__))
if not _os.path.isdir(_os.path.join(_here, "continuum")):
    __path__.append(_os.path.dirname(_here))  # noqa: F821 (the package's own __path__)

from .comparisons.api import cases, converge, get_case, simulate, solve_continuum, validate  # noqa: E402

__all__ = ["cases", "get_case", "solve_continuum", "simulate", "converge", "validate"]
