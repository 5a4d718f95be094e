"""A prepared run of the chain-scipy engine: the reduced equation of motion
    M(s0) s0'' + (1/2) M'(s0) s0'^2 = -dU/ds0 + Q_fric
integrated by scipy's solve_ivp with the work of the actuation and the friction dissipation as two
more states, the record (activerod.multibody.record.Trajectory) and the lateral loads at the
snapshots from every body's Newton-Euler equations. SI units."""
from __future__ import annotations

import math
import time as _time

import numpy as np
import scipy
from scipy.integrate import solve_ivp

from activerod.continuum.paths import PathDomainError
from activerod.multibody.record import SimulationError, Snapshot, Trajectory

from .placement import ChainOnPath, _dot

ENGINE = "chain-scipy"
ENERGY_POINTS = 50              # records besides the solver's steps at which the energy balance is checked


class ChainScipyRun:
    """A prepared run: the inscribed chain, its ODE and the record schedule; run() once."""

    engine = ENGINE             # the name its records and messages carry (a subclass may rename it)

    def __init__(self, problem, chain, settings, options):
        self.problem, self.chain, self.options = problem, chain, options
        self.t_end = float(settings.t_end if settings.t_end is not None else problem.t_end)
        self.record_dt = float(settings.dt if settings.dt is not None else options.record_dt)
        self.snapshot_times = [t for t in settings.snapshot_times if 0.0 <= t <= self.t_end + 1e-12]
        self.model = ChainOnPath(chain, problem.path, options.node_mass_fraction)
        self.model.nodes(problem.s0_init)        # the first guess of every later placement
        self.evaluations = 0
        self.force_residual = 0.0
        self._done = False

    def rest(self, t):
        """Rest angles alpha(s_j, t) l_j and their rates alpha_t(s_j, t) l_j."""
        act, ch = self.problem.actuation, self.chain
        return ch.rest_angles(act, t), act.alpha_t(ch.joint_s, t) * ch.joint_turn_length

    def _dynamics(self, t, s0, v):
        """Geometry, s0'' of (s0channel) for the chain, the friction force on each link along its axis
        [N], the joints' elastic moments c_j (phi_j - rest_j) [N m], dU/drest and the rest rates."""
        try:
            G = self.model.geometry(s0)
        except PathDomainError as exc:
            raise SimulationError(f"{self.engine}: a node left the path ({exc})", t) from None
        except SimulationError as exc:         # the placement's own failure: say when
            raise SimulationError(str(exc), t) from None
        M, dM = self.model.mass(G)
        rest, rest_t = self.rest(t)
        _, dU, g = self.model.bending(G, rest)
        gamma, vf = self.problem.rod.gamma, self.options.friction_speed
        a = self.model.axial(G)
        Fl = -gamma * self.chain.link_lengths * np.tanh(a * v / vf) if gamma > 0 else np.zeros(self.chain.N)
        Q = float(np.dot(Fl, a))                         # generalised friction force on s0
        acc = (-dU + Q - 0.5 * dM * v * v) / M
        return G, acc, Fl, -g, g, rest_t, Q

    def rhs(self, t, y):
        """y = (s0, s0', W_act, D): (s0channel) for the chain, and the energy terms' rates."""
        self.evaluations += 1
        v = float(y[1])
        _, acc, _, _, g, rest_t, Q = self._dynamics(t, float(y[0]), v)
        return np.array([v, acc, float(np.dot(g, rest_t)), -Q * v])

    def loads(self, t, s0, v):
        """The channel's force on every node, G_j n_j (N+1, 2) [N], each link's tension [N] and the
        relative residual of the bodies' Newton-Euler equations, from the accelerations the reduced
        equation gives (unknowns: the pivot forces at both ends of every link and the N+1 groove
        forces along the path's normals; 5N+2 equations, 5N+1 unknowns, consistent when the reduced
        dynamics is right)."""
        G, acc, Fl, moment, _, _, _ = self._dynamics(t, s0, v)
        N, m = self.chain.N, self.model
        e = G["d"] / G["chord"][:, None]
        rhs_c = m.mL[:, None] * (G["c2"] * v * v + G["c1"] * acc) - Fl[:, None] * e
        tau = np.zeros(N)                                # spring moments on the links
        tau[1:] -= moment
        tau[:-1] += moment
        rhs_th = m.IL * (G["th2"] * v * v + G["th1"] * acc) - tau
        rhs_n = m.mN[:, None] * (G["P2"] * v * v + G["P1"] * acc)
        A = np.zeros((5 * N + 2, 5 * N + 1))
        b = np.zeros(5 * N + 2)
        half = 0.5 * G["d"]
        for i in range(N):                               # columns 4i..4i+3: R-_i (x, y), R+_i (x, y)
            A[3 * i, [4 * i, 4 * i + 2]] = 1.0
            A[3 * i + 1, [4 * i + 1, 4 * i + 3]] = 1.0
            # moments about the centre: r- = -d/2 at the tail node, r+ = +d/2 at the head node
            A[3 * i + 2, 4 * i:4 * i + 4] = [half[i, 1], -half[i, 0], -half[i, 1], half[i, 0]]
            b[3 * i:3 * i + 2], b[3 * i + 2] = rhs_c[i], rhs_th[i]
        _, T, Nrm = self.model._frame(G["xi"])
        for j in range(N + 1):                           # node j: -R+_{j-1} - R-_j + G_j n_j = mN a_j
            r = 3 * N + 2 * j
            if j > 0:
                A[r, 4 * (j - 1) + 2], A[r + 1, 4 * (j - 1) + 3] = -1.0, -1.0
            if j < N:
                A[r, 4 * j], A[r + 1, 4 * j + 1] = -1.0, -1.0
            A[r:r + 2, 4 * N + j] = Nrm[j]
            b[r:r + 2] = rhs_n[j]
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
        scale = max(float(np.max(np.abs(A * x))), float(np.max(np.abs(b))), 1e-300)
        residual = float(np.max(np.abs(A @ x - b))) / scale
        Rm, Rp = x[:4 * N].reshape(N, 4)[:, :2], x[:4 * N].reshape(N, 4)[:, 2:]
        tension = 0.5 * (_dot(Rp, e) - _dot(Rm, e))
        return x[4 * N:, None] * Nrm, tension, residual

    def run(self) -> Trajectory:
        if self._done:
            raise RuntimeError("a ChainScipyRun runs once; prepare() another")
        self._done = True
        pb, opt = self.problem, self.options
        events = None
        if pb.s0_stop is not None:
            sgn = math.copysign(1.0, pb.s0_stop - pb.s0_init)

            def reach(t, y):
                return y[0] - pb.s0_stop
            reach.terminal, reach.direction = True, sgn
            events = [reach]
        wall0 = _time.perf_counter()
        sol = solve_ivp(self.rhs, (0.0, self.t_end), [pb.s0_init, pb.s0dot_init, 0.0, 0.0],
                        method=opt.method, rtol=opt.rtol, atol=opt.atol, events=events, dense_output=True)
        if sol.status < 0:
            traj = self._trajectory(sol, wall0, "failed", f"{self.engine}: solve_ivp failed: {sol.message}")
            raise SimulationError(traj.message, float(sol.t[-1]), len(sol.t) - 1, partial=traj)
        if sol.status == 1:
            msg = f"s0 reached s0_stop = {pb.s0_stop:g} m at t = {sol.t[-1]:.9g} s"
        else:
            msg = f"reached t_end = {self.t_end:g} s"
        return self._trajectory(sol, wall0, "completed", msg)

    def _trajectory(self, sol, wall0, status, message) -> Trajectory:
        t_last = float(sol.t[-1])
        n = int(math.floor(t_last / self.record_dt + 1e-9))
        times = self.record_dt * np.arange(n + 1)
        if times[-1] < t_last:
            times = np.append(times, t_last)      # the stop event (or the horizon) is the last record
        Y = sol.sol(times)
        Y[:, -1] = sol.y[:, -1]
        if sol.status == 1:
            Y[0, -1] = self.problem.s0_stop       # the event's root, to the solver's tolerance
        heads = [self.model.nodes(float(s0))[1][-1] for s0 in Y[0]]
        pick = np.unique(np.linspace(0, len(times) - 1, min(len(times), ENERGY_POINTS)).round().astype(int))
        balance, scale, gap = self._energy_balance(np.concatenate([sol.t, times[pick]]),
                                                   np.concatenate([sol.y, Y[:, pick]], axis=1))
        snaps = [self._snapshot(float(ts), sol) for ts in self.snapshot_times if ts <= t_last + 1e-12]
        diag = {"steps": int(len(sol.t) - 1), "evaluations": int(self.evaluations),
                "energy_balance": balance, "energy_scale": scale, "force_fit_residual": self.force_residual,
                "work_actuation": float(Y[2, -1]),
                "friction_dissipation": float(Y[3, -1]), "max_joint_gap": gap,
                "wall_seconds": _time.perf_counter() - wall0,
                "solver": self.options.method, "solver_message": str(sol.message)}
        params = {"engine": self.engine, "rtol": self.options.rtol, "atol": self.options.atol,
                  "method": self.options.method, "friction_speed": self.options.friction_speed,
                  "node_mass_fraction": self.options.node_mass_fraction, "scipy": scipy.__version__,
                  "chain": self.chain.describe(), "s0_init": self.problem.s0_init,
                  "s0dot_init": self.problem.s0dot_init, "s0_stop": self.problem.s0_stop}
        return Trajectory(engine=self.engine, links=self.chain.N, layout=self.chain.layout, dt=self.record_dt,
                          params=params, time=times, s0=Y[0].copy(), s0_dot=Y[1].copy(), snapshots=snaps,
                          diagnostics=diag, head=np.asarray(heads).reshape(-1, 2), status=status,
                          message=message)

    def _energy_balance(self, times, Y) -> tuple:
        """max |E - E0| / max(T, U, |W_act|, D) over the given states (the solver's steps and some
        records, interpolated), E = T + U - W_act + D; the energy scale; the largest chord error
        |d_i| - l_i [m]. E0 is the first state's (t = 0)."""
        err, scale, gap = [], 0.0, 0.0
        for t, (s0, v, W, D) in zip(times, Y.T):
            G = self.model.geometry(float(s0))
            M, _ = self.model.mass(G)
            U, _, _ = self.model.bending(G, self.rest(t)[0])
            T = 0.5 * M * v * v
            err.append(T + U - W + D)
            scale = max(scale, T, U, abs(W), D)
            gap = max(gap, float(np.max(np.abs(G["chord"] - self.chain.link_lengths))))
        err = np.abs(np.asarray(err) - err[0])
        return float(err.max() / (scale if scale > 0 else 1.0)), float(scale), gap

    def _snapshot(self, t, sol) -> Snapshot:
        """Node positions at t and the lateral loads (record.py's sign: the environment exerts -f b),
        each node's load shared half and half by its two links (all of it for an end node), as the
        pymunk groove chain shares them."""
        s0, v = (float(q) for q in sol.sol(t)[:2])
        G = self.model.geometry(s0)
        Gn, tension, residual = self.loads(t, s0, v)
        self.force_residual = max(self.force_residual, residual)
        th = G["theta"]
        share = np.full((2, self.chain.N), 0.5)
        share[0, 0] = share[1, -1] = 1.0
        F = share[0][:, None] * Gn[:-1] + share[1][:, None] * Gn[1:]
        f_link = (F[:, 0] * np.sin(th) - F[:, 1] * np.cos(th)) / self.chain.link_lengths
        phi = np.concatenate([[th[0]], 0.5 * (th[:-1] + th[1:]), [th[-1]]])   # the nodes' bisectors
        F_node = -Gn[:, 0] * np.sin(phi) + Gn[:, 1] * np.cos(phi)
        return Snapshot(t=t, x=G["P"][:, 0].copy(), y=G["P"][:, 1].copy(),
                        s_link=self.chain.link_centre_s.copy(), f_link=f_link, tension=tension,
                        link_angle=th.copy(), F_node=F_node, s_node=self.chain.node_s.copy())

