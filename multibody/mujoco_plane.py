"""The N-link chain on a plane without lateral slip (the free-path problem, Section 4), in MuJoCo.

simulate() drives the chain of multibody.chain by the continuum alpha(s, t) and returns a
multibody.record.Trajectory. Lateral no-slip is a stiff viscous drag treated implicitly, or, with
friction='contact', literal anisotropic Coulomb contact under gravity. SI units throughout.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import mujoco

from ..continuum.rod import G_ACCEL, require
from .chain import build_chain
from .mujoco_model import (FRICTION_TIMECONST, NOSLIP_ITERATIONS, SOLVER, add_keyframe, build_spec,  # noqa: F401
                           link_inertia_and_ends, set_options, solver_settings)
from .driver import ChainDriver, Drift, EnergyLedger
from .record import Snapshot, SimulationError, Trajectory

FRICTIONS = ("drag", "contact")      # MujocoEngine's friction models
MODELS = FRICTIONS + ("native",)     # and the MuJoCo-native drag chain (multibody.mujoco_native)

C_LAT = 1e5            # N s/m^2, default lateral drag per unit length (see docs/chains-free-path.md)
DT = 1e-3              # s, the largest default time step of the drag model (default_dt)
DT_CONTACT = 5e-4      # s, the largest default time step of the contact model (default_dt)
RECORD_DT = 0.01       # s, default spacing of the recorded time series
REST_DT = 0.04         # s, default spacing of the exact evaluations of alpha (RestAngles)
SPEED_LIMIT = 100.0    # a link faster than SPEED_LIMIT * max(s0dot_init, 1 m/s) is a blow-up
GAP_LIMIT = 0.05       # a joint gap larger than GAP_LIMIT * ds is a blow-up
DRAG_MOMENTS = ("none", "link", "relative")   # the drag model's moment about the link centre (PlaneChain)
STALL_SPEED = 1e-6     # m/s, s0' at or below it is a stop (a stopping chain falls from 1e-3 m/s to it in ~10 steps)
FAST_ROWS = 64         # steps whose energy bookkeeping _Run._step_fast does at once (_Run._flush)
ENERGY_LIMIT = 0.2     # |E - E0 - W + D| beyond ENERGY_LIMIT x (energy scale, _Run) is a blow-up (drag)

_HINGE, _SLIDE = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE


class PlaneChain:
    """One compiled MuJoCo model of the chain on the plane, and its state in link variables.

    Link variables: theta (N,) link angles [rad], centre (N, 2) link centres [m], velocities vx, vy
    (N,) of the centres [m/s], omega (N,) [rad/s]. Link i runs from node i (s = node_s[i]) to node
    i+1; its left normal is b_i = (-sin theta_i, cos theta_i).

    One body per link with, in this order, a slide along the body frame's x, a slide along its y
    (and a vertical slide for friction='contact'), a hinge about z, all at the link centre. The body
    frame's angle phi_i (body_quat) is re-aimed before every step at the link's drag heading
    theta + omega dt/2, so that the two slides are the link's axial and lateral motions: the lateral
    drag is plain dof damping c_lat l on the y slide (implicit in the step), the axial Coulomb
    friction gamma l is the x slide's frictionloss. theta = phi + hinge angle; centre = body_pos +
    R(phi) (q_x, q_y). Links are joined by site <connect> constraints; bending by fixed tendons
    theta_{j+1} - theta_j with stiffness c_j and springlength = rest angle - (phi_{j+1} - phi_j).
    friction 'contact' and 'native' are multibody.mujoco_model's fixed-frame chains (frames along
    the initial links, `frames` = (theta0, centre0)), driven through ctrl.
    """

    def __init__(self, chain, dt: float, friction: str = "drag", c_lat: float = C_LAT,
                 contact_opts: dict | None = None, frames=None, drag_moment: str = "none"):
        self.chain, self.N, self.dt = chain, chain.N, float(dt)
        self.friction, self.c_lat = friction, float(c_lat)
        self.drag = friction == "drag"              # the re-aimed drag model
        if frames is None:
            frames = (np.zeros(chain.N), np.stack([chain.link_centre_s, np.zeros(chain.N)], axis=1))
        self.frames = frames
        self.l = chain.link_lengths.astype(float)
        self.m = chain.link_mass.astype(float)
        self.I = chain.link_inertia.astype(float)
        self.gamma = chain.rod.gamma
        self.joint_c = chain.joint_stiffness.astype(float)
        self.drag_c = self.c_lat * self.l                   # N s/m, lateral drag of each link
        # the drag's moment about the link centre: a drag c_lat spread along a rigid link turning at
        # omega adds -c_lat l^3/12 omega (two-point Gauss quadrature of the drag gives the same).
        # 'link' damps each link's rotation so; 'relative' damps only its rotation relative to its
        # neighbours' mean, omega_i - (omega_{i-1} + omega_{i+1})/2 (one-sided at the ends), with
        # c_lat l^3/48: a uniform turn costs nothing, the alternating mode omega_i = +-a the moment's
        self.drag_moment = drag_moment if self.drag else "none"
        m3 = self.c_lat * self.l ** 3
        self.drag_m = m3 / 12.0 if self.drag_moment == "link" else np.zeros(chain.N)
        self.drag_rel = m3 / 48.0 if self.drag_moment == "relative" else None
        self.contact_opts = dict(contact_opts or {})
        self.model = self._compile()
        self.data = mujoco.MjData(self.model)
        self._index()

    # ---- model ----------------------------------------------------------------------------
    def _compile(self):
        if not self.drag:
            self.spec = build_spec(self.chain, self.dt, self.friction, self.c_lat, self.contact_opts, *self.frames)
            return self.spec.compile()
        spec = mujoco.MjSpec()
        spec.modelname = "activerod-plane"
        spec.compiler.degree = False          # angles in radians (rest angles, springref)
        set_options(spec.option, self.dt, self.friction)
        for i in range(self.N):
            self._add_link(spec, i)
        for j in range(self.N - 1):
            e = spec.add_equality(type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_SITE,
                                  name1=f"head{j}", name2=f"tail{j + 1}")
            e.solref = [2 * self.dt, 1.0]
            e.solimp = [0.9999, 0.9999, 0.001, 0.5, 2.0]
            t = spec.add_tendon(name=f"bend{j}", stiffness=[float(self.joint_c[j]), 0.0, 0.0],
                                springlength=[0.0, 0.0])
            t.wrap_joint(f"th{j + 1}", 1.0)
            t.wrap_joint(f"th{j}", -1.0)
        if self.drag_rel is not None:
            for i, nb in enumerate(self._rel_neighbours()):
                t = spec.add_tendon(name=f"rel{i}", damping=float(self.drag_rel[i]))
                t.wrap_joint(f"th{i}", 1.0)
                for k in nb:
                    t.wrap_joint(f"th{k}", -1.0 / len(nb))
        self.spec = spec
        return spec.compile()

    def _rel_neighbours(self):
        return [[1]] + [[i - 1, i + 1] for i in range(1, self.N - 1)] + [[self.N - 2]]

    def relative_rotation(self, omega):
        """omega_i minus its neighbours' mean (the 'relative' drag moment's rate), (..., N)."""
        e = np.empty_like(omega)
        e[..., 0], e[..., -1] = omega[..., 0] - omega[..., 1], omega[..., -1] - omega[..., -2]
        e[..., 1:-1] = omega[..., 1:-1] - 0.5 * (omega[..., :-2] + omega[..., 2:])
        return e

    def _add_link(self, spec, i):
        li = float(self.l[i])
        b = spec.worldbody.add_body(name=f"link{i}", pos=[float(self.chain.link_centre_s[i]), 0.0, 0.0])
        # axial Coulomb friction gamma l, lateral no-slip as damping c_lat l
        b.add_joint(name=f"x{i}", type=_SLIDE, axis=[1, 0, 0], frictionloss=float(self.gamma * li),
                    solref_friction=[FRICTION_TIMECONST * self.dt, 1.0])
        b.add_joint(name=f"y{i}", type=_SLIDE, axis=[0, 1, 0], damping=float(self.drag_c[i]))
        b.add_joint(name=f"th{i}", type=_HINGE, axis=[0, 0, 1], damping=float(self.drag_m[i]))
        link_inertia_and_ends(b, i, self.m[i], self.I[i], li)

    def _index(self):
        m, N = self.model, self.N
        self.k = 3 if self.drag else 4
        self.body = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{i}") for i in range(N)])
        th_adr = [int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"th{i}")]) for i in range(N)]
        # one body per link, its joints contiguous: (N, k) views of qpos, qvel
        assert np.array_equal(th_adr, np.arange(N) * self.k + self.k - 1) and m.nq == m.nv == N * self.k
        self.Q = self.data.qpos.reshape(N, self.k)
        self.V = self.data.qvel.reshape(N, self.k)
        self.p0 = self.model.body_pos[self.body, :2].copy()       # (N, 2) body origins
        self._p0x, self._p0y = self.p0[:, 0].copy(), self.p0[:, 1].copy()
        self.phi = self._frame_angles()                            # body frame angles
        b0 = int(self.body[0])
        assert np.array_equal(self.body, np.arange(b0, b0 + N))
        self._quat = self.model.body_quat[b0:b0 + N]              # a view: bodies are contiguous
        self.model.body_simple[self.body] = 0      # the body frames turn: no shortcuts
        self.vz = np.arange(N) * self.k + 2 if not self.drag else None
        self._lengthspring = self.model.tendon_lengthspring[: N - 1]   # the bending tendons, a view
        self._ctrl = self.data.ctrl[: N - 1]                         # their actuators (fixed frames)

    def freeze(self) -> None:
        """Fixed-frame models: make the model its own MJCF file. The current state becomes the
        keyframe 'initial', the model is recompiled from the XML (self.xml) and reset to it, so that
        the run and a file-loaded model start from the same numbers (the file holds decimals)."""
        add_keyframe(self.spec, self.data)
        self.xml = self.spec.to_xml()
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        self._index()
        mujoco.mj_forward(self.model, self.data)

    def friction_force(self) -> np.ndarray:
        """(N,) axial Coulomb force [N] on each link's axial slide in the last step (drag model): the
        frictionloss rows of the constraint solve (after noslip), in link order; 0 where none."""
        d, N = self.data, self.N
        f = np.zeros(N)
        if self.gamma > 0:
            rows = slice(d.ne, d.ne + d.nf)
            f[d.efc_id[rows] // self.k] = d.efc_force[rows]
        return f

    # ---- state in link variables ---------------------------------------------------------------
    def state(self):
        """theta, cx, cy, vx, vy, omega (copies) of the current data."""
        Q, V, phi = self.Q, self.V, self.phi
        c, s = np.cos(phi), np.sin(phi)
        th = phi + Q[:, -1]
        cx = self._p0x + c * Q[:, 0] - s * Q[:, 1]
        cy = self._p0y + s * Q[:, 0] + c * Q[:, 1]
        vx = c * V[:, 0] - s * V[:, 1]
        vy = s * V[:, 0] + c * V[:, 1]
        return th, cx, cy, vx, vy, V[:, -1].copy()

    def link_state(self):
        """theta, centre (N, 2), vc (N, 2), omega."""
        th, cx, cy, vx, vy, om = self.state()
        return th, np.stack([cx, cy], axis=1), np.stack([vx, vy], axis=1), om

    def aim(self, th, cx, cy, vx, vy, om, phi):
        """Turn the body frames to the angles phi, rewriting the coordinates of the same state
        (theta, centres, velocities) in them."""
        Q, V = self.Q, self.V
        c, s = np.cos(phi), np.sin(phi)
        q = self._quat
        q[:, 0] = np.cos(0.5 * phi)
        q[:, 3] = np.sin(0.5 * phi)
        dx, dy = cx - self._p0x, cy - self._p0y
        Q[:, 0] = c * dx + s * dy
        Q[:, 1] = c * dy - s * dx
        Q[:, -1] = th - phi
        V[:, 0] = c * vx + s * vy
        V[:, 1] = c * vy - s * vx
        V[:, -1] = om
        self.phi = np.array(phi, dtype=float)

    def set_state(self, theta, centre, vc, omega):
        """Write link variables into the data (body frames along the links) and run mj_forward."""
        self.data.qpos[:] = 0.0
        self.data.qvel[:] = 0.0
        theta = np.asarray(theta, dtype=float)
        self.aim(theta, centre[:, 0], centre[:, 1], vc[:, 0], vc[:, 1], np.asarray(omega, float), theta)
        mujoco.mj_forward(self.model, self.data)

    def nodes(self, theta, centre):
        """(N+1, 2) node positions: link tails and the head of the last link."""
        t = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        tails = centre - 0.5 * self.l[:, None] * t
        return np.vstack([tails, centre[-1] + 0.5 * self.l[-1] * t[-1]])

    def _frame_angles(self):
        q = self.model.body_quat[self.body]
        return 2.0 * np.arctan2(q[:, 3], q[:, 0])

    def rest_angles_set(self, rest):
        sl = rest - (self.phi[1:] - self.phi[:-1])
        if self.drag:
            self._lengthspring[:, 0] = sl
            self._lengthspring[:, 1] = sl
        else:
            self._ctrl[:] = sl

    def velocity_matrix(self):
        """Linear maps qvel -> (centre velocities (N, 2), omega (N,)) in the current body frames, as
        dense (N, nv) matrices VX, VY, W (for the initial projection)."""
        N, k, nv = self.N, self.k, self.model.nv
        VX, VY, W = np.zeros((N, nv)), np.zeros((N, nv)), np.zeros((N, nv))
        i = np.arange(N)
        c, s = np.cos(self.phi), np.sin(self.phi)
        VX[i, k * i], VX[i, k * i + 1] = c, -s
        VY[i, k * i], VY[i, k * i + 1] = s, c
        W[i, k * i + k - 1] = 1.0
        return VX, VY, W


# ----------------------------------------------------------------------------------------------
# simulation
# ----------------------------------------------------------------------------------------------
class RestAngles:
    """Rest angles alpha(s_j, t) l_j of the joints at every step (multibody.chain.rest_angles).

    alpha and alpha_t are evaluated exactly every `block` steps and the steps in between use the
    cubic Hermite interpolant in t (error ~ (block dt)^4 |alpha_tttt| / 384, far below the chain's
    discretisation error for the gaits here); block = 1 evaluates alpha at every step."""

    def __init__(self, chain, actuation, dt: float, block: int = 40):
        require(isinstance(block, (int, np.integer)) and block >= 1, "rest_block", block, "an integer >= 1")
        self.chain, self.act, self.dt, self.block = chain, actuation, float(dt), int(block)
        self.s, self.lt = chain.joint_s, chain.joint_turn_length
        self._k0 = None
        # the Hermite basis on the block's steps, as columns (block + 1, 1)
        h = self.block * self.dt
        tau = np.arange(self.block + 1) / self.block
        self._basis = tuple(b[:, None] for b in (2 * tau ** 3 - 3 * tau ** 2 + 1, (tau ** 3 - 2 * tau ** 2 + tau) * h,
                                                 -2 * tau ** 3 + 3 * tau ** 2, (tau ** 3 - tau ** 2) * h))

    def _exact(self, t):
        return self.act.alpha(self.s, t) * self.lt, self.act.alpha_t(self.s, t) * self.lt

    def rows(self, n: int) -> np.ndarray:
        """Rest angles of steps n, n+1, ... to the end of n's block, the values __call__ gives them
        ((k, N-1); block 1: step n only). The block's last row is the next block's first (a1)."""
        if self.block == 1:
            return self(n)[None]
        self(n)
        return self._table[n - self._k0:]

    def __call__(self, n: int, t_offset: float = 0.0) -> np.ndarray:
        """Rest angles at time n dt + t_offset."""
        if self.block == 1 or t_offset:
            return self.act.alpha(self.s, n * self.dt + t_offset) * self.lt
        k0 = (n // self.block) * self.block
        if k0 != self._k0:
            a0, at0 = self._exact(k0 * self.dt) if self._k0 is None or k0 != self._k1 else (self._a1, self._at1)
            a1, at1 = self._exact((k0 + self.block) * self.dt)
            h00, h10, h01, h11 = self._basis
            self._table = h00 * a0 + h10 * at0 + h01 * a1 + h11 * at1
            self._table[0], self._table[-1] = a0, a1
            self._k0, self._k1, self._a1, self._at1 = k0, k0 + self.block, a1, at1
        return self._table[n - k0]


def _contact_options(rod, chain, dt, user: dict | None) -> dict:
    mu = rod.gamma / (rod.rhoA * G_ACCEL)     # gamma = mu rhoA g, the paper's (a02) with [Mo]'s data
    ds = float(chain.link_lengths.min())
    co = {"mu": mu, "mu_lat": 100.0, "timeconst": 2 * dt, "solimp": (0.0, 0.95, 0.001, 0.5, 2.0),
          "skate_radius": 0.05 * ds, "skate_half_length": 0.1 * ds, "skate_tilt": 0.3}
    for k in (user or {}):
        require(k in co, "contact_options", k, "one of " + ", ".join(co))
    co.update(user or {})
    require(co["mu"] >= 0, "contact_options['mu']", co["mu"], ">= 0 (longitudinal friction coefficient)")
    require(co["mu_lat"] > 0, "contact_options['mu_lat']", co["mu_lat"], "> 0 (lateral friction coefficient)")
    return co



def default_dt(chain, friction: str = "drag") -> float:
    """The default time step: DT (drag model) or DT_CONTACT (contact model), halved while above the
    joint springs' explicit limit chain.stable_dt().

    Chosen by the accuracy it gives, not by stability (the 'discrete' integrator treats the springs
    and the drag implicitly): on serpentine-bend over 1 s the dt/2 probe moves s0 by far less than
    the step from N to 2N does, for the drag model at DT; the contact model's residual lateral slip
    halves with dt (its contact frame is taken at the step's start) and needs DT_CONTACT. The
    measurements and their commands are in docs/chains-free-path.md ("Time step")."""
    dt = DT_CONTACT if friction == "contact" else DT
    while dt > chain.stable_dt():
        dt *= 0.5
    return dt


class _ReplayRun:
    """Records of the native chain's rolled-out states (multibody.mujoco_native replays them step by
    step through _drive, _observe and trajectory): the native chain's own bookkeeping; the chains
    MujocoEngine steps itself run through _Run, a ChainDriver."""

    def __init__(self, problem, chain, pc: PlaneChain, dt, t_end, record_dt, snapshot_times, rest_block,
                 stall_speed, params):
        self._args = (problem, chain, pc, dt, t_end, record_dt, snapshot_times, rest_block, stall_speed, params)
        self.problem, self.chain, self.pc, self.dt = problem, chain, pc, dt
        self.t_end, self.params, self.stall_speed = t_end, params, float(stall_speed)
        self.nsteps = int(round(t_end / dt))
        self.rec_every = max(1, int(round(record_dt / dt)))
        self.snap_steps = {}
        for ts in snapshot_times:
            require(math.isfinite(ts) and 0 <= ts <= t_end + 0.5 * dt, "snapshot_times", ts,
                    f"times within [0, t_end = {t_end:g}] s")
            # the state at t = 0 carries no applied force yet: a snapshot at t = 0 holds the
            # shape and forces of the first step
            self.snap_steps.setdefault(max(1, int(round(ts / dt))), []).append(float(ts))
        if rest_block is None:
            rest_block = max(1, int(round(REST_DT / dt)))
        self.rest = RestAngles(chain, problem.actuation, dt, rest_block)
        self.times, self.s0s, self.s0ds, self.heads, self.slips = [], [], [], [], []
        self.en = {"t": [], "E": [], "W": [], "D": []}
        self.snapshots, self.balance = [], []
        self.gap_max = self.energy_scale = self.mj_step_time = 0.0
        self.step = 0
        self.stall_time = None
        self.diss_lat_points = np.zeros(chain.N)     # sum over steps of the lateral drag's power, per link

    # ---- helpers ----
    def energy(self, theta, vc, omega, rest):
        pc = self.pc
        ke = 0.5 * float(np.dot(pc.m, np.einsum("ij,ij->i", vc, vc)) + np.dot(pc.I, omega * omega))
        dth = np.diff(theta) - rest
        return ke + 0.5 * float(np.dot(pc.joint_c, dth * dth))

    def record(self, t, theta, centre, vc, omega, rest, slip=None):
        pc = self.pc
        c, s = np.cos(theta), np.sin(theta)
        self.times.append(t)
        self.s0s.append(self.s0)
        self.s0ds.append(self.s0dot)
        self.heads.append(centre[-1] + 0.5 * pc.l[-1] * np.array([c[-1], s[-1]]))
        if slip is None:
            v_ax = np.abs(vc[:, 0] * c + vc[:, 1] * s)
            v_lat = np.abs(vc[:, 1] * c - vc[:, 0] * s)
            slip = float(np.max(v_lat / np.maximum(v_ax, 1e-12)))
        self.slips.append(slip)
        e = self.energy(theta, vc, omega, rest) - self.E0
        if not pc.drag:       # contact: the dissipation follows from the energy balance
            self.diss = self.work - e
        self.en["t"].append(t)
        self.en["E"].append(e)
        self.en["W"].append(self.work)
        self.en["D"].append(self.diss)

    def snapshot(self, t, theta, centre, f_link, F_ext, acc):
        """F_ext (N, 2): force of the environment on each link during the step; acc (N, 2): the
        step's centre acceleration. Internal forces follow from each link's momentum balance."""
        pc, N = self.pc, self.chain.N
        nd = pc.nodes(theta, centre)
        P = np.zeros((N + 1, 2))
        P[1:] = np.cumsum(F_ext - pc.m[:, None] * acc, axis=0)   # force on link i from link i-1
        tt = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        tension = -0.5 * np.einsum("ij,ij->i", P[:-1] + P[1:], tt)
        self.snapshots.append(Snapshot(t=t, x=nd[:, 0].copy(), y=nd[:, 1].copy(),
                                       s_link=self.chain.link_centre_s.copy(), f_link=np.asarray(f_link).copy(),
                                       tension=tension, link_angle=theta.copy()))
        # what the head end is left with: zero if the extracted forces are the ones applied
        self.balance.append(float(np.linalg.norm(P[-1])))

    def trajectory(self, status, message, wall):
        en = {k: np.asarray(v) for k, v in self.en.items()}
        resid = en["E"] - en["W"] + en["D"]
        diag = {
            "energy": {"t": en["t"].tolist(), "E_minus_E0": en["E"].tolist(), "actuation_work": en["W"].tolist(),
                       "dissipation": en["D"].tolist(), "residual": resid.tolist()},
            # relative to max(int |dW| + D + E_kin(0), (1/2) sum c_j rest_j^2); the fixed-frame models
            # (contact, native) take their dissipation from the balance: nothing to check there
            "energy_residual_rel": (float(np.max(np.abs(resid)) / self.energy_scale) if self.energy_scale > 0
                                    else (0.0 if self.pc.drag else float("nan"))),
            "momentum_residual_N": [float(b) for b in self.balance],
            "max_joint_gap_m": self.gap_max,
            "lateral_dissipation_J": (self.diss_lat_points * self.dt).tolist(),
            "stall_time": self.stall_time,
            "steps": self.step, "wall_time_s": wall,
            "steps_per_s": self.step / wall if wall > 0 else float("nan"),
            # time inside mujoco.mj_step: the bare engine rate of this run
            "mj_step_s": self.mj_step_time,
            "mujoco": mujoco.__version__,
            "solver": solver_settings(self.pc.friction),
            "mujoco_warnings": {mujoco.mjtWarning(i).name: int(w.number)
                                for i, w in enumerate(self.pc.data.warning) if w.number},
        }
        return Trajectory(engine="mujoco", links=self.chain.N, layout=self.chain.layout, dt=self.dt,
                          params=self.params, time=np.asarray(self.times), s0=np.asarray(self.s0s),
                          s0_dot=np.asarray(self.s0ds), snapshots=list(self.snapshots), diagnostics=diag,
                          head=np.asarray(self.heads).reshape(-1, 2), slip=np.asarray(self.slips),
                          status=status, message=message)

    def run(self, progress: bool = False, loop: str = "generic") -> Trajectory:
        """The native model stepped by the Python loop (the rollout's reference): the same chain
        and state through _Run."""
        return _Run(*self._args).run(progress, loop)

    def fail(self, msg, t):
        partial = self.trajectory("failed", msg, _time.perf_counter() - self.wall0)
        raise SimulationError(msg, t=t, step=self.step, partial=partial)

    def _start(self):
        th, cx, cy, vx, vy, om = self.pc.state()
        self.rest_now = self.rest(0)
        self.s0 = float(self.problem.s0_init)
        self.s0dot = float(vx[0] * math.cos(th[0]) + vy[0] * math.sin(th[0]))
        vc = np.stack([vx, vy], axis=1)
        self.E0 = self.energy(th, vc, om, self.rest_now)
        self.Ek0 = 0.5 * float(np.dot(self.pc.m, vx * vx + vy * vy) + np.dot(self.pc.I, om * om))
        self.work = self.diss = self.work_abs = 0.0
        self.record(0.0, th, np.stack([cx, cy], axis=1), vc, om, self.rest_now)

    def _drive(self, n, th):
        """The rest angles of step n, and the elastic energy the drive adds by moving them at fixed
        shape: U(theta_n, r_n+1) - U(theta_n, r_n) = sum c (r_n - r_n+1)(dtheta - (r_n + r_n+1)/2)."""
        rest, rest_new = self.rest_now, self.rest(n)
        dw = float(np.dot(self.pc.joint_c * (rest - rest_new), (th[1:] - th[:-1]) - 0.5 * (rest + rest_new)))
        self.work += dw
        self.work_abs += abs(dw)
        self.rest_now = rest_new
        return rest_new

    def _observe(self, n, rec):
        """Checks, snapshot and record after step n (world quantities are formed only here)."""
        pc, dt, t_new = self.pc, self.dt, n * self.dt
        th, cx, cy, vx, vy, om = pc.state()
        centre = np.stack([cx, cy], axis=1)
        self._check_state(th, centre, vx, vy, t_new)
        V = pc.V
        if n in self.snap_steps:
            F_ext, f_l = _environment_forces(self, vx, vy)
            acc = (np.stack([vx, vy], axis=1) - self._v_old) / dt
            for ts in self.snap_steps[n]:
                self.snapshot(ts, th, centre, f_l / pc.l, F_ext, acc)
        if rec:
            # drag: the lateral speed the drag acted on (its frame), over the axial speed
            slip = float(np.max(np.abs(V[:, 1]) / np.maximum(np.abs(V[:, 0]), 1e-12))) if pc.drag else None
            self.record(t_new, th, centre, np.stack([vx, vy], axis=1), om, self.rest_now, slip)
            if pc.drag:
                self._energy_check(t_new)

    def _energy_check(self, t_new):
        resid = self.en["E"][-1] - self.work + self.diss
        # the energy that flowed, or the drive's own scale (the elastic energy of the rest angles at
        # a straight shape) when the drive is quasi-static
        u_rest = 0.5 * float(np.dot(self.pc.joint_c, self.rest_now * self.rest_now))
        scale = max(self.work_abs + abs(self.diss) + self.Ek0, u_rest)
        self.energy_scale = max(self.energy_scale, scale)
        if abs(resid) > ENERGY_LIMIT * scale:
            self.fail(f"MuJoCo chain violates its energy balance: |E - E0 - W + D| = {abs(resid):.3g} J "
                      f"> {ENERGY_LIMIT:g} x energy scale = {ENERGY_LIMIT * scale:.3g} J; "
                      f"the time step dt = {self.dt:g} s is probably too large", t_new)

    def _check_state(self, th, centre, vx, vy, t_new):
        """Blow-up checks at the records: speeds, joint gaps."""
        l = self.pc.l
        vmax = max(float(np.max(np.abs(vx))), float(np.max(np.abs(vy))))
        cap = SPEED_LIMIT * max(self.problem.s0dot_init, 1.0)
        if not (math.isfinite(vmax) and math.isfinite(self.s0)) or vmax > cap:
            self.fail(f"MuJoCo chain blew up: largest link speed {vmax:.3g} m/s (limit {cap:.3g} m/s); "
                      f"the time step dt = {self.dt:g} s is probably too large", t_new)
        tt = np.stack([np.cos(th), np.sin(th)], axis=1)
        gaps = (centre[:-1] + 0.5 * l[:-1, None] * tt[:-1]) - (centre[1:] - 0.5 * l[1:, None] * tt[1:])
        gap = float(np.sqrt(np.max(np.einsum("ij,ij->i", gaps, gaps))))
        self.gap_max = max(self.gap_max, gap)
        if gap > GAP_LIMIT * self.chain.ds_min:
            self.fail(f"MuJoCo chain came apart: joint gap {gap:.3g} m > {GAP_LIMIT:g} ds "
                      f"(dt = {self.dt:g} s too large for the joint constraints?)", t_new)

    def contact_forces(self, b_old):
        """Environment force on each link (N, 2) and lateral force density numerator f l (N,) from
        the contacts of the last step."""
        pc, N = self.pc, self.chain.N
        m, d = pc.model, pc.data
        F = np.zeros((N, 2))
        body_to_link = {int(b): i for i, b in enumerate(pc.body)}
        buf = np.zeros(6)
        for k in range(d.ncon):
            con = d.contact[k]
            b1, b2 = int(m.geom_bodyid[con.geom1]), int(m.geom_bodyid[con.geom2])
            mujoco.mj_contactForce(m, d, k, buf)
            fw = con.frame.reshape(3, 3).T @ buf[:3]       # force on geom2's body, world frame
            if b2 in body_to_link:
                i, sign = body_to_link[b2], 1.0
            elif b1 in body_to_link:
                i, sign = body_to_link[b1], -1.0
            else:
                continue
            F[i] += sign * fw[:2]
        return F, -np.einsum("ij,ij->i", F, b_old)



def _environment_forces(run, vx, vy):
    """Force of the environment on each link during the last step (N, 2) and the lateral force
    numerator f l (N,): drag model along the step's frames, -c v_lat b + F_friction t; contact (and
    native) models from the contacts, plus the native lateral drag actuators' -c v_lat b."""
    pc = run.pc
    if pc.drag:
        c_, s_ = np.cos(pc.phi), np.sin(pc.phi)
        f_l = pc.drag_c * pc.V[:, 1]
        F_fr = pc.friction_force()
        return np.stack([f_l * s_ + F_fr * c_, -f_l * c_ + F_fr * s_], axis=1), f_l
    b = np.stack([-np.sin(run._th_start), np.cos(run._th_start)], axis=1)
    F_ext, f_l = run.contact_forces(b)
    if pc.friction == "native":     # v_lat after the step
        f_d = pc.drag_c * (vy * b[:, 1] + vx * b[:, 0])
        F_ext -= f_d[:, None] * b
        f_l = f_l + f_d
    return F_ext, f_l


