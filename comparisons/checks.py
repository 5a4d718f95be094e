"""Checks of a continuum solution against the paper's analytic results (corrected closed forms).

continuum_residuals returns a flat dict of dimensionless residuals (and the s = L boundary residual
in newtons) for the case's requirement line.
"""
from __future__ import annotations

import math

import numpy as np


def _analytic_s0(case, p, t):
    """The s0(t) the inverse problem prescribed, where the case has one."""
    if case.name.startswith("sinusoid") or case.name.startswith("serpentine"):
        return p["V"] * t
    if case.name.startswith("spiral-alpha"):
        return p["s_in"] - p["V"] * t
    return None


def _rod(p):
    from ..continuum.rod import Rod
    return Rod(L=p["L"], EJ=p["EJ"], rhoA=p["rhoA"], gamma=p["gamma"], rhoJ=p["rhoJ"])


def continuum_residuals(case, p, sol, fields) -> dict:
    out = {}
    T = sol.t_final
    tt = np.linspace(0.0, T, 801)
    s0, v, _ = sol.sample(tt)
    a = _analytic_s0(case, p, tt)
    if a is not None:
        out["s0_vs_analytic_over_L"] = float(np.max(np.abs(s0 - a)) / p["L"])
    if case.name == "spiral-passive":
        from ..continuum import closed_forms as cf
        V = float(cf.spiral_V(p["xi1"], p["xi2"], _rod(p), p["K"]))
        out["exit_speed_vs_V"] = float(abs(sol.state(T)[1] - V) / V)
        out["V_closed_form"] = float(V)
    out["residual_L_max_N"] = float(max(abs(f.residual_L) for f in fields)) if fields else float("nan")
    if fields:   # relative to the force scale of the solution: tension, friction, bending
        scale = max(max(float(np.max(np.abs(f.N))) for f in fields), p["gamma"] * p["L"],
                    max(float(np.max(np.abs(f.M * f.k))) for f in fields), 1e-300)
        out["residual_L_rel"] = out["residual_L_max_N"] / scale
    from ..continuum.closed_forms import fields_for_case
    ref = fields_for_case(case.name, p)
    if ref is not None:
        for name in ("N", "H", "f"):
            worst = 0.0
            for fl in fields:
                exact = ref(name, fl.s, fl.t)
                if exact is None:
                    continue
                mask = np.ones_like(fl.s, dtype=bool)
                if case.kind == "free-path":   # the channel's closed forms hold for s < L - delta
                    mask = fl.s < p["L"] * (1 - p["delta_frac"])
                scale = max(float(np.max(np.abs(exact))), 1e-300)
                worst = max(worst, float(np.max(np.abs(np.asarray(getattr(fl, name))[mask] - exact[mask])) / scale))
            out[f"{name}_vs_closed_form"] = worst
    if case.kind == "free-path":
        out["status"] = sol.status
        if case.name.startswith("serpentine") and sol.status == "completed":
            cp = sol.created_path
            xi = np.linspace(max(cp.xi_min, p["L"]), cp.xi_max, 2000)
            exact = p["zeta"] * np.sin(xi / p["lam"])
            out["created_path_vs_sinusoid"] = float(np.max(np.abs(cp.k(xi) - exact)) / p["zeta"])
    return {k: (v if not (isinstance(v, float) and math.isnan(v)) else None) for k, v in out.items()}
