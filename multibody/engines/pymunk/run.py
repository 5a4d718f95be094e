"""One prepared pymunk channel run (ChannelRun, a multibody.driver.ChainDriver): the per-step hooks
that read the bodies, project the nodes on the path, drive the joints and report energies, forces
and drifts; compiled (kernel 'numba', module kernel) or in numpy (kernel 'numpy', the reference)."""
from __future__ import annotations

from time import perf_counter as _perf_counter

import numpy as np

from ....continuum.actuation import Zero
from ...driver import ChainDriver, Drift
from ...record import SimulationError, Trajectory
from .kernel import OK, OUT_OF_TABLE, energy as _kernel_energy, observe as _kernel_observe
from .impulses import ImpulseRecovery, link_loads, node_lateral, wall_loads
from .layout import W_GET, zrows
from .rest import RestTable

CHECK_EVERY = 25                # steps between constraint-drift and NaN checks
ENERGY_EVERY = 1e-3             # s, spacing of the energy-balance samples
_K_S, _K_XI, _K_TAN, _K_XI_NEXT, _K_TAN_NEXT = 0, 5, 6, 18, 19   # kernel.observe's per-step arguments


class ChannelRun(ChainDriver):
    """A prepared channel simulation (engine.prepare()): .space, .chain, .dt, .settings; run() once
    (it continues from where step() left off), or step() by step (multibody.driver.ChainDriver). The
    hooks below are the pymunk physics of one step; records, snapshots, energy balance and checks
    are the driver's.

    The hooks read the bodies (pymunk.batch's public get/set_space_bodies, column order asserted at
    import, module layout), project the nodes and drive the next step. Planar vectors are complex
    numbers x + iy (views on the batch rows), the rest angles come from a RestTable, and the hooks
    compute into work arrays allocated once (_buffers). With numba installed (kernel 'numba', the
    default then) the projection, carriers, friction and energy sample run as compiled functions
    (module kernel), one call each per step, the same arithmetic as the numpy hooks (kernel 'numpy',
    kept as the reference; the two agree to round-off).

    Longitudinal Coulomb friction gamma per unit length, per link, against the link's sliding
    velocity u = v_c . e (v_c the velocity of the link's centre, e its axis), regularised:
    F = -gamma l tanh(u / v_f) e at the link's centre; v_f = friction_speed (default
    max(1e-3 m/s, 2 gamma dt / rhoA)). The channel cases slide at 0.05-0.5 m/s: u/v_f >= 20 at the
    default dt for N >= 32, where tanh equals Sgn to 1e-17, and ~6 for the sinusoids at N = 16 (v_f
    = 16.8 mm/s; tanh within 1.2e-5 of Sgn); there is no stick phase (a rod that stops creeps at
    speeds ~ v_f |F|/(gamma L)). The force is explicit (timestep.regularisation_speed).

    Outputs: s0, the projection of the tail node on the path, tracked by Newton from the previous
    step (continuous); s0_dot by the central difference of the projections (second order). Lateral
    force per link f_link (record.py sign: the environment exerts -f b): 'groove' recovers the
    groove impulses g_j with their signs (pymunk gives magnitudes only), and the pivot impulses,
    from every body's momentum balance over one step (impulses.ImpulseRecovery); 'walls' sums the
    beads' contact impulses (pymunk.batch arbiters). A node's load is shared half and half by its two
    links (all of it for an end node), then divided by the link's length. Snapshot forces are
    averaged over force_window seconds centred on the snapshot (default one step for 'groove',
    10 ms for 'walls', whose contacts chatter). Tension per link from the pivot impulses ('groove').
    Diagnostics: pymunk and Chipmunk versions and every solver setting (params), the chain's own
    energy balance E = T + U - W_act + D (kinetic, spring, work of the actuation, friction
    dissipation; sampled every ENERGY_EVERY, W_act and D by the trapezoidal rule between samples)
    with its largest drift relative to max(T, U, |W_act|, D), 'energy_balance'; the largest joint
    gap and off-centre distance, steps, wall time and the time spent in space.step."""

    engine = "pymunk"

    def __init__(self, problem, chain, model, table, dt, t_end, snapshot_times, record_dt, progress, settings):
        super().__init__(chain, dt, t_end, s0_init=problem.s0_init, s0dot_init=problem.s0dot_init,
                         s0_stop=problem.s0_stop, record_dt=record_dt, snapshot_times=snapshot_times,
                         force_window=settings["force_window"], energy_dt=ENERGY_EVERY, check_every=CHECK_EVERY,
                         progress=progress, label=f"pymunk {model.channel} N={chain.N}")
        self.problem, self.model, self.table, self.settings = problem, model, table, settings
        self._ran = False
        self._constants()
        self._initial_state()

    @property
    def space(self):
        return self.model.space

    def run(self) -> Trajectory:
        if self._ran or self.done:
            raise RuntimeError("a ChannelRun runs once; prepare() another")
        self._ran = True
        return super().run()

    # ---- set-up ----------------------------------------------------------------------------------
    def _constants(self):
        m, chain, rod = self.model, self.chain, self.problem.rod
        self.groove = m.channel == "groove"
        self.l, self.c = chain.link_lengths, chain.joint_stiffness
        self.neg_c = -self.c
        self.gamma, self.v_f = rod.gamma, self.settings["friction_speed"]
        self.gl = self.gamma * self.l
        self.passive = isinstance(self.problem.actuation, Zero)
        self.recovery = ImpulseRecovery(m) if self.groove and self.plan.items else None
        self.need_write = self.groove or self.gamma > 0 or not self.passive and not m.drive_rest
        self.step_seconds = 0.0
        self.fit_res = 0.0
        self.neg_gl = -self.gl
        self.rest_table = RestTable(chain, self.problem.actuation, self.dt, m.drive_rest)
        self.E_xy = np.zeros((chain.N, 2))               # link axes (cos, sin) at t_n ...
        self.E = self.E_xy.view(np.complex128)[:, 0]     # ... as cos + i sin
        # kinetic energy weights of the batch rows [a, x, y, vx, vy, omega]: T = (1/2) sum w v^2
        w = np.zeros((m.n_bodies, W_GET))
        w[m.rl, 3] = w[m.rl, 4] = m.mL
        w[m.rl, 5] = m.IL
        w[m.rn, 3] = w[m.rn, 4] = m.mN
        self.w_kin = w
        # complex views: body row r has x + iy at 3 r and (vx + i vy or fx + i fy) at 3 r + 1
        self.z_node, self.z_node_v = zrows(m.rn, 0), zrows(m.rn, 1)
        self.z_link, self.z_link_v = zrows(m.rl, 0), zrows(m.rl, 1)
        self.z_carrier = zrows(m.rc, 0)
        self.set_z = m.set_arr.reshape(-1)[1:-1].view(np.complex128) if self.groove else None
        # the rows whose pose the groove write must keep (all but the carriers, when those come last)
        rc = m.rc
        self.pose_rows = (slice(0, rc.start) if isinstance(rc, slice) and rc.stop == m.n_bodies
                          else slice(0, m.n_bodies))
        self._buffers()
        self.compiled = self.settings["kernel"] == "numba"
        if self.compiled:                # row indices and float views for module kernel
            idx = np.arange(m.n_bodies)
            self._k_rows = tuple(np.ascontiguousarray(idx[r]) for r in (m.rl, m.rn, m.rc))
            self._k_pose_n = self.pose_rows.stop
            self._k_gl = np.ascontiguousarray(self.gl, dtype=float)
            self._k_friction = bool(self.gamma > 0)
            pair = lambda z: z.view(np.float64).reshape(-1, 2)
            self._k_tans = tuple(pair(t) for t in self._tans)
            self._k_dq, self._k_Pc = pair(self._dq), pair(self._Pc)
            self._k_th = np.zeros(chain.N)
            self._k_g, self._k_rest = np.zeros(chain.N - 1), np.full(chain.N - 1, np.nan)   # last energy sample's
            self._k_u = np.zeros(chain.N)
            self._kernel_args()
        # the head node's entry in the complex view Z (_head reads it alone, every record step)
        self.z_head = int(np.arange(3 * m.n_bodies - 1)[self.z_node][-1])

    def _kernel_args(self):
        """kernel.observe's arguments as one list, built once: the step refreshes only its state,
        projections and tangents (slots _K_*), a rebuilt or replaced table its table slots
        (_kernel_table)."""
        rl, rn, rc = self._k_rows
        self._k_args = [None, rl, rn, rc, self.dt, None, None, None, None, None, None, None, self.groove,
                        self._k_friction, self._k_gl, self.v_f, self._k_pose_n, self._guess, None, None,
                        self._k_dq, self._th_next, self._k_th, self._k_u, self._Fl, self._k_Pc, self.model.set_arr]
        self._kernel_table()
        # the compiled hooks write into the same buffers every step
        self.dq, self.Pc, self.th_next = self._dq, self._Pc, self._th_next
        self.th, self.u, self.Fl = self._k_th, self._k_u, self._Fl

    def _kernel_table(self):
        t = self._k_table = self.table
        self._k_args[7:12] = t.coef, t.x0, t.inv_h, t.safe_lo, t.safe_hi

    def _buffers(self):
        """Work arrays of the per-step hooks, reused every step (no allocation per step); xi and the
        guess tangents alternate between two (the previous step's stay valid)."""
        N = self.chain.N
        c = lambda n: np.zeros(n, dtype=np.complex128)
        self._q, self._w, self._dq, self._tmp, self._Pc = c(N + 1), c(N + 1), c(N + 1), c(N + 1), c(N + 1)
        self._tans = (c(N + 1), c(N + 1))
        self._xis = (np.zeros(N + 1), np.zeros(N + 1))
        self._guess, self._th_next = np.zeros(N + 1), np.zeros(N + 1)
        self._Ec, self._vl, self._F = c(N), c(N), c(N)
        self._r, self._Fl = np.zeros(N), np.zeros(N)
        self._vm = np.zeros((self.model.n_bodies, W_GET))
        self._dph, self._dph2 = np.zeros(N - 1), np.zeros(N - 1)
        self._turn = 0

    def _initial_state(self):
        xi = np.array(self.model.placement["xi"], dtype=float)
        th_c = self.problem.path.theta(xi)
        self.xi = xi                                     # projections of the current node positions
        cs, sn = np.cos(th_c), np.sin(th_c)
        self.tan_c = self._tans[0]                       # conjugate tangents near there (the next guess)
        self.tan_c[:] = cs - 1j * sn
        self.normals = np.stack([-sn, cs], axis=1)       # grooves' normals in the last step
        self.rest = self.chain.rest_angles(self.problem.actuation, 0.0)   # rest angles in force at t_n
        self.F_links = np.zeros((self.chain.N, 2))       # friction on the links in the last step
        self.S_prev = None
        self.s0_prev = self.problem.s0_init

    # ---- the driver's hooks ----------------------------------------------------------------------
    def _observe(self) -> float:
        """The state at t_n, and the projections of the predicted node positions x_n + dt v_n:
        one compiled call (module kernel.observe, kernel 'numba') or the numpy hooks
        below (kernel 'numpy', the reference)."""
        if not self.compiled:
            return self._observe_numpy()
        m, args = self.model, self._k_args
        if self.table is not self._k_table:          # a table set after prepare()
            self._kernel_table()
        self.S = args[_K_S] = m.read()
        self.Z = m.Z
        old, turn = self._turn, self._turn ^ 1
        self._turn = turn
        self.xi_next = args[_K_XI_NEXT] = self._xis[turn]
        args[_K_XI], args[_K_TAN], args[_K_TAN_NEXT] = self.xi, self._k_tans[old], self._k_tans[turn]
        for _ in range(3):                          # a rebuilt table holds the guesses: one retry suffices
            st = _kernel_observe(*args)
            if st == OK:
                break
            if st == OUT_OF_TABLE:          # an end node near the table's end: widen it, again
                g0, g1 = float(self._guess[0]), float(self._guess[-1])     # the kernel's own guesses
                self.table.ensure(min(g0, g1), max(g0, g1), self.t, self.n)
                self._kernel_table()
                continue
            raise SimulationError(f"pymunk chain N = {self.chain.N}: non-finite node positions (blow-up)",
                                  self.t, self.n)
        else:
            raise SimulationError(f"pymunk chain N = {self.chain.N}: the path table does not cover the nodes' "
                                  f"guesses [{self._guess[0]:.6g}, {self._guess[-1]:.6g}] m after rebuilding",
                                  self.t, self.n)
        self.tan_c_next = self._tans[turn]
        return float(self.xi[0])

    def _observe_numpy(self) -> float:
        """_observe in numpy: planar vectors as complex numbers x + iy (views on the batch rows),
        into reused arrays."""
        m, dt, table = self.model, self.dt, self.table
        S = self.S = m.read()
        Z = self.Z = m.Z                           # x + iy at 3 r, vx + i vy at 3 r + 1
        P = Z[self.z_node]
        V = Z[self.z_node_v]
        q = np.multiply(V, dt, out=self._q)
        q += P                                     # x + dt v
        guess = np.multiply(np.multiply(V, self.tan_c, out=self._w).real, dt, out=self._guess)
        guess += self.xi                           # xi + dt (v . tangent)
        g0, g1 = guess[0], guess[-1]
        if not (table.safe_lo <= g0 <= table.safe_hi and table.safe_lo <= g1 <= table.safe_hi):
            table.ensure(min(g0, g1), max(g0, g1), self.t, self.n)
        try:
            val = table.eval(guess)
        except IndexError:                         # a NaN inside the chain
            raise SimulationError(f"pymunk chain N = {self.chain.N}: non-finite node positions (blow-up)",
                                  self.t, self.n) from None
        vz = val.view(np.complex128)               # Gamma, its unit tangent, Theta + i k at the guess
        G, T = vz[:, 0], vz[:, 1]
        self.T = T
        turn = self._turn = self._turn ^ 1
        tcn = self.tan_c_next = np.conjugate(T, out=self._tans[turn])
        dq = self.dq = np.subtract(q, G, out=self._dq)
        # one Newton step on (q - Gamma).T = 0 from the guess: d ~ dt^2 |a| < 1e-6 m, so the
        # dropped terms (k d^2 / 2 in the foot point, k * offset in the step) are < 1e-11 m
        d = np.multiply(dq, tcn, out=self._tmp).real
        if self.groove:                            # the carriers' poses at the foot points
            Pc = self.Pc = np.multiply(T, d, out=self._Pc)
            Pc += G
            th_next = self.th_next = np.multiply(val[:, 5], d, out=self._th_next)
            th_next += val[:, 4]
        self.xi_next = np.add(guess, d, out=self._xis[turn])
        th = self.th = S[m.rl, 0]
        if self.gamma > 0:
            np.cos(th, out=self.E_xy[:, 0])
            np.sin(th, out=self.E_xy[:, 1])
            # sliding speed of each link along its axis, and the friction F = -gamma l tanh(u / v_f)
            u = self.u = np.multiply(Z[self.z_link_v], np.conjugate(self.E, out=self._Ec), out=self._vl).real
            r = np.tanh(np.divide(u, self.v_f, out=self._r), out=self._r)
            self.Fl = np.multiply(r, self.neg_gl, out=self._Fl)
        return float(self.xi[0])

    def _s0_dot(self) -> float:
        """Central difference of the projections (second order)."""
        if self.n == 0:
            return self.problem.s0dot_init
        return (float(self.xi_next[0]) - self.s0_prev) / (2 * self.dt)

    def _head(self):
        p = self.Z[self.z_head]
        return float(p.real), float(p.imag)

    def _energy(self):
        """T from the mean of the two half-step velocities around t_n, U at x_n."""
        if self.compiled:        # the drive's work is added to the ledger here (EnergyLedger: .work)
            S = self.S
            T, U, P, dW = _kernel_energy(S, S if self.S_prev is None else self.S_prev, self.w_kin, self.th,
                                         self.rest, self.c, self.Fl, self.u, self._k_friction, self._dph,
                                         self._k_g, self._k_rest, not self.passive)
            self.energy.work += dW
            return T, U, None, None, P if self.gamma > 0 else None
        # whole batch rows (contiguous; the weights of the pose columns are 0): fewer, faster calls;
        # T = (1/2) w ((v + v_prev) / 2)^2 = w (v + v_prev)^2 / 8, the same numbers (powers of 2)
        S, Vm = self.S, self._vm
        if self.S_prev is None:
            np.add(S, S, out=Vm)
        else:
            np.add(S, self.S_prev, out=Vm)
        Vm *= Vm
        T = 0.125 * float(np.vdot(self.w_kin, Vm))
        th = self.th
        dph = np.subtract(th[1:], th[:-1], out=self._dph)
        dph -= self.rest
        U = 0.5 * float(np.dot(self.c, np.multiply(dph, dph, out=self._dph2)))
        g = None if self.passive else self.neg_c * dph
        P = -float(np.dot(self.Fl, self.u)) if self.gamma > 0 else None      # dissipation rate, >= 0
        return T, U, g, None if self.passive else self.rest, P

    def _forces(self) -> dict:
        th = self.th
        if self.groove:
            g, Pm, Pp, res = self.recovery.solve(self.S_prev, self.S, self.rest, self.F_links, self.normals, self.dt)
            self.fit_res = max(self.fit_res, res)
            G = (g / self.dt)[:, None] * self.normals
            tension = 0.5 * ((Pp[:, 0] - Pm[:, 0]) * np.cos(th) + (Pp[:, 1] - Pm[:, 1]) * np.sin(th)) / self.dt
        else:
            G = wall_loads(self.model, self.dt)
            tension = None
        return {"f_link": link_loads(self.chain, G, th), "F_node": node_lateral(G, th), "tension": tension}

    def _shape(self) -> dict:
        P = self.Z[self.z_node]
        return {"x": P.real.copy(), "y": P.imag.copy(), "link_angle": self.th.copy()}

    def _check(self):
        th, P = self.th, self.Z[self.z_node]
        ends = (0.5 * self.l) * (np.cos(th) + 1j * np.sin(th))
        C = self.Z[self.z_link]
        gaps = np.maximum(np.abs(C - ends - P[:-1]), np.abs(C + ends - P[1:]))
        off = np.abs((self.dq * self.tan_c_next).imag)
        sl, xi = self.chain.link_centre_s, self.xi_next
        gap = Drift("max_joint_gap", float(gaps.max()), self.settings["gap_bound"],
                    lambda: f"the joint gap [m] at link {int(np.argmax(gaps))} (s = "
                            f"{sl[int(np.argmax(gaps))]:.4g} m)")
        offc = Drift("max_offset", float(off.max()), self.settings["offset_bound"],
                     lambda: f"the distance [m] of node {int(np.argmax(off))} off the centreline (xi = "
                             f"{xi[int(np.argmax(off))]:.6g} m)")
        return self.S, (gap, offc)

    def _step_impl(self):
        """Drive the step from t_n: carriers, rest angles at t_n + dt, friction; then space.step."""
        m, dt = self.model, self.dt
        if (self.n + 1) in self.force_steps:       # what the next step's impulse recovery needs
            if self.groove:
                self.normals = np.stack([-np.sin(self.th_next), np.cos(self.th_next)], axis=1)
            if self.gamma > 0:
                self.F_links = self.Fl[:, None] * np.stack([np.cos(self.th), np.sin(self.th)], axis=1)
        if not self.compiled:                      # (compiled: poses and friction are in set_arr already)
            self._set_numpy()
        # the tangent at the guess serves the next guess: its angle differs from the foot's by
        # k d ~ 1e-5 rad, an error of the next guess the Newton step removes
        self.tan_c = self.tan_c_next
        if not self.passive:
            self._drive(self.n)
        if self.need_write:
            m.write()
        t0 = _perf_counter()
        m.space.step(dt)
        self.step_seconds += _perf_counter() - t0
        self.s0_prev = float(self.xi[0])
        self.S_prev = self.S
        self.xi = self.xi_next

    def _set_numpy(self):
        """The numpy hooks' writes of a step: the bodies' and carriers' poses (grooves), the friction."""
        m = self.model
        if self.groove:
            rows = self.pose_rows
            m.set_arr[rows, 0:3] = self.S[rows, 0:3]
            m.set_arr[m.rc, 0] = self.th_next
            self.set_z[self.z_carrier] = self.Pc
        if self.gamma > 0:
            self._set_friction(np.multiply(self.Fl, self.E, out=self._F))

    def _set_friction(self, F):
        if self.groove:                            # rows [a, x, y, fx, fy, t]: fx + i fy at 3 r + 1
            self.set_z[self.z_link_v] = F
        else:                                      # rows [fx, fy, t]
            self.model.set_arr[self.model.rl, 0:2] = F.view(np.float64).reshape(-1, 2)

    def _drive(self, n):
        """Rest angles alpha(s_j, t_n + dt) l_j: into the springs ('rest') or as torque pairs c_j rest_j
        (+ on link j+1, - on link j; 'torque')."""
        rest, torque = self.rest_table.row(n)
        self.rest = rest
        m = self.model
        if m.drive_rest:
            m.set_rest_angles(rest)
        else:
            m.set_arr[m.rl, -1] = torque

    def _params(self) -> dict:
        pb, chain = self.problem, self.chain
        params = dict(self.settings)
        params.update({"chain": chain.describe(), "s0_init": pb.s0_init, "s0dot_init": pb.s0dot_init,
                       "s0_stop": pb.s0_stop})
        return params

    def _diagnostics(self) -> dict:
        return {"max_joint_gap": float(self.drift_max.get("max_joint_gap", 0.0)),
                "max_offset": float(self.drift_max.get("max_offset", 0.0)),
                "force_fit_residual": float(self.fit_res), "step_seconds": float(self.step_seconds)}