_HEADFIRST = ": the head-first motion (headfirst) failed"


class _Ledger(EnergyLedger):
    """The chain's energy balance E - E0 - W + D against the energy that flowed: the residual over
    max(int |dW| + |D| + E_kin(0), (1/2) sum c_j rest_j^2), the drive's own scale when it is
    quasi-static. W (and, drag model, D) are accumulated by the steps into .work, .dissipation (the
    fast step books its buffered steps before every sample, _Run._flush); the fixed-frame models
    (contact) take D from the balance, which leaves nothing to check there."""

    def __init__(self, joint_c, checked: bool):
        super().__init__()
        self.joint_c, self.checked = joint_c, checked
        self.work_abs = self.Ek0 = self.scale_now = self.scale_max = 0.0
        self.W, self.D, self.resid = [], [], []

    def sample(self, t: float, T: float, U: float, g=None, rest=None, P=None) -> None:
        """T, U at t; rest: the rest angles in force (the drive's scale); g, P unused."""
        T, U = float(T), float(U)
        if self.E0 is None:
            self.E0, self.Ek0 = T + U, T
        e = T + U - self.E0
        if not self.checked:
            self.dissipation = self.work - e
        self.T, self.U = T, U
        self.times.append(t)
        self.errors.append(e)           # E - E0 (the balance adds W and D)
        self.W.append(self.work)
        self.D.append(self.dissipation)
        self.resid.append(e - self.work + self.dissipation)
        if self.checked and len(self.times) > 1:
            u_rest = 0.5 * float(np.dot(self.joint_c, rest * rest))
            self.scale_now = max(self.work_abs + abs(self.dissipation) + self.Ek0, u_rest)
            self.scale_max = max(self.scale_max, self.scale_now)

    def drift(self, dt: float):
        """The last sample's residual relative to its scale (Drift, bound ENERGY_LIMIT)."""
        r, sc = abs(self.resid[-1]), self.scale_now
        return Drift("energy_residual_check", r / sc if sc > 0 else 0.0, ENERGY_LIMIT,
                     lambda: f"the energy balance |E - E0 - W + D| = {r:.3g} J over the energy scale "
                             f"{sc:.3g} J (the time step dt = {dt:g} s is probably too large)")

    def diagnostics(self, keep: int = 1000) -> dict:
        resid = np.asarray(self.resid, dtype=float)
        rel = (float(np.max(np.abs(resid)) / self.scale_max) if self.scale_max > 0
               else (0.0 if self.checked else float("nan")))
        return {"energy_balance": rel, "energy_residual_rel": rel, "energy_scale": float(self.scale_max),
                "energy": {"t": list(self.times), "E_minus_E0": [float(e) for e in self.errors],
                           "actuation_work": list(self.W), "dissipation": list(self.D),
                           "residual": resid.tolist()},
                "kinetic_energy": self.T, "bending_energy": self.U,
                "work_actuation": float(self.work), "friction_dissipation": float(self.dissipation)}


