"""Fixed-step integrators of m s0'' = F for the free-path problem, one class per method, and their
registry METHODS (name -> class, each with its declared order).

A method sees the force model only through accel(i, half, s, v): s0'' at t = i h (+ h/2 if half)
with the tail at s and speed v, or None when the state is not head first (headfirst).
"""
from __future__ import annotations

from typing import Callable, Optional, Sequence

from .rod import ParameterError

#: accel(i, half, s, v) -> s0'' [m/s^2], or None (not head first)
Accel = Callable[[int, bool, float, float], Optional[float]]


class FixedStepMethod:
    """One step of a fixed-step method: step(accel, i, h, s, v, V, A) -> (s, v) at t = (i + 1) h,
    or None when a stage is not head first. V[j], A[j] are s0', s0'' at the step instants j <= i
    (A[i] is the force at the step's start, which the solver evaluates once per step)."""

    name = ""
    #: order of the global error in dt
    order = 0
    #: force evaluations per step, the one at the step instant included
    evaluations_per_step = 0

    def step(self, accel: Accel, i: int, h: float, s: float, v: float,
             V: Sequence[float], A: Sequence[float]):
        raise NotImplementedError


class RK4(FixedStepMethod):
    """Classical Runge-Kutta for y = (s0, s0'): the midpoint stages (t + h/2) and the last stage
    (t + h) are evaluated at predicted states, where the solver attaches a head piece."""

    name, order, evaluations_per_step = "rk4", 4, 4

    def step(self, accel, i, h, s, v, V, A):
        a1 = A[i]
        a2 = accel(i, True, s + 0.5 * h * v, v + 0.5 * h * a1)
        if a2 is None:
            return None
        a3 = accel(i, True, s + 0.5 * h * (v + 0.5 * h * a1), v + 0.5 * h * a2)
        if a3 is None:
            return None
        a4 = accel(i + 1, False, s + h * (v + 0.5 * h * a2), v + h * a3)
        if a4 is None:
            return None
        return s + h * (v + h * (a1 + a2 + a3) / 6.0), v + h * (a1 + 2 * a2 + 2 * a3 + a4) / 6.0


class AB4(FixedStepMethod):
    """Adams-Bashforth of order 4, started by three RK4 steps: the force is needed at the step
    instants only, where the head sits on the last node (no head piece). Stable here because dt is
    far below the time scales of s0 (|lambda| dt < 0.3 is needed)."""

    name, order, evaluations_per_step = "ab4", 4, 1
    _start = RK4()

    def step(self, accel, i, h, s, v, V, A):
        if i < 3:
            return self._start.step(accel, i, h, s, v, V, A)
        c24 = h / 24.0
        return (s + c24 * (55 * V[i] - 59 * V[i - 1] + 37 * V[i - 2] - 9 * V[i - 3]),
                v + c24 * (55 * A[i] - 59 * A[i - 1] + 37 * A[i - 2] - 9 * A[i - 3]))


METHODS: dict[str, type[FixedStepMethod]] = {"rk4": RK4, "ab4": AB4}


def get_method(name) -> FixedStepMethod:
    """The registered method called name; ParameterError (one line) for an unknown name."""
    cls = METHODS.get(name) if isinstance(name, str) else None
    if cls is None:
        known = ", ".join(repr(k) for k in METHODS)
        raise ParameterError(f"invalid parameter method = {name!r}: must be one of {known}")
    return cls()