class _Run(ChainDriver):
    """One simulation of the drag or contact chain on the ChainDriver (records, snapshots, energy
    ledger, stall, drift checks, progress, partial trajectory); the MuJoCo work is in the hooks.

    _step_impl steps with _step_fast (drag model: the body frames re-aimed in their own coordinates)
    or _step_generic (the contact model, and the drag model through world link variables: the
    reference the fast step is tested against). The fast step works in place on views of qpos,
    qvel and the model's frames and keeps the rows its energy bookkeeping needs (the drive's work,
    the dissipation), booked by _flush at the energy samples, at the end and every FAST_ROWS steps;
    a record taken during the run holds them to the last sample. Records, energy samples and checks
    at record_dt (and the checks at snapshots); a snapshot holds one step's shape and forces, the
    first step's for t = 0 (the state at t = 0 carries no applied force yet)."""

    engine = "mujoco"
    records_slip = True
    contact_forces = _ReplayRun.contact_forces      # the same physics as the native replay's

    def __init__(self, problem, chain, pc: PlaneChain, dt, t_end, record_dt, snapshot_times, rest_block,
                 stall_speed, params):
        for ts in snapshot_times:
            require(math.isfinite(ts) and 0 <= ts <= t_end + 0.5 * dt, "snapshot_times", ts,
                    f"times within [0, t_end = {t_end:g}] s")
        rec = max(1, int(round(record_dt / dt)))
        super().__init__(chain, dt, t_end, s0_init=problem.s0_init, s0dot_init=problem.s0dot_init,
                         record_dt=record_dt, snapshot_times=snapshot_times, force_window=0.0,
                         first_force_step=1, first_shape_step=1, energy_dt=rec * dt, check_every=rec,
                         stall_speed=float(stall_speed), label=f"MuJoCo chain N={chain.N}")
        self.problem, self.pc, self.params = problem, pc, params
        if rest_block is None:
            rest_block = max(1, int(round(REST_DT / dt)))
        self.rest = RestAngles(chain, problem.actuation, dt, rest_block)
        self.energy = _Ledger(pc.joint_c, pc.drag)
        self.mj_step_time = 0.0
        self.balance = {}                            # step -> momentum residual of its snapshot forces
        self.diss_lat_points = np.zeros(chain.N)     # sum over steps of the lateral drag's power, per link
        self._fr = None                              # the friction rows, known after the first step
        self._wn = -1
        self._stepper = self._step_fast if pc.drag else self._step_generic
        self._buffered = pc.drag                     # _step_fast's buffers exist (_flush)
        if pc.drag:
            self._fast_buffers()
        self._speed_cap = SPEED_LIMIT * max(problem.s0dot_init, 1.0)
        self._gap_cap = GAP_LIMIT * chain.ds_min
        self._msg_speed = f"the largest link speed [m/s] (blew up: the time step dt = {dt:g} s is probably too large)"
        self._msg_gap = (f"the largest joint gap [m] (came apart: dt = {dt:g} s too large for the joint "
                         "constraints?)")
        self._hl = 0.5 * pc.l
        self._hl_head = float(self._hl[-1])
        self._p0 = (None,)
        self._ia = np.zeros(chain.N, dtype=complex)      # i x for _expi
        self._m2 = np.repeat(pc.m, 2)                   # the link masses for interleaved (vx, vy)

    def run(self, progress: bool = False, loop: str = "fast") -> Trajectory:
        """Integrate to t_end or the stall; loop 'fast' (drag model) or 'generic' (any model)."""
        require(loop in ("fast", "generic"), "loop", loop, "'fast' or 'generic'")
        self.progress = progress
        self._stepper = self._step_fast if (self.pc.drag and loop == "fast") else self._step_generic
        return super().run()

    def trajectory(self) -> Trajectory:
        if self._buffered and self.done:             # (the end, or a failure)
            self._flush()
        tr = super().trajectory()
        # the snapshots at the times asked for (the t = 0 one holds the first step's shape)
        items = [it for it in self.plan.items if it["shape"] is not None]
        for snap, it in zip(tr.snapshots, items):
            snap.t = it["t"]
        return tr

    # ---- hooks ----
    def _frame(self):
        """theta, centres and centre velocities as complex numbers x + i y (N,), omega at step n,
        formed once per step when needed: centre = p0 + e^(i phi) (q_x + i q_y) (PlaneChain.state)."""
        if self._wn != self.n:
            pc = self.pc
            Q, V = pc.Q, pc.V
            if self._p0[0] is not pc.data:      # (the fixed-frame models are recompiled from their file)
                self._p0 = (pc.data, pc._p0x + 1j * pc._p0y, Q[:, 0:2].view(np.complex128)[:, 0],
                            V[:, 0:2].view(np.complex128)[:, 0])
            _, p0, zq, zv = self._p0
            e = self._expi(pc.phi)
            cz = e * zq
            cz += p0
            self._w = pc.phi + Q[:, -1], cz, e * zv, V[:, -1].copy()
            self._wn = self.n
        return self._w

    def _expi(self, x):
        """exp(i x) (a new array): x written into the imaginary part of a zero array costs less than
        the mixed product 1j * x and gives the same numbers."""
        a = self._ia
        a.imag = x
        return np.exp(a)

    def _world(self):
        """theta, centre (N, 2), vx, vy, omega at step n."""
        th, cz, vz, om = self._frame()
        return th, np.stack([cz.real, cz.imag], axis=1), vz.real, vz.imag, om

    def _observe(self) -> float:
        if self.n == 0:      # (PlaneChain.state's numbers: s0' at t_0 enters every later s0)
            th, _, _, vx, vy, _ = self.pc.state()
            self.rest_now = self.rest(0)
            self.s0 = float(self.problem.s0_init)
            self.s0dot = float(vx[0] * math.cos(th[0]) + vy[0] * math.sin(th[0]))
        elif not math.isfinite(self.s0dot):
            self._run_checks()       # a NaN reaches every link through the joints within a step
        return self.s0

    def _s0_dot(self) -> float:
        return self.s0dot

    def _head(self):
        th, cz, *_ = self._frame()
        t, hl = float(th[-1]), self._hl_head
        return float(cz[-1].real) + hl * math.cos(t), float(cz[-1].imag) + hl * math.sin(t)

    def _slip(self) -> float:
        if self.pc.drag and self.n > 0:   # the lateral speed the drag acted on (its frame), over the axial speed
            V = self.pc.V
            return float((np.abs(V[:, 1]) / np.maximum(np.abs(V[:, 0]), 1e-12)).max())
        th, _, vz, _ = self._frame()
        u = vz * self._expi(-th)            # (axial, lateral) speeds
        return float((np.abs(u.imag) / np.maximum(np.abs(u.real), 1e-12)).max())

    def _energy(self):
        if self._buffered:
            self._flush()
        th, _, vz, om = self._frame()
        pc = self.pc
        v = vz.view(np.float64)             # vx0, vy0, vx1, ...
        ke = 0.5 * (float(np.dot(self._m2, v * v)) + float(np.dot(pc.I, om * om)))
        dth = th[1:] - th[:-1]
        dth -= self.rest_now
        return ke, 0.5 * float(np.dot(pc.joint_c, dth * dth)), None, self.rest_now, None

    def _forces(self) -> dict:
        """The step's forces: f_link [N/m] the environment's lateral force (drag or contacts), the
        tension [N] from each link's momentum balance; its residual at the free head is kept."""
        pc, N = self.pc, self.chain.N
        th, centre, vx, vy, _ = self._world()
        self._run_checks()            # the speeds and gaps are checked at the snapshots too
        F_ext, f_l = _environment_forces(self, vx, vy)
        acc = (np.stack([vx, vy], axis=1) - self._v_old) / self.dt
        P = np.zeros((N + 1, 2))
        P[1:] = np.cumsum(F_ext - pc.m[:, None] * acc, axis=0)   # force on link i from link i-1
        tt = np.stack([np.cos(th), np.sin(th)], axis=1)
        # what the head end is left with: zero if the extracted forces are the ones applied
        self.balance[self.n] = float(np.linalg.norm(P[-1]))
        return {"f_link": f_l / pc.l, "tension": -0.5 * np.einsum("ij,ij->i", P[:-1] + P[1:], tt)}

    def _shape(self) -> dict:
        th, centre, *_ = self._world()
        nd = self.pc.nodes(th, centre)
        return {"x": nd[:, 0].copy(), "y": nd[:, 1].copy(), "link_angle": th.copy()}

    def _check(self):
        """Blow-up checks: link speeds, joint gaps, (drag model) the energy balance."""
        th, cz, vz, _ = self._frame()
        vmax = float(np.abs(vz.view(np.float64)).max())            # the largest of |vx|, |vy|
        e = self._expi(th)
        e *= self._hl                                               # centre to head of each link
        gap = float(np.abs((cz + e)[:-1] - (cz - e)[1:]).max())
        drifts = [Drift("link_speed", vmax, self._speed_cap, self._msg_speed)]
        if self.n > 0:    # the gaps the steps leave (the start's is the placement's: the contact file's decimals)
            drifts.append(Drift("max_joint_gap", gap, self._gap_cap, self._msg_gap))
        if self.pc.drag:
            drifts.append(self.energy.drift(self.dt))
        return np.array([self.s0, vmax]), drifts

    def _step_impl(self) -> None:
        s0dot = self._stepper(self.n + 1)
        self.s0 += 0.5 * self.dt * (self.s0dot + s0dot)
        self.s0dot = s0dot

    def _params(self) -> dict:
        return dict(self.params)

    def _diagnostics(self) -> dict:
        wall = self.wall_seconds
        items = [it for it in self.plan.items if it["shape"] is not None]
        return {"momentum_residual_N": [self.balance[it["n"]] for it in items if it["n"] in self.balance],
                "max_joint_gap_m": float(self.drift_max.get("max_joint_gap", 0.0)),
                "lateral_dissipation_J": (self.diss_lat_points * self.dt).tolist(),
                "stall_time": self.t if self.status == "stalled" else None,
                "wall_time_s": wall, "steps_per_s": self.n / wall if wall > 0 else float("nan"),
                # time inside mujoco.mj_step: the bare engine rate of this run
                "mj_step_s": self.mj_step_time, "mujoco": mujoco.__version__,
                "solver": solver_settings(self.pc.friction),
                "mujoco_warnings": {mujoco.mjtWarning(i).name: int(w.number)
                                    for i, w in enumerate(self.pc.data.warning) if w.number}}

    def _close(self):
        super()._close()
        if self.status == "stalled":
            self.message += _HEADFIRST

    # ---- the MuJoCo step ----
    def _drive(self, n, th):
        """The rest angles of step n, and the elastic energy the drive adds by moving them at fixed
        shape: U(theta_n, r_n+1) - U(theta_n, r_n) = sum c (r_n - r_n+1)(dtheta - (r_n + r_n+1)/2)."""
        rest, rest_new = self.rest_now, self.rest(n)
        dw = float(np.dot(self.pc.joint_c * (rest - rest_new), (th[1:] - th[:-1]) - 0.5 * (rest + rest_new)))
        en = self.energy
        en.work += dw
        en.work_abs += abs(dw)
        self.rest_now = rest_new
        return rest_new

    def _friction_rows(self):
        """The frictionloss rows of the efc arrays, one per link in link order (drag model)."""
        d, N, k = self.pc.data, self.chain.N, self.pc.k
        rows = slice(d.ne, d.ne + d.nf)
        if d.nf != N or not np.array_equal(d.efc_id[rows], np.arange(N) * k):
            raise SimulationError(f"MuJoCo chain: expected {N} axial friction rows, found {d.nf}")
        return rows

    def _dissipate(self, v_ax_old):
        """Add the step's drag and friction dissipation (drag model): c v_lat^2 with the lateral slide
        speed after the step (the implicit damping's force), -F (v_ax_old + v_ax)/2 with the
        frictionloss force F the step applied (its work on the step's mean axial speed)."""
        V, d = self.pc.V, self.pc.data
        v_lat, om = V[:, 1], V[:, -1]
        p_lat = self.pc.drag_c * (v_lat * v_lat)
        if self.pc.drag_moment == "link":       # the hinge damping's power, implicit like the slide's
            p_lat = p_lat + self.pc.drag_m * (om * om)
        elif self.pc.drag_moment == "relative":
            e = self.pc.relative_rotation(om)
            p_lat = p_lat + self.pc.drag_rel * (e * e)
        self.diss_lat_points += p_lat
        p = float(p_lat.sum())
        if self.pc.gamma > 0:
            if self._fr is None:
                self._fr = self._friction_rows()
            p -= 0.5 * float(np.dot(d.efc_force[self._fr], V[:, 0] + v_ax_old))
        self.energy.dissipation += self.dt * p

    def _fast_buffers(self):
        """Views and work arrays of _step_fast (drag model): the (x, y) slide pairs of qpos and qvel
        as complex numbers (N,), turned by exp(-i delta) in one multiplication each; rows of the
        steps' states for the energy bookkeeping, done for FAST_ROWS steps at a time by _flush."""
        pc, N = self.pc, self.chain.N
        self._zq = pc.Q[:, 0:2].view(np.complex128)[:, 0]
        self._zv = pc.V[:, 0:2].view(np.complex128)[:, 0]
        self._h, self._om, self._vax = pc.Q[:, -1], pc.V[:, -1], pc.V[:, 0]
        # i (-delta | phi/2) and its exp: exp(-i delta) | the frames' quaternions exp(i phi/2)
        self._arg, self._ez = np.zeros(2 * N, dtype=complex), np.empty(2 * N, dtype=complex)
        self._nd, self._hp = self._arg.imag[:N], self._arg.imag[N:]
        self._rot, half = self._ez[:N], self._ez[N:]
        self._half = half.real, half.imag
        self._quat_wz = pc._quat[:, 0], pc._quat[:, 3]
        self._ls = pc._lengthspring[:, 0], pc._lengthspring[:, 1]
        self._jb = np.empty(N - 1)
        self._phi = None                                # pc.phi, once the run has started, and its views
        self._th_b = np.empty((FAST_ROWS, N))           # theta before each step (the drive's work)
        self._vax_b = np.empty((FAST_ROWS, N))          # axial slide speeds before each step, re-aimed
        self._qv_b = np.empty((FAST_ROWS, N, pc.k))     # qvel after each step
        self._fr_b = np.empty((FAST_ROWS, N))           # the axial friction forces of each step
        self._nb = self._jb0 = 0                        # rows filled; drive-table row of the first
        self._dk0, self._dlen = 0, 0

    def _drive_block(self, n):
        """Tables of the drive for the steps n, n+1, ... of n's block of rest angles: rest angles R,
        and the work dW = dC_n . dtheta_n - K_n of _drive, dC_n = c (r_n-1 - r_n) and K_n = dC_n .
        (r_n-1 + r_n)/2, as dW = G_n . theta_n - K_n (summation by parts: G_n,k = dC_n,k-1 - dC_n,k
        with dC_n,-1 = dC_n,N-1 = 0; the same work summed in another order)."""
        R = self.rest.rows(n)
        P = np.concatenate([self.rest_now[None], R[:-1]])       # the rest angles before each step
        dC = self.pc.joint_c * (P - R)
        G = np.zeros((len(R), self.chain.N))
        G[:, 1:] = dC
        G[:, :-1] -= dC
        self._dG, self._dK = G, np.einsum("ij,ij->i", dC, 0.5 * (P + R))
        self._dR, self._dk0, self._dlen = R, n, len(R)

    def _flush(self):
        """Book the buffered fast steps: the drive's work (_drive_block) and the dissipation of
        _dissipate, summed over links and steps in another order."""
        nb, pc, en = self._nb, self.pc, self.energy
        if not nb:
            return
        j = slice(self._jb0, self._jb0 + nb)
        dw = np.einsum("ij,ij->i", self._th_b[:nb], self._dG[j])
        dw -= self._dK[j]
        en.work += float(dw.sum())
        en.work_abs += float(np.abs(dw).sum())
        qv = self._qv_b[:nb]
        sq = np.einsum("nij,nij->ij", qv, qv)          # per link and slide: sum over the steps of qvel^2
        p_lat = pc.drag_c * sq[:, 1]
        if pc.drag_moment == "link":
            p_lat += pc.drag_m * sq[:, -1]
        elif pc.drag_moment == "relative":
            e = pc.relative_rotation(qv[:, :, -1])
            p_lat += pc.drag_rel * np.einsum("ij,ij->j", e, e)
        self.diss_lat_points += p_lat
        p = float(p_lat.sum())
        if pc.gamma > 0:
            p -= 0.5 * float(np.vdot(self._fr_b[:nb], self._vax_b[:nb] + qv[:, :, 0]))
        en.dissipation += self.dt * p
        self._nb = 0

    def _step_fast(self, n):
        """Step n of the drag model in the body frames' coordinates, in place on views of qpos,
        qvel and the model's frames; returns s0'."""
        pc = self.pc
        j = n - self._dk0
        if j >= self._dlen:
            self._flush()
            self._drive_block(n)
            j = 0
        i = self._nb
        if i == FAST_ROWS:
            self._flush()
            i = 0
        if i == 0:
            self._jb0 = j
        self.rest_now = rest = self._dR[j]
        h, phi = self._h, pc.phi
        if phi is not self._phi:
            self._phi, self._dphi = phi, (phi[1:], phi[:-1])
        np.add(phi, h, out=self._th_b[i])
        # re-aim the body frames at the drag heading theta + omega dt/2 (a frame frozen at the step's
        # start lags the rotation by omega dt: docs/chains-free-path.md); coordinates turn by -delta
        nd = self._nd                                      # -delta = -(h + omega dt/2)
        np.multiply(self._om, -0.5 * self.dt, out=nd)
        nd -= h
        h += nd
        phi -= nd
        np.multiply(phi, 0.5, out=self._hp)
        np.exp(self._arg, out=self._ez)                    # exp(-i delta) | exp(i phi/2)
        rot = self._rot
        self._zq *= rot
        zv = self._zv
        zv *= rot
        qw, qz = self._quat_wz
        qw[:], qz[:] = self._half
        sl = np.subtract(*self._dphi, out=self._jb)
        l0, l1 = self._ls
        np.subtract(rest, sl, out=l0)
        l1[:] = l0
        if n in self.force_steps:
            c, s = np.cos(phi), np.sin(phi)
            self._v_old = np.stack([c * zv.real - s * zv.imag, s * zv.real + c * zv.imag], axis=1)
        self._vax_b[i] = self._vax
        t_a = _time.perf_counter()
        mujoco.mj_step(pc.model, pc.data)
        self.mj_step_time += _time.perf_counter() - t_a
        V = pc.V
        self._qv_b[i] = V
        if pc.gamma > 0:
            if self._fr is None:
                self._fr = self._friction_rows()
            self._fr_b[i] = pc.data.efc_force[self._fr]
        self._nb = i + 1
        h0 = float(h[0])
        return math.cos(h0) * float(V[0, 0]) + math.sin(h0) * float(V[0, 1])

    def _step_generic(self, n):
        """Step n through world link variables: the drag model re-aimed by PlaneChain.aim, the
        contact model with its body frames fixed; returns s0'."""
        pc, dt = self.pc, self.dt
        th, cx, cy, vx, vy, om = pc.state()
        rest = self._drive(n, th)
        if pc.drag:
            pc.aim(th, cx, cy, vx, vy, om, th + (0.5 * dt) * om)
        pc.rest_angles_set(rest)
        if n in self.force_steps:
            self._v_old, self._th_start = np.stack([vx, vy], axis=1), th
        v_ax_old = pc.V[:, 0].copy()
        t_a = _time.perf_counter()
        mujoco.mj_step(pc.model, pc.data)
        self.mj_step_time += _time.perf_counter() - t_a
        if pc.drag:
            self._dissipate(v_ax_old)
        th, cx, cy, vx, vy, om = pc.state()
        return float(vx[0] * math.cos(th[0]) + vy[0] * math.sin(th[0]))


def simulate(problem, N: int, layout: str = "uniform", friction: str = "drag", c_lat: float = C_LAT,
             dt: float | None = None, t_end: float | None = None, snapshot_times=(), progress: bool = False, *,
             record_dt: float = RECORD_DT, contact_options: dict | None = None, rest_block: int | None = None,
             stall_speed: float = STALL_SPEED, drag_moment: str = "none") -> Trajectory:
    """Simulate the chain of N links on the plane driven by problem.actuation (free path, Section 4).

    Parameters
    ----------
    problem : continuum.problems.FreePathProblem
        Rod, initial path (the chain starts on it at problem.s0_init with its nodes on the curve,
        moving along it at problem.s0dot_init), actuation alpha(s, t), t_end.
    N, layout : number of links and chain layout (multibody.chain.build_chain; default 'uniform',
        MujocoEngine.default_layout).
    friction : 'drag' (default): lateral no-slip as a viscous drag c_lat [N s/m^2] per unit length
        at each link centre, implicit in the step; longitudinal Coulomb friction gamma per unit
        length as the axial slide's frictionloss, exact through noslip. 'contact': literal anisotropic
        Coulomb contact of one tilted skate per link under gravity (contact_options: mu, mu_lat,
        timeconst, solimp, skate_radius, skate_half_length, skate_tilt).
    c_lat : lateral drag per unit length [N s/m^2] (default C_LAT, chosen in docs/chains-free-path.md).
    dt : time step [s] (default default_dt()); t_end : final time [s] (default problem.t_end).
    snapshot_times : times [s] of full snapshots: nodes, f_link [N/m] (the lateral force the step
        applied, per unit length, sign of the continuum f: the environment exerts -f b), tension [N]
        from each link's momentum balance, link angles. A snapshot at t = 0 holds the first step's.
    record_dt : spacing of the time series [s].
    rest_block : steps between exact evaluations of alpha (RestAngles); default REST_DT / dt.
    stall_speed : the run stops as 'stalled' when s0' <= stall_speed [m/s] (default STALL_SPEED, 1e-6:
        the head-first motion (headfirst) has failed; the friction's relaxation in 2 dt makes a stop
        approach s0' = 0 within a few steps rather than cross it).
    drag_moment : 'none' (default: the drag at the link centre only), 'link' (each link's rotation
        also damped by the drag's moment c_lat l^3/12 about its centre, the drag spread along the
        link) or 'relative' (only the rotation relative to the neighbours' mean, c_lat l^3/48); drag
        model only (docs/free-path-limits.md).

    Returns
    -------
    Trajectory: s0 = s0_init + arc length travelled by the tail node (along the tail link), s0_dot,
    head = head node position, slip = max over links of |lateral| / |axial| centre speed, status
    'completed' or 'stalled' (s0' <= stall_speed, head-first motion failed; the partial trajectory
    is kept). params and diagnostics['solver'] hold the solver settings and MuJoCo's version;
    diagnostics: energy balance (E - E0, actuation work W, dissipation D, residual), momentum
    residual of each snapshot, largest joint gap, stall time, cost.

    Raises
    ------
    ParameterError on bad input; SimulationError (with t, step and the partial trajectory) on NaN,
    a link speed beyond SPEED_LIMIT, a joint gap beyond GAP_LIMIT ds or a broken energy balance.
    """
    return prepare(problem, N, layout, friction, c_lat, dt, t_end, snapshot_times, record_dt=record_dt,
                   contact_options=contact_options, rest_block=rest_block, stall_speed=stall_speed,
                   drag_moment=drag_moment).run(progress)


def prepare(problem, N: int, layout: str = "uniform", friction: str = "drag", c_lat: float = C_LAT,
            dt: float | None = None, t_end: float | None = None, snapshot_times=(), *,
            record_dt: float = RECORD_DT, contact_options: dict | None = None, rest_block: int | None = None,
            stall_speed: float = STALL_SPEED, drag_moment: str = "none") -> "_Run":
    """Validate the arguments of simulate(), build the model and put the chain in its initial state.

    Returns the run (a multibody.driver.ChainDriver; friction 'native': the rollout's replay, whose
    run() is the Python loop): run.pc is the PlaneChain (run.pc.model, run.pc.data the compiled MuJoCo
    model in the initial state), run.run(progress) integrates and returns the Trajectory, run.step()
    advances one step. simulate() is prepare(...).run(progress); benchmarks time run.pc's bare
    mj_step against run.run.
    """
    require(getattr(problem, "kind", None) == "free-path", "problem", type(problem).__name__,
            "a continuum.problems.FreePathProblem")
    require(friction in MODELS, "friction", friction, "one of " + ", ".join(FRICTIONS))
    require(isinstance(c_lat, (int, float)) and math.isfinite(c_lat) and c_lat > 0, "c_lat", c_lat,
            "a finite lateral drag per unit length > 0 N s/m^2")
    chain = build_chain(problem.rod, N, layout)
    dt = default_dt(chain, friction) if dt is None else dt
    require(isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0, "dt", dt, "a finite time step > 0 s")
    t_end = problem.t_end if t_end is None else t_end
    require(isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end >= dt, "t_end", t_end,
            f"a finite time >= dt = {dt:g} s")
    require(isinstance(record_dt, (int, float)) and math.isfinite(record_dt) and record_dt > 0, "record_dt",
            record_dt, "> 0 s")
    require(isinstance(stall_speed, (int, float)) and math.isfinite(stall_speed) and stall_speed < problem.s0dot_init,
            "stall_speed", stall_speed, f"a finite speed below s0dot_init = {problem.s0dot_init:g} m/s")
    co = _contact_options(problem.rod, chain, dt, contact_options) if friction != "drag" else None
    # initial state: nodes on the path, centre velocities along the links, then projected onto the
    # rigid joints and the lateral no-slip (what an infinitely stiff drag would do in one step)
    # (chain.placement puts the nodes at xi = s0 + node_s: its chords are shorter than the links by
    # k^2 l^3/24, a gap the joint constraints would close violently in the first step)
    theta0, centre0, vc0, om0, _ = fit_on_path(problem.initial_path, chain.link_lengths, problem.s0_init,
                                               problem.s0dot_init)
    require(drag_moment in DRAG_MOMENTS and (drag_moment == "none" or friction == "drag"), "drag_moment",
            drag_moment, "one of " + ", ".join(DRAG_MOMENTS) + " (other than 'none' only with friction='drag')")
    pc = PlaneChain(chain, dt, friction, c_lat, co, frames=(theta0, centre0), drag_moment=drag_moment)
    params = {"friction": friction, "c_lat": float(c_lat), "contact_options": co, "rest_block": rest_block,
              "N": int(N), "layout": layout, "solver": solver_settings(friction)}
    # the native chain's rolled-out states are replayed through _ReplayRun (multibody.mujoco_native)
    cls = _ReplayRun if friction == "native" else _Run
    run = cls(problem, chain, pc, float(dt), float(t_end), float(record_dt), snapshot_times, rest_block,
              stall_speed, params)
    if drag_moment != "none":
        params["drag_moment"] = drag_moment
    pc.set_state(theta0, centre0, vc0, om0)
    pc.rest_angles_set(run.rest(0))
    pc.data.qvel[:] = _project_velocities(pc, theta0)
    mujoco.mj_forward(pc.model, pc.data)
    if not pc.drag:
        pc.freeze()
    return run


def fit_on_path(path, link_lengths, s0: float, speed: float):
    """Nodes of a chain of rigid links placed on path with the tail node at xi = s0 and every node
    on the curve (chords of the given lengths: the nodes' arc coordinates exceed s0 + node_s by
    about k^2 l^3 / 24 per link), moving along the path at `speed` before the no-slip projection.

    Returns theta (N,), centre (N, 2), vc (N, 2), omega (N,), xi (N+1,)."""
    l = np.asarray(link_lengths, dtype=float)
    xi = np.empty(len(l) + 1)
    xi[0] = s0
    P = [np.asarray(path.point(np.array([s0]))[0], dtype=float)]
    for i, li in enumerate(l):
        x = xi[i] + li
        for _ in range(30):       # Newton on |P(x) - P_i| = l_i; the chord grows with x at rate cos
            q = path.point(np.array([x]))[0]
            d = q - P[i]
            r = math.hypot(d[0], d[1])
            T = path.tangent(np.array([x]))[0]
            dr = float(np.dot(d, T)) / r
            step = (r - li) / dr
            x -= step
            if abs(step) < 1e-14 * max(1.0, abs(x)):
                break
        xi[i + 1] = x
        P.append(np.asarray(path.point(np.array([x]))[0], dtype=float))
    P = np.array(P)
    T = path.tangent(xi)
    d = np.diff(P, axis=0)
    theta = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    u = speed * T
    vc = 0.5 * (u[:-1] + u[1:])
    du = np.diff(u, axis=0)
    omega = (d[:, 0] * du[:, 1] - d[:, 1] * du[:, 0]) / np.einsum("ij,ij->i", d, d)
    return theta, 0.5 * (P[:-1] + P[1:]), vc, omega, xi



def _project_velocities(pc: PlaneChain, theta):
    """qvel projected in the mass metric onto: rigid joints, zero lateral speed at every link centre
    (drag) or skate (contact), no vertical motion ('contact')."""
    m, d = pc.model, pc.data
    nv = m.nv
    qv = d.qvel.copy()
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, M)
    VX, VY, W = pc.velocity_matrix()
    s, c = np.sin(theta), np.cos(theta)
    hl = 0.5 * pc.l
    rows = [-s[:, None] * VX + c[:, None] * VY,
            VX[:-1] - (hl[:-1] * s[:-1])[:, None] * W[:-1] - VX[1:] - (hl[1:] * s[1:])[:, None] * W[1:],
            VY[:-1] + (hl[:-1] * c[:-1])[:, None] * W[:-1] - VY[1:] + (hl[1:] * c[1:])[:, None] * W[1:]]
    if not pc.drag:
        Z = np.zeros((pc.N, nv))
        Z[np.arange(pc.N), pc.vz] = 1.0
        rows.append(Z)
    A = np.vstack(rows)
    MiAt = np.linalg.solve(M, A.T)
    lam = np.linalg.lstsq(A @ MiAt, A @ qv, rcond=None)[0]
    return qv - MiAt @ lam


# ----------------------------------------------------------------------------------------------
# the engine contract (multibody.engine)
# ----------------------------------------------------------------------------------------------
from dataclasses import dataclass as _dataclass  # noqa: E402

from .engine import Diagnostics as _Diagnostics, Engine as _Engine  # noqa: E402


@_dataclass(frozen=True)
class MujocoOptions:
    """Settings of the MuJoCo plane chain (prepare()'s keywords; simulate()'s docstring).

    friction : 'drag' (lateral no-slip as an implicit viscous drag, axial Coulomb friction as
    frictionloss with noslip; default) or 'contact' (literal anisotropic Coulomb contact of one
    skate per link); c_lat : lateral drag per unit length [N s/m^2]; record_dt : spacing of the time
    series [s]; contact_options : mapping for friction='contact' (mu, mu_lat, timeconst, solimp,
    skate_radius, skate_half_length, skate_tilt); rest_block : steps between exact evaluations of
    alpha; stall_speed [m/s]; drag_moment : 'none', 'link' or 'relative': the drag's moment about
    the link centre (simulate(); drag model; docs/free-path-limits.md)."""

    friction: str = "drag"
    c_lat: float = C_LAT
    record_dt: float = RECORD_DT
    contact_options: object = None
    rest_block: int | None = None
    stall_speed: float = STALL_SPEED
    drag_moment: str = "none"

    def __post_init__(self):
        require(self.friction in FRICTIONS, "friction", self.friction, "one of " + ", ".join(FRICTIONS))
        require(isinstance(self.c_lat, (int, float)) and math.isfinite(self.c_lat) and self.c_lat > 0, "c_lat",
                self.c_lat, "a finite lateral drag per unit length > 0 N s/m^2")
        require(self.drag_moment in DRAG_MOMENTS and (self.drag_moment == "none" or self.friction == "drag"),
                "drag_moment", self.drag_moment, "one of " + ", ".join(DRAG_MOMENTS) + " (with friction='drag')")


# the stated limit of the time step: the tail travels at most DT_TRAVEL x L per step at the launch
# speed. The implicit springs and drag do not limit dt; the joint constraints do: the serpentine-bend
# chain came apart at dt = 0.1 s for N = 16, 64 and 128 alike (joint gap > 0.05 ds), the turn at
# 0.5-1 s (docs/chains-free-path.md, "time-step limit"); 0.005 L/V is 0.065 s on the serpentines.
DT_TRAVEL = 0.005


class MujocoEngine(_Engine):
    """MuJoCo chain on a plane with anisotropic friction: the free-path problems of Section 4.

    default_layout 'uniform': the layout the free-path studies converge best with. On the serpentine
    (c_lat = 1e5) the uniform chain at N = 64 stalls near the tail-free continuum and its s0 is
    within a few per cent of it, where the end-corrected chain (whose 1.5 EJ/ds end joints are a
    quadrature for the channel's ends, not for a free end with a slipping tail layer) stalls much
    earlier and is ten times further off; serpentine-bend's s0 error is smaller too (measured in
    docs/chains-free-path.md, "Layout")."""

    name = "mujoco"
    kinds = ("free-path",)
    default_layout = "uniform"
    Options = MujocoOptions
    dt_limit_reason = (f"the tail may travel at most {DT_TRAVEL:g} L per step at the launch speed: beyond "
                       "that the joint constraints let the chain come apart (measured: serpentine-bend at "
                       "dt = 0.1 s for N = 16..128; multibody.mujoco_plane.DT_TRAVEL)")

    def versions(self) -> dict:
        return {"mujoco": mujoco.__version__}

    def stable_dt(self, problem, settings, options) -> float:
        speed = max(abs(float(problem.s0dot_init)), 1e-2)
        return DT_TRAVEL * problem.rod.L / speed

    def default_dt(self, problem, settings, options) -> float:
        return default_dt(build_chain(problem.rod, settings.N, settings.layout), options.friction)

    def floor_probes(self, options) -> list:
        if options.friction == "drag":
            return [("c_lat", {"c_lat": 10.0 * float(options.c_lat)})]
        return []

    def prepare(self, problem, settings, options):
        kw = {f: getattr(options, f) for f in options.__dataclass_fields__}
        run = prepare(problem, settings.N, settings.layout, dt=settings.dt, t_end=settings.t_end,
                      snapshot_times=settings.snapshot_times, **kw)
        return _ProgressRun(run, settings.progress)

    def diagnostics(self, trajectory) -> _Diagnostics:
        d = dict(trajectory.diagnostics or {})
        # the driver's names (ChainDriver), else the native replay's (_ReplayRun)
        return _Diagnostics(energy_balance=float(d.get("energy_balance", d.get("energy_residual_rel", math.nan))),
                            max_joint_gap=float(d.get("max_joint_gap", d.get("max_joint_gap_m", math.nan))),
                            wall_seconds=float(d.get("wall_seconds", d.get("wall_time_s", math.nan))),
                            steps=int(d.get("steps", 0)),
                            stall_time=d.get("stall_time"), extra=d)


class _ProgressRun:
    def __init__(self, run, progress):
        self.inner, self.progress = run, progress

    def run(self):
        return self.inner.run(self.progress)
