"""The N-link chain on a plane without lateral slip (the free-path problem, Section 4), in MuJoCo.

simulate() drives the chain of multibody.chain by the continuum alpha(s, t) and returns a
multibody.record.Trajectory. Lateral no-slip is a stiff viscous drag treated implicitly, or, with
friction='contact', literal anisotropic Coulomb contact under gravity. SI units throughout.
"""
from __future__ import annotations

import math
import sys
import time as _time

import numpy as np
import mujoco

from ..continuum.rod import G_ACCEL, require
from .chain import build_chain
from .record import Snapshot, SimulationError, Trajectory

FRICTIONS = ("drag", "contact")
STRUCTURES = ("links", "serial")
TAIL_TREATMENTS = (None, "tail-pair", "tail-stiff", "tail-skid")

C_LAT = 1e5            # N s/m^2, default lateral drag per unit length (see docs/chains-free-path.md)
V_EPS = 1e-3           # m/s, velocity scale of the regularised Coulomb friction gamma tanh(v/V_EPS)
DT = 1e-3              # s, the largest default time step (default_dt)
RECORD_DT = 0.01       # s, default spacing of the recorded time series
REST_DT = 0.04         # s, default spacing of the exact evaluations of alpha (RestAngles)
SPEED_LIMIT = 100.0    # a link faster than SPEED_LIMIT * max(s0dot_init, 1 m/s) is a blow-up
GAP_LIMIT = 0.05       # a joint gap larger than GAP_LIMIT * ds is a blow-up ('links' structure)
ENERGY_LIMIT = 0.2     # |E - E0 - W + D| beyond ENERGY_LIMIT x (energy scale, _Run.run) is a blow-up (drag)

_HINGE, _SLIDE = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE


class PlaneChain:
    """One compiled MuJoCo model of the chain on the plane, and its state in link variables.

    Link variables: theta (N,) link angles [rad], centre (N, 2) link centres [m], velocities vx, vy
    (N,) of the centres [m/s], omega (N,) [rad/s]. Link i runs from node i (s = node_s[i]) to node
    i+1; its left normal is b_i = (-sin theta_i, cos theta_i).

    structure 'links' (default): one body per link with, in this order, a slide along the body
    frame's x, a slide along its y (and a vertical slide for friction='contact'), a hinge about z,
    all at the link centre. The body frame's angle phi_i (body_quat) is re-aimed before every step
    at the link's drag heading, so that the two slides are the link's axial and lateral motions:
    the lateral drag is plain dof damping (implicit in the step, diagonal and cheap), the axial
    friction's slope too. theta = phi + hinge angle; centre = body_pos + R(phi) (q_x, q_y). Links
    are joined by site <connect> constraints; bending by fixed tendons theta_{j+1} - theta_j with
    stiffness c_j and springlength = rest angle - (phi_{j+1} - phi_j). Drag points off the link
    centre (tail treatments) are fixed tendons (lateral slide + x hinge) with damping.
    structure 'serial': a kinematic tree rooted at the tail node, hinge angles relative (theta =
    cumsum), bending by hinge stiffness with qpos_spring, the drag by site actuators with an affine
    velocity bias. Kept for the measurements of docs/chains-free-path.md.
    """

    def __init__(self, chain, dt: float, friction: str = "drag", c_lat: float = C_LAT,
                 structure: str = "links", integrator: str | None = None, drag_points=None,
                 v_eps: float = V_EPS, contact_opts: dict | None = None):
        self.chain, self.N, self.dt = chain, chain.N, float(dt)
        self.friction, self.structure, self.c_lat, self.v_eps = friction, structure, float(c_lat), float(v_eps)
        if integrator is None:
            integrator = "discrete" if structure == "links" else "implicitfast"
        self.integrator = integrator
        self.l = chain.link_lengths.astype(float)
        self.m = chain.link_mass.astype(float)
        self.I = chain.link_inertia.astype(float)
        self.gamma = chain.rod.gamma
        self.joint_c = chain.joint_stiffness.astype(float)
        # drag points: link index, offset from the link centre along the link [m], coefficient [N s/m]
        if drag_points is None:
            drag_points = [(i, 0.0, self.c_lat * li) for i, li in enumerate(self.l)]
        self.drag_link = np.array([p[0] for p in drag_points], dtype=int)
        self.drag_x = np.array([p[1] for p in drag_points], dtype=float)
        self.drag_c = np.array([p[2] for p in drag_points], dtype=float)
        self.centred = (len(self.drag_link) == self.N and not np.any(self.drag_x)
                        and np.array_equal(self.drag_link, np.arange(self.N)))
        self.contact_opts = dict(contact_opts or {})
        self.links = structure == "links"
        self.drag = friction == "drag"
        self.model = self._compile()
        self.data = mujoco.MjData(self.model)
        self._index()

    # ---- model ----------------------------------------------------------------------------
    def _compile(self):
        ch, N, l = self.chain, self.N, self.l
        contact = self.friction == "contact"
        spec = mujoco.MjSpec()
        spec.modelname = "activerod-plane"
        spec.compiler.degree = False          # angles in radians (rest angles, springref)
        opt = spec.option
        opt.timestep = self.dt
        opt.integrator = getattr(mujoco.mjtIntegrator, "mjINT_" + self.integrator.upper())
        opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET   # a blow-up must stop, not reset
        if contact:
            opt.gravity = [0.0, 0.0, -G_ACCEL]
            opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        else:
            opt.gravity = [0.0, 0.0, 0.0]
            opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
        sc = ch.link_centre_s
        parent = spec.worldbody
        if contact:
            spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1],
                                    contype=0, conaffinity=0)
        for i in range(N):
            if self.links:
                b = spec.worldbody.add_body(name=f"link{i}", pos=[sc[i], 0.0, 0.0])
                b.add_joint(name=f"x{i}", type=_SLIDE, axis=[1, 0, 0])
                b.add_joint(name=f"y{i}", type=_SLIDE, axis=[0, 1, 0])
                if contact:
                    b.add_joint(name=f"z{i}", type=_SLIDE, axis=[0, 0, 1])
                b.add_joint(name=f"th{i}", type=_HINGE, axis=[0, 0, 1])
                origin = 0.0                     # body frame at the link centre
            else:
                b = parent.add_body(name=f"link{i}", pos=[0.0 if i == 0 else l[i - 1], 0.0, 0.0])
                if i == 0:
                    b.add_joint(name="x0", type=_SLIDE, axis=[1, 0, 0])
                    b.add_joint(name="y0", type=_SLIDE, axis=[0, 1, 0])
                    b.add_joint(name="th0", type=_HINGE, axis=[0, 0, 1])
                else:
                    b.add_joint(name=f"th{i}", type=_HINGE, axis=[0, 0, 1],
                                stiffness=[float(ch.joint_stiffness[i - 1]), 0.0, 0.0])
                origin = 0.5 * l[i]              # body frame at the link's tail node
                parent = b
            b.explicitinertial = True
            b.mass = float(self.m[i])
            b.ipos = [origin, 0.0, 0.0]
            Ii = max(float(self.I[i]), 1e-12)
            b.inertia = [Ii, Ii, Ii]
            b.add_site(name=f"tail{i}", pos=[origin - 0.5 * l[i], 0.0, 0.0])
            b.add_site(name=f"head{i}", pos=[origin + 0.5 * l[i], 0.0, 0.0])
            if not self.links:
                b.add_site(name=f"ax{i}", pos=[origin, 0.0, 0.0])
            if contact:
                self._add_skate(b, i, origin)
        if self.links:
            for j in range(N - 1):
                e = spec.add_equality(type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_SITE,
                                      name1=f"head{j}", name2=f"tail{j + 1}")
                e.solref = [2 * self.dt, 1.0]
                e.solimp = [0.9999, 0.9999, 0.001, 0.5, 2.0]
                t = spec.add_tendon(name=f"bend{j}", stiffness=[float(ch.joint_stiffness[j]), 0.0, 0.0],
                                    springlength=[0.0, 0.0])
                t.wrap_joint(f"th{j + 1}", 1.0)
                t.wrap_joint(f"th{j}", -1.0)
            if self.drag and not self.centred:
                # lateral speed of a point x along the link: q_y' + x h' (the hinge angle stays
                # within omega dt/2 of zero between re-aimings)
                for k, (i, x, c) in enumerate(zip(self.drag_link, self.drag_x, self.drag_c)):
                    t = spec.add_tendon(name=f"drag{k}", damping=[float(c), 0.0, 0.0])
                    t.wrap_joint(f"y{i}", 1.0)
                    if x:
                        t.wrap_joint(f"th{i}", float(x))
        if contact:
            co = self.contact_opts
            for i in range(N):
                spec.add_pair(name=f"pair{i}", geomname1=f"skate{i}", geomname2="ground", condim=3,
                              # MuJoCo clamps friction to mjMINMU = 1e-5: a frictionless rod
                              # (gamma = 0, the turn case) slides with that residual friction
                              friction=[max(co["mu"], 1e-5), co["mu_lat"], 0.0, 0.0, 0.0],
                              solref=[co["timeconst"], 1.0], solimp=list(co["solimp"]))
        elif not self.links:
            for k, (i, x) in enumerate(zip(self.drag_link, self.drag_x)):
                spec.body(f"link{i}").add_site(name=f"drag{k}", pos=[0.5 * l[i] + x, 0.0, 0.0])
            # lateral no-slip: force -c (b . v_site) b, implicit through the affine velocity bias
            for k, c in enumerate(self.drag_c):
                a = spec.add_actuator(name=f"lat{k}", target=f"drag{k}", trntype=mujoco.mjtTrn.mjTRN_SITE,
                                      gear=[0, 1, 0, 0, 0, 0], biastype=mujoco.mjtBias.mjBIAS_AFFINE)
                a.gainprm[0] = 0.0
                a.biasprm[2] = -float(c)
            # longitudinal Coulomb friction, linearised about the current speed each step
            for i in range(N):
                a = spec.add_actuator(name=f"axial{i}", target=f"ax{i}", trntype=mujoco.mjtTrn.mjTRN_SITE,
                                      gear=[1, 0, 0, 0, 0, 0], biastype=mujoco.mjtBias.mjBIAS_AFFINE)
                a.gainprm[0] = 0.0
        self.spec = spec
        return spec.compile()

    def _add_skate(self, body, i, origin):
        co = self.contact_opts
        r, h, tilt = co["skate_radius"], co["skate_half_length"], co["skate_tilt"]
        # a mini capsule along the link axis, tilted up by `tilt` so that only its rear cap touches
        # the plane, below the link centre: one contact per link, first friction axis along the link
        cx = origin + h * math.cos(tilt)
        cz = h * math.sin(tilt)
        quat = np.zeros(4)
        mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 1.0, 0.0]), math.pi / 2 - tilt)
        body.add_geom(name=f"skate{i}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[r, h, 0],
                      pos=[cx, 0.0, cz], quat=quat.tolist(), contype=0, conaffinity=0, mass=0.0,
                      density=0.0)
        body.pos = [body.pos[0], body.pos[1], r]

    def _index(self):
        m, N = self.model, self.N
        jid = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        qadr = lambda name: int(m.jnt_qposadr[jid(name)])
        vadr = lambda name: int(m.jnt_dofadr[jid(name)])
        self.qth = np.array([qadr(f"th{i}") for i in range(N)])
        self.vth = np.array([vadr(f"th{i}") for i in range(N)])
        self.body = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{i}") for i in range(N)])
        if self.links:
            self.k = 4 if self.friction == "contact" else 3
            # one body per link, its joints contiguous: (N, k) views of qpos, qvel, qfrc_applied
            assert np.array_equal(self.qth, np.arange(N) * self.k + self.k - 1)
            assert np.array_equal(self.vth, np.arange(N) * self.k + self.k - 1)
            self.Q = self.data.qpos.reshape(N, self.k)
            self.V = self.data.qvel.reshape(N, self.k)
            self.QF = self.data.qfrc_applied.reshape(N, self.k)
            self.p0 = self.model.body_pos[self.body, :2].copy()       # (N, 2) body origins
            self._p0x, self._p0y = self.p0[:, 0].copy(), self.p0[:, 1].copy()
            self.phi = np.zeros(N)                                     # body frame angles
            self._cphi, self._sphi = np.ones(N), np.zeros(N)
            b0 = int(self.body[0])
            assert np.array_equal(self.body, np.arange(b0, b0 + N))
            self._quat = self.model.body_quat[b0:b0 + N]              # a view: bodies are contiguous
            self.model.body_simple[self.body] = 0      # the body frames turn: no shortcuts
            self.vx_dof = np.arange(N) * self.k
            self.vy_dof = self.vx_dof + 1
            self.vz = self.vx_dof + 2 if self.k == 4 else None
            self._lengthspring = self.model.tendon_lengthspring[: N - 1]   # the bending tendons, a view
            if self.drag:
                if self.centred:
                    m.dof_damping[self.vy_dof] = self.drag_c
        else:
            self.ax_act = np.arange(len(self.drag_c), len(self.drag_c) + N) if self.drag else None
            sid = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
            if self.drag:
                self.drag_site = np.array([sid(f"drag{k}") for k in range(len(self.drag_c))], dtype=int)
                self.ax_site = np.array([sid(f"ax{i}") for i in range(N)], dtype=int)
                # the drag frames turn each step (site_quat): MuJoCo must not take them as the body frame
                m.site_sameframe[self.drag_site] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
                m.site_sameframe[self.ax_site] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE

    # ---- state in link variables ---------------------------------------------------------------
    def state(self):
        """theta, cx, cy, vx, vy, omega (copies) of the current data."""
        d = self.data
        if self.links:
            Q, V, phi = self.Q, self.V, self.phi
            c, s = self._cphi, self._sphi
            th = phi + Q[:, -1]
            cx = self._p0x + c * Q[:, 0] - s * Q[:, 1]
            cy = self._p0y + s * Q[:, 0] + c * Q[:, 1]
            vx = c * V[:, 0] - s * V[:, 1]
            vy = s * V[:, 0] + c * V[:, 1]
            return th, cx, cy, vx, vy, V[:, -1].copy()
        th, centre, vc, om = self._serial_state(d.qpos, d.qvel, None)
        return th, centre[:, 0], centre[:, 1], vc[:, 0].copy(), vc[:, 1].copy(), om

    def link_state(self):
        """theta, centre (N, 2), vc (N, 2), omega."""
        th, cx, cy, vx, vy, om = self.state()
        return th, np.stack([cx, cy], axis=1), np.stack([vx, vy], axis=1), om

    def _serial_state(self, qpos, qvel, theta_for_velocity):
        l = self.l
        theta = np.cumsum(qpos[self.qth])
        omega = np.cumsum(qvel[self.vth])
        th_v = theta if theta_for_velocity is None else theta_for_velocity
        t = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        tv = np.stack([np.cos(th_v), np.sin(th_v)], axis=1)
        bv = np.stack([-tv[:, 1], tv[:, 0]], axis=1)
        nodes = np.vstack([[qpos[0], qpos[1]], np.array([qpos[0], qpos[1]]) + np.cumsum(l[:, None] * t, axis=0)])
        centre = 0.5 * (nodes[:-1] + nodes[1:])
        du = (omega * l)[:, None] * bv
        u = np.vstack([[qvel[0], qvel[1]], np.array([qvel[0], qvel[1]]) + np.cumsum(du, axis=0)])
        vc = u[:-1] + 0.5 * du
        return theta, centre, vc, omega

    def aim(self, th, cx, cy, vx, vy, om, phi, c=None, s=None):
        """'links': turn the body frames to the angles phi (c, s: their cosines and sines if known),
        rewriting the coordinates of the same state (theta, centres, velocities) in them."""
        Q, V = self.Q, self.V
        if c is None:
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
        self.phi = phi
        self._cphi, self._sphi = c, s

    def set_state(self, theta, centre, vc, omega):
        """Write link variables into the data (body frames along the links) and run mj_forward."""
        d = self.data
        d.qpos[:] = 0.0
        d.qvel[:] = 0.0
        theta = np.asarray(theta, dtype=float)
        if self.links:
            self.aim(theta, centre[:, 0], centre[:, 1], vc[:, 0], vc[:, 1], np.asarray(omega, float), theta)
        else:
            t0 = np.array([math.cos(theta[0]), math.sin(theta[0])])
            b0 = np.array([-t0[1], t0[0]])
            tail = centre[0] - 0.5 * self.l[0] * t0
            u0 = vc[0] - 0.5 * self.l[0] * omega[0] * b0
            d.qpos[0], d.qpos[1] = tail
            d.qpos[self.qth] = np.concatenate([[theta[0]], np.diff(theta)])
            d.qvel[0], d.qvel[1] = u0
            d.qvel[self.vth] = np.concatenate([[omega[0]], np.diff(omega)])
        mujoco.mj_forward(self.model, self.data)

    def nodes(self, theta, centre):
        """(N+1, 2) node positions: link tails and the head of the last link."""
        t = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        tails = centre - 0.5 * self.l[:, None] * t
        return np.vstack([tails, centre[-1] + 0.5 * self.l[-1] * t[-1]])

    def rest_angles_set(self, rest):
        if self.links:
            phi = self.phi
            sl = rest - (phi[1:] - phi[:-1])
            ls = self._lengthspring
            ls[:, 0] = sl
            ls[:, 1] = sl
        else:
            self.model.qpos_spring[self.qth[1:]] = rest

    def velocity_at(self, theta, qvel):
        """Centre velocities and omega from qvel with the link frames of angles theta ('serial':
        the step applies the tree's Jacobian at the configuration at its start)."""
        if self.links:
            V = qvel.reshape(self.N, self.k)
            c, s = np.cos(self.phi), np.sin(self.phi)
            return np.stack([c * V[:, 0] - s * V[:, 1], s * V[:, 0] + c * V[:, 1]], axis=1), V[:, -1].copy()
        l = self.l
        omega = np.cumsum(qvel[self.vth])
        b = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
        du = (omega * l)[:, None] * b
        u0 = np.array([qvel[0], qvel[1]])
        u = np.vstack([u0, u0 + np.cumsum(du, axis=0)])
        return u[:-1] + 0.5 * du, omega

    def velocity_matrix(self, theta):
        """Linear maps qvel -> (centre velocities (N, 2), omega (N,)) at link angles theta, as dense
        matrices (for the initial projection)."""
        nv = self.model.nv
        VX = np.zeros((self.N, nv))
        VY = np.zeros((self.N, nv))
        W = np.zeros((self.N, nv))
        e = np.zeros(nv)
        for k in range(nv):
            e[:] = 0.0
            e[k] = 1.0
            vc, om = self.velocity_at(theta, e)
            VX[:, k], VY[:, k], W[:, k] = vc[:, 0], vc[:, 1], om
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

    def _exact(self, t):
        return self.act.alpha(self.s, t) * self.lt, self.act.alpha_t(self.s, t) * self.lt

    def __call__(self, n: int, t_offset: float = 0.0) -> np.ndarray:
        """Rest angles at time n dt + t_offset."""
        if self.block == 1 or t_offset:
            return self.act.alpha(self.s, n * self.dt + t_offset) * self.lt
        k0 = (n // self.block) * self.block
        if k0 != self._k0:
            h = self.block * self.dt
            a0, at0 = self._exact(k0 * self.dt) if self._k0 is None or k0 != self._k1 else (self._a1, self._at1)
            a1, at1 = self._exact((k0 + self.block) * self.dt)
            tau = np.arange(self.block + 1) / self.block
            h00 = 2 * tau ** 3 - 3 * tau ** 2 + 1
            h10 = tau ** 3 - 2 * tau ** 2 + tau
            h01 = -2 * tau ** 3 + 3 * tau ** 2
            h11 = tau ** 3 - tau ** 2
            self._table = (np.outer(h00, a0) + np.outer(h10 * h, at0) + np.outer(h01, a1) + np.outer(h11 * h, at1))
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


def _drag_points(chain, c_lat, tail_treatment, tail_options):
    """(link, offset from the link centre along the link [m], coefficient [N s/m]) of every lateral
    drag point, for the tail treatments of simulate()."""
    l = chain.link_lengths.astype(float)
    pts = [(i, 0.0, c_lat * li) for i, li in enumerate(l)]
    opt = {"factor": 100.0, "length": 0.05}
    for k in (tail_options or {}):
        require(k in opt, "tail_options", k, "one of " + ", ".join(opt))
    opt.update(tail_options or {})
    if tail_treatment == "tail-pair":
        # the tail link's drag split onto its two ends: a free tail link can then carry a couple
        pts[0] = (0, -0.5 * l[0], 0.5 * c_lat * l[0])
        pts.insert(1, (0, 0.5 * l[0], 0.5 * c_lat * l[0]))
    elif tail_treatment == "tail-stiff":
        require(opt["factor"] > 0, "tail_options['factor']", opt["factor"], "> 0")
        edge = opt["length"]
        pts = [(i, x, c * (opt["factor"] if chain.link_centre_s[i] < edge else 1.0)) for i, x, c in pts]
    elif tail_treatment == "tail-skid":
        require(opt["length"] > 0, "tail_options['length']", opt["length"], "> 0 m")
        # a skid on a rigid massless arm behind the tail, on the tail link's axis
        pts.insert(0, (0, -0.5 * l[0] - opt["length"], c_lat * l[0]))
    return pts, opt


def default_dt(chain) -> float:
    """DT halved until it is below the joint springs' explicit limit chain.stable_dt(): past that
    limit the 'discrete' integrator's iterative M + h^2 K solve stops converging (MuJoCo warns
    mjWARN_INERTIA at every step), although the step stays stable."""
    dt = DT
    while dt > chain.stable_dt():
        dt *= 0.5
    return dt


class _Run:
    """State and records of one simulation; trajectory() builds the record at any point."""

    def __init__(self, problem, chain, pc: PlaneChain, dt, t_end, record_dt, snapshot_times, v_eps, rest_block,
                 params):
        self.problem, self.chain, self.pc, self.dt = problem, chain, pc, dt
        self.t_end, self.v_eps, self.params = t_end, v_eps, params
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
        # the discrete integrator evaluates the springs at the end of the step, implicitfast at its start
        self.rest_offset = 0 if pc.integrator == "discrete" else -1
        self.times, self.s0s, self.s0ds, self.heads, self.slips = [], [], [], [], []
        self.en = {"t": [], "E": [], "W": [], "D": []}
        self.snapshots, self.balance = [], []
        self.gap_max = 0.0
        self.step = 0
        self.stall_speed = 0.0
        self.diss_lat_points = np.zeros(0)
        self.energy_scale = 0.0
        self.drag_heading = "mid"
        self.mj_step_time = None
        self.diss_lat_weight = 1.0     # the fast loop accumulates v_lat^2: weight c
        self.t_slow = None       # first time s0' < v_eps: the chain is stuck, up to the friction's creep

    # ---- helpers ----
    def energy(self, theta, vc, omega, rest):
        pc = self.pc
        ke = 0.5 * float(np.dot(pc.m, np.einsum("ij,ij->i", vc, vc)) + np.dot(pc.I, omega * omega))
        dth = np.diff(theta) - rest
        return ke + 0.5 * float(np.dot(pc.joint_c, dth * dth))

    def record(self, t, theta, centre, vc, omega, rest, work, diss, slip=None):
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
        self.en["t"].append(t)
        self.en["E"].append(self.energy(theta, vc, omega, rest) - self.E0)
        self.en["W"].append(work)
        self.en["D"].append(diss)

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
            # relative to max(int |dW| + D + E_kin(0), (1/2) sum c_j rest_j^2)
            "energy_residual_rel": float(np.max(np.abs(resid)) / self.energy_scale) if self.energy_scale > 0 else 0.0,
            "momentum_residual_N": [float(b) for b in self.balance],
            "max_joint_gap_m": self.gap_max,
            "lateral_dissipation_J": (self.diss_lat_points * self.dt * self.diss_lat_weight).tolist(),
            "drag_points": {"link": self.pc.drag_link.tolist(), "offset_m": self.pc.drag_x.tolist(),
                            "c_N_s_per_m": self.pc.drag_c.tolist()},
            "t_s0dot_below_v_eps": self.t_slow,
            "steps": self.step, "wall_time_s": wall,
            "steps_per_s": self.step / wall if wall > 0 else float("nan"),
            # time inside mujoco.mj_step (default model only): the bare engine rate of this run
            "mj_step_s": self.mj_step_time,
            "mujoco": mujoco.__version__,
            "mujoco_warnings": {mujoco.mjtWarning(i).name: int(w.number)
                                for i, w in enumerate(self.pc.data.warning) if w.number},
        }
        return Trajectory(engine="mujoco", links=self.chain.N, layout=self.chain.layout, dt=self.dt,
                          params=self.params, time=np.asarray(self.times), s0=np.asarray(self.s0s),
                          s0_dot=np.asarray(self.s0ds), snapshots=list(self.snapshots), diagnostics=diag,
                          head=np.asarray(self.heads).reshape(-1, 2), slip=np.asarray(self.slips),
                          status=status, message=message)

    def fail(self, msg, t, wall):
        partial = self.trajectory("failed", msg, wall)
        raise SimulationError(msg, t=t, step=self.step, partial=partial)

    # ---- the loop ----
    def run(self, progress: bool):
        problem, chain, pc, dt = self.problem, self.chain, self.pc, self.dt
        model, data = pc.model, pc.data
        N, l, v_eps = chain.N, pc.l, self.v_eps
        dl, dx, dc = pc.drag_link, pc.drag_x, pc.drag_c
        centred, drag, links = pc.centred, pc.drag, pc.links
        gl = pc.gamma * l
        gl_eps = gl / v_eps
        cj = pc.joint_c
        speed_cap = SPEED_LIMIT * max(problem.s0dot_init, 1.0)
        gap_cap = GAP_LIMIT * chain.ds_min
        mid = self.drag_heading == "mid"
        if not links:
            site_quat = model.site_quat
            drag_site, ax_site, ax_act = pc.drag_site, pc.ax_site, pc.ax_act

        th, cx, cy, vx, vy, om = pc.state()
        rest = self.rest(0)
        self.s0 = float(problem.s0_init)
        self.s0dot = float(vx[0] * math.cos(th[0]) + vy[0] * math.sin(th[0]))
        vc = np.stack([vx, vy], axis=1)
        self.E0 = self.energy(th, vc, om, rest)
        self.Ek0 = 0.5 * float(np.dot(pc.m, vx * vx + vy * vy) + np.dot(pc.I, om * om))
        work = diss = work_abs = 0.0
        self.record(0.0, th, np.stack([cx, cy], axis=1), vc, om, rest, work, diss)
        bar = None
        if progress and sys.stderr.isatty():
            from tqdm import tqdm
            bar = tqdm(total=self.nsteps, unit="step", desc=f"MuJoCo chain N={N}", leave=False)
        status, message = "completed", ""
        wall0 = _time.perf_counter()
        rem = c_ax = F_ax = v_lat = None
        diss_lat_pts = self.diss_lat_points = np.zeros(len(dc))   # time integral / dt, per drag point
        if links and drag:
            status, message = self._loop_links_drag(rest, work, diss, work_abs, wall0, bar)
            if bar is not None:
                bar.close()
            return self.trajectory(status, message, _time.perf_counter() - wall0)
        for n in range(1, self.nsteps + 1):
            self.step = n
            t_new = n * dt
            rest_new = self.rest(n + self.rest_offset)
            # elastic energy the drive adds by moving the rest angles at fixed shape
            # U(theta_n, r_n+1) - U(theta_n, r_n) = sum c (r_n - r_n+1)(dtheta - (r_n + r_n+1)/2)
            dw = float(np.dot(cj * (rest - rest_new), (th[1:] - th[:-1]) - 0.5 * (rest + rest_new)))
            work += dw
            work_abs += abs(dw)
            rest = rest_new
            # the drag acts along the link frame at mid-step, theta + omega dt/2: a frame frozen at
            # the step's start lags the rotation by omega dt (docs/chains-free-path.md)
            th_d = th + (0.5 * dt) * om if (drag and mid) else th
            c_, s_ = np.cos(th_d), np.sin(th_d)
            if links:            # (with friction='contact': links + drag runs _loop_links_drag)
                pc.rest_angles_set(rest)
            else:
                model.qpos_spring[pc.qth[1:]] = rest
                if drag and mid:
                    half = (0.25 * dt) * om
                    ch_, sh_ = np.cos(half), np.sin(half)
                    site_quat[drag_site, 0] = ch_[dl]
                    site_quat[drag_site, 3] = sh_[dl]
                    site_quat[ax_site, 0] = ch_
                    site_quat[ax_site, 3] = sh_
            if drag:
                # regularised Coulomb friction -gamma l tanh(v/v_eps), linearised about the current
                # speed: the slope acts implicitly (damping), the rest is applied explicitly
                v_ax = vx * c_ + vy * s_
                thh = np.tanh(v_ax / v_eps)
                c_ax = gl_eps * (1.0 - thh * thh)
                rem = c_ax * v_ax - gl * thh
                model.actuator_biasprm[ax_act, 2] = -c_ax
                data.xfrc_applied[pc.body, 0] = rem * c_
                data.xfrc_applied[pc.body, 1] = rem * s_
            vx_old, vy_old = vx, vy
            mujoco.mj_step(model, data)
            # velocities in the drag frames the step used
            if links:
                th, cx, cy, vx, vy, om = pc.state()
                vx_of, vy_of = vx, vy
            else:
                vc_of, om_of = pc.velocity_at(th, data.qvel)      # the tree's Jacobian at the step start
                vx_of, vy_of = vc_of[:, 0], vc_of[:, 1]
                if drag:
                    v_ax_n = vx_of * c_ + vy_of * s_
                    v_lat = vy_of[dl] * c_[dl] - vx_of[dl] * s_[dl] + om_of[dl] * dx
                th, cx, cy, vx, vy, om = pc.state()
            if drag:
                F_ax = rem - c_ax * v_ax_n
                p_lat = dc * v_lat * v_lat
                diss_lat_pts += p_lat
                diss += dt * (float(np.sum(p_lat)) - float(np.dot(F_ax, v_ax_n)))
            s0dot = vx[0] * math.cos(th[0]) + vy[0] * math.sin(th[0])
            self.s0 += 0.5 * dt * (self.s0dot + s0dot)
            self.s0dot = s0dot
            stalled = s0dot <= self.stall_speed
            if self.t_slow is None and s0dot < v_eps:
                self.t_slow = t_new
            rec = n % self.rec_every == 0 or n == self.nsteps or stalled
            # a NaN reaches every link through the joints within a step: s0' shows it; the speeds
            # and gaps are checked at the records
            if rec or n in self.snap_steps or not math.isfinite(s0dot):
                centre = np.stack([cx, cy], axis=1)
                self._check_state(th, centre, vx, vy, t_new, wall0)
            if n in self.snap_steps:
                b_d = np.stack([-s_, c_], axis=1)
                if drag:
                    F_ext = np.zeros((N, 2))
                    f_l = np.zeros(N)
                    np.add.at(F_ext, dl, -(dc * v_lat)[:, None] * b_d[dl])
                    np.add.at(f_l, dl, dc * v_lat)
                    F_ext += F_ax[:, None] * np.stack([c_, s_], axis=1)
                else:
                    F_ext, f_l = self.contact_forces(b_d)
                acc = np.stack([vx_of - vx_old, vy_of - vy_old], axis=1) / dt
                for ts in self.snap_steps[n]:
                    self.snapshot(ts, th, centre, f_l / l, F_ext, acc)
            if rec:
                vc = np.stack([vx, vy], axis=1)
                if not drag:       # contact: the dissipation follows from the energy balance
                    diss = work - (self.energy(th, vc, om, rest) - self.E0)
                slip = None
                if drag:
                    # the lateral speed the drag acted on (drag frame), over the axial speed
                    slip = float(np.max(np.abs(v_lat) / np.maximum(np.abs(v_ax_n[dl]), 1e-12)))
                self.record(t_new, th, centre, vc, om, rest, work, diss, slip)
                if drag:
                    self._energy_check(work, diss, work_abs, rest, t_new, wall0)
            if bar is not None and n % 500 == 0:
                bar.update(500)
            if stalled:
                status = "stalled"
                message = (f"s0' = {s0dot:.3g} m/s <= {self.stall_speed:g} m/s at t = {t_new:.6g} s (step {n}): "
                           f"the head-first motion (headfirst) failed")
                break
        if bar is not None:
            bar.close()
        return self.trajectory(status, message, _time.perf_counter() - wall0)

    def _energy_check(self, work, diss, work_abs, rest, t_new, wall0):
        resid = self.en["E"][-1] - work + diss
        # the energy that flowed, or the drive's own scale (the elastic energy of the rest angles at
        # a straight shape) when the drive is quasi-static
        u_rest = 0.5 * float(np.dot(self.pc.joint_c, rest * rest))
        scale = max(work_abs + abs(diss) + self.Ek0, u_rest)
        self.energy_scale = max(self.energy_scale, scale)
        if abs(resid) > ENERGY_LIMIT * scale:
            self.fail(f"MuJoCo chain violates its energy balance: |E - E0 - W + D| = {abs(resid):.3g} J "
                      f"> {ENERGY_LIMIT:g} x energy scale = {ENERGY_LIMIT * scale:.3g} J; "
                      f"the time step dt = {self.dt:g} s is probably too large", t_new, _time.perf_counter() - wall0)

    def _check_state(self, th, centre, vx, vy, t_new, wall0):
        """Blow-up checks at the records: speeds, joint gaps."""
        l, N = self.pc.l, self.chain.N
        vmax = max(float(np.max(np.abs(vx))), float(np.max(np.abs(vy))))
        cap = SPEED_LIMIT * max(self.problem.s0dot_init, 1.0)
        if not (math.isfinite(vmax) and math.isfinite(self.s0)) or vmax > cap:
            self.fail(f"MuJoCo chain blew up: largest link speed {vmax:.3g} m/s (limit {cap:.3g} m/s); "
                      f"the time step dt = {self.dt:g} s is probably too large", t_new, _time.perf_counter() - wall0)
        if self.pc.links and N > 1:
            tt = np.stack([np.cos(th), np.sin(th)], axis=1)
            gaps = (centre[:-1] + 0.5 * l[:-1, None] * tt[:-1]) - (centre[1:] - 0.5 * l[1:, None] * tt[1:])
            gap = float(np.sqrt(np.max(np.einsum("ij,ij->i", gaps, gaps))))
            self.gap_max = max(self.gap_max, gap)
            if gap > GAP_LIMIT * self.chain.ds_min:
                self.fail(f"MuJoCo chain came apart: joint gap {gap:.3g} m > {GAP_LIMIT:g} ds "
                          f"(dt = {self.dt:g} s too large for the joint constraints?)", t_new,
                          _time.perf_counter() - wall0)

    def _loop_links_drag(self, rest, work, diss, work_abs, wall0, bar):
        """The step loop of the default model ('links', 'drag'), kept in the body-frame coordinates:
        world quantities are formed only at records and snapshots."""
        pc, dt, N = self.pc, self.dt, self.chain.N
        model, data = pc.model, pc.data
        Q, V, QF = pc.Q, pc.V, pc.QF
        k = pc.k
        dof_damp_x = model.dof_damping[0::k]          # the axial slides (a view)
        quat = pc._quat
        l = pc.l
        dl, dx, dc = pc.drag_link, pc.drag_x, pc.drag_c
        centred = pc.centred
        gl = pc.gamma * l
        gl_eps = gl / self.v_eps
        inv_eps = 1.0 / self.v_eps
        cj = pc.joint_c
        half_dt = 0.5 * dt if self.drag_heading == "mid" else 0.0
        lengthspring = pc._lengthspring
        diss_lat_pts = self.diss_lat_points
        self.diss_lat_weight = dc
        phi = pc.phi
        h = Q[:, -1]
        om = V[:, -1]
        th = phi + h
        rec_every, nsteps, snap_steps, stall_speed = self.rec_every, self.nsteps, self.snap_steps, self.stall_speed
        rest_of, rest_offset = self.rest, self.rest_offset
        v_eps = self.v_eps
        perf = _time.perf_counter
        t_step = 0.0
        for n in range(1, nsteps + 1):
            self.mj_step_time = t_step
            self.step = n
            t_new = n * dt
            rest_new = rest_of(n + rest_offset)
            # elastic energy the drive adds by moving the rest angles at fixed shape
            # U(theta_n, r_n+1) - U(theta_n, r_n) = sum c (r_n - r_n+1)(dtheta - (r_n + r_n+1)/2)
            dw = float(np.dot(cj * (rest - rest_new), (th[1:] - th[:-1]) - 0.5 * (rest + rest_new)))
            work += dw
            work_abs += abs(dw)
            rest = rest_new
            # re-aim the body frames at the drag heading theta + omega dt/2 (a frame frozen at the
            # step's start lags the rotation by omega dt: docs/chains-free-path.md); the state's
            # coordinates turn by delta
            delta = h + half_dt * om
            rot = np.exp(-1j * delta)                 # coordinates turn by -delta
            zq = (Q[:, 0] + 1j * Q[:, 1]) * rot
            zv = (V[:, 0] + 1j * V[:, 1]) * rot
            Q[:, 0] = zq.real
            Q[:, 1] = zq.imag
            v_ax = zv.real
            V[:, 0] = v_ax
            V[:, 1] = zv.imag
            h -= delta
            phi = phi + delta
            zh = np.exp(0.5j * phi)
            quat[:, 0] = zh.real
            quat[:, 3] = zh.imag
            lengthspring[:] = (rest - (phi[1:] - phi[:-1]))[:, None]
            # regularised Coulomb friction -gamma l tanh(v/v_eps), linearised about the current
            # speed: the slope acts implicitly (damping), the rest is applied explicitly
            thh = np.tanh(v_ax * inv_eps)
            c_ax = gl_eps * (1.0 - thh * thh)
            rem = c_ax * v_ax - gl * thh
            dof_damp_x[:] = c_ax
            QF[:, 0] = rem
            v_old = V[:, :2].copy() if n in snap_steps else None
            t_a = perf()
            mujoco.mj_step(model, data)
            t_step += perf() - t_a
            # the drag saw the lateral slide speeds: force -c v_lat b along the frames of this step
            v_ax_n = V[:, 0].copy()
            v_lat = V[:, 1].copy() if centred else V[dl, 1] + V[dl, -1] * dx
            F_ax = rem - c_ax * v_ax_n
            v2 = v_lat * v_lat
            diss_lat_pts += v2
            diss += dt * (float(np.dot(dc, v2)) - float(np.dot(F_ax, v_ax_n)))
            th = phi + h
            h0 = float(h[0])
            s0dot = math.cos(h0) * float(V[0, 0]) + math.sin(h0) * float(V[0, 1])
            self.s0 += 0.5 * dt * (self.s0dot + s0dot)
            self.s0dot = s0dot
            stalled = s0dot <= stall_speed
            if self.t_slow is None and s0dot < v_eps:
                self.t_slow = t_new
            rec = n % rec_every == 0 or n == nsteps or stalled
            snap = n in snap_steps
            if rec or snap or not math.isfinite(s0dot):
                pc.phi = phi
                pc._cphi, pc._sphi = np.cos(phi), np.sin(phi)
                th_w, cx, cy, vx, vy, om_w = pc.state()
                centre = np.stack([cx, cy], axis=1)
                self._check_state(th_w, centre, vx, vy, t_new, wall0)
                if snap:
                    c_, s_ = pc._cphi, pc._sphi            # the drag frames of this step
                    b_d = np.stack([-s_, c_], axis=1)
                    F_ext = np.zeros((N, 2))
                    f_l = np.zeros(N)
                    np.add.at(F_ext, dl, -(dc * v_lat)[:, None] * b_d[dl])
                    np.add.at(f_l, dl, dc * v_lat)
                    F_ext += F_ax[:, None] * np.stack([c_, s_], axis=1)
                    # centre acceleration over the step, in the (fixed) frames of the step
                    dv = V[:, :2] - v_old
                    acc = np.stack([c_ * dv[:, 0] - s_ * dv[:, 1], s_ * dv[:, 0] + c_ * dv[:, 1]], axis=1) / dt
                    for ts in snap_steps[n]:
                        self.snapshot(ts, th_w, centre, f_l / l, F_ext, acc)
                if rec:
                    vc = np.stack([vx, vy], axis=1)
                    slip = float(np.max(np.abs(v_lat) / np.maximum(np.abs(v_ax_n[dl]), 1e-12)))
                    self.record(t_new, th_w, centre, vc, om_w, rest, work, diss, slip)
                    self._energy_check(work, diss, work_abs, rest, t_new, wall0)
            if bar is not None and n % 500 == 0:
                bar.update(500)
            if stalled:
                self.mj_step_time = t_step
                pc.phi = phi
                pc._cphi, pc._sphi = np.cos(phi), np.sin(phi)
                return "stalled", (f"s0' = {s0dot:.3g} m/s <= {stall_speed:g} m/s at t = {t_new:.6g} s "
                                   f"(step {n}): the head-first motion (headfirst) failed")
        self.mj_step_time = t_step
        pc.phi = phi
        pc._cphi, pc._sphi = np.cos(phi), np.sin(phi)
        return "completed", ""

    def contact_forces(self, b_old):
        """Environment force on each link (N, 2) and lateral force density numerator f l (N,) from
        the contacts of the last step."""
        pc, N = self.pc, self.chain.N
        m, d = pc.model, pc.data
        F = np.zeros((N, 2))
        f = np.zeros(N)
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
        f[:] = -np.einsum("ij,ij->i", F, b_old)
        return F, f


def simulate(problem, N: int, layout: str = "end-corrected", friction: str = "drag", c_lat: float = C_LAT,
             dt: float | None = None, t_end: float | None = None, snapshot_times=(), progress: bool = False,
             tail_treatment: str | None = None, *, record_dt: float = RECORD_DT, v_eps: float = V_EPS,
             structure: str = "links", integrator: str | None = None, tail_options: dict | None = None,
             contact_options: dict | None = None, rest_block: int | None = None, stall_speed: float = 0.0,
             drag_heading: str = "mid") -> Trajectory:
    """Simulate the chain of N links on the plane driven by problem.actuation (free path, Section 4).

    Parameters
    ----------
    problem : continuum.problems.FreePathProblem
        Rod, initial path (the chain starts on it at problem.s0_init with its nodes on the curve,
        moving along it at problem.s0dot_init), actuation alpha(s, t), t_end.
    N, layout : number of links and chain layout (multibody.chain.build_chain).
    friction : 'drag' (default): lateral no-slip as a viscous drag c_lat [N s/m^2] per unit length
        at each link centre, implicit in the step; longitudinal Coulomb friction gamma tanh(v/v_eps)
        per unit length, linearised implicitly each step. 'contact': literal anisotropic Coulomb
        contact of one tilted skate per link under gravity (contact_options: mu, mu_lat, timeconst,
        solimp, skate_radius, skate_half_length, skate_tilt).
    c_lat : lateral drag per unit length [N s/m^2] (default C_LAT, chosen in docs/chains-free-path.md).
    dt : time step [s] (default DT); t_end : final time [s] (default problem.t_end).
    snapshot_times : times [s] of full snapshots: nodes, f_link [N/m] (the lateral force the step
        applied, per unit length, sign of the continuum f: the environment exerts -f b), tension [N]
        from each link's momentum balance, link angles. A snapshot at t = 0 holds the first step's.
    tail_treatment : None; 'tail-pair' (the tail link's drag split onto its two ends);
        'tail-stiff' (drag times tail_options['factor'] on links with centre s < tail_options['length']);
        'tail-skid' (an extra drag point c_lat l on a rigid massless arm tail_options['length'] behind
        the tail node, on the tail link's axis).
    record_dt : spacing of the time series [s]; v_eps : friction velocity scale [m/s].
    structure : 'links' (one body per link, connect constraints, 'discrete' integrator; default) or
        'serial' (a kinematic tree, 'implicitfast'); integrator overrides the integrator.
    rest_block : steps between exact evaluations of alpha (RestAngles); default REST_DT / dt.
    drag_heading : 'mid' (default): the drag acts along the link frame rotated to mid-step,
        theta + omega dt/2; 'start': along the frame at the step's start (MuJoCo's own Jacobian),
        which lags the rotation and lets the link-scale alternating mode grow.
    stall_speed : the run stops as 'stalled' when s0' <= stall_speed [m/s] (default 0, (headfirst));
        with the regularised friction a stuck chain creeps at s0' < v_eps, so the first time s0' < v_eps
        is also recorded (diagnostics['t_s0dot_below_v_eps']).

    Returns
    -------
    Trajectory: s0 = s0_init + arc length travelled by the tail node (along the tail link), s0_dot,
    head = head node position, slip = max over links of |lateral| / |axial| centre speed, status
    'completed' or 'stalled' (s0' <= 0, head-first motion failed; the partial trajectory is kept).
    diagnostics: energy balance (E - E0, actuation work W, dissipation D, residual), momentum
    residual of each snapshot, largest joint gap, cost.

    Raises
    ------
    ParameterError on bad input; SimulationError (with t, step and the partial trajectory) on NaN,
    a link speed beyond SPEED_LIMIT or a joint gap beyond GAP_LIMIT ds.
    """
    return prepare(problem, N, layout, friction, c_lat, dt, t_end, snapshot_times, tail_treatment,
                   record_dt=record_dt, v_eps=v_eps, structure=structure, integrator=integrator,
                   tail_options=tail_options, contact_options=contact_options, rest_block=rest_block,
                   stall_speed=stall_speed, drag_heading=drag_heading).run(progress)


def prepare(problem, N: int, layout: str = "end-corrected", friction: str = "drag", c_lat: float = C_LAT,
            dt: float | None = None, t_end: float | None = None, snapshot_times=(),
            tail_treatment: str | None = None, *, record_dt: float = RECORD_DT, v_eps: float = V_EPS,
            structure: str = "links", integrator: str | None = None, tail_options: dict | None = None,
            contact_options: dict | None = None, rest_block: int | None = None, stall_speed: float = 0.0,
            drag_heading: str = "mid") -> "_Run":
    """Validate the arguments of simulate(), build the model and put the chain in its initial state.

    Returns the run: run.pc is the PlaneChain (run.pc.model, run.pc.data the compiled MuJoCo model in
    the initial state), run.run(progress) integrates and returns the Trajectory. simulate() is
    prepare(...).run(progress); benchmarks time run.pc's bare mj_step against run.run.
    """
    require(getattr(problem, "kind", None) == "free-path", "problem", type(problem).__name__,
            "a continuum.problems.FreePathProblem")
    rod = problem.rod
    require(friction in FRICTIONS, "friction", friction, "one of " + ", ".join(FRICTIONS))
    require(structure in STRUCTURES, "structure", structure, "one of " + ", ".join(STRUCTURES))
    require(integrator in (None, "discrete", "implicitfast", "implicit", "euler"), "integrator", integrator,
            "None, 'discrete', 'implicitfast', 'implicit' or 'euler'")
    require(tail_treatment in TAIL_TREATMENTS, "tail_treatment", tail_treatment,
            "one of " + ", ".join(map(str, TAIL_TREATMENTS)))
    require(isinstance(c_lat, (int, float)) and math.isfinite(c_lat) and c_lat > 0, "c_lat", c_lat,
            "a finite lateral drag per unit length > 0 N s/m^2")
    require(isinstance(v_eps, (int, float)) and math.isfinite(v_eps) and v_eps > 0, "v_eps", v_eps, "> 0 m/s")
    chain = build_chain(rod, N, layout)
    dt = default_dt(chain) if dt is None else dt
    require(isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0, "dt", dt, "a finite time step > 0 s")
    t_end = problem.t_end if t_end is None else t_end
    require(isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end >= dt, "t_end", t_end,
            f"a finite time >= dt = {dt:g} s")
    require(isinstance(record_dt, (int, float)) and math.isfinite(record_dt) and record_dt > 0, "record_dt",
            record_dt, "> 0 s")
    if friction == "contact":
        require(structure == "links", "structure", structure, "'links' when friction='contact'")
        require(tail_treatment is None, "tail_treatment", tail_treatment, "None when friction='contact'")
    drag_points, topt = _drag_points(chain, float(c_lat), tail_treatment, tail_options)
    co = _contact_options(rod, chain, dt, contact_options) if friction == "contact" else None
    pc = PlaneChain(chain, dt, friction, c_lat, structure, integrator, drag_points, v_eps, co)
    params = {"friction": friction, "c_lat": float(c_lat), "v_eps": float(v_eps), "structure": structure,
              "integrator": pc.integrator, "tail_treatment": tail_treatment,
              "tail_options": topt if tail_treatment else None, "contact_options": co, "rest_block": rest_block,
              "N": int(N), "layout": layout}
    require(isinstance(stall_speed, (int, float)) and math.isfinite(stall_speed) and stall_speed < problem.s0dot_init,
            "stall_speed", stall_speed, f"a finite speed below s0dot_init = {problem.s0dot_init:g} m/s")
    run = _Run(problem, chain, pc, float(dt), float(t_end), float(record_dt), snapshot_times, float(v_eps),
               rest_block, params)
    run.stall_speed = float(stall_speed)
    require(drag_heading in ("mid", "start"), "drag_heading", drag_heading, "'mid' or 'start'")
    run.drag_heading = drag_heading
    # initial state: nodes on the path, centre velocities along the links, then projected onto the
    # rigid joints and the lateral no-slip (what an infinitely stiff drag would do in one step)
    # (chain.placement puts the nodes at xi = s0 + node_s: its chords are shorter than the links by
    # k^2 l^3/24, a gap the joint constraints would close violently in the first step)
    theta0, centre0, vc0, om0, _ = fit_on_path(problem.initial_path, chain.link_lengths, problem.s0_init,
                                               problem.s0dot_init)
    pc.rest_angles_set(run.rest(0))
    pc.set_state(theta0, centre0, vc0, om0)
    pc.data.qvel[:] = _project_velocities(pc, theta0)
    mujoco.mj_forward(pc.model, pc.data)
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
    """qvel projected in the mass metric onto: rigid joints ('links'), zero lateral speed at every
    drag point or skate, no vertical motion ('contact')."""
    m, d = pc.model, pc.data
    nv = m.nv
    qv = d.qvel.copy()
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, M)
    VX, VY, W = pc.velocity_matrix(theta)
    s, c = np.sin(theta), np.cos(theta)
    if pc.friction == "drag":
        rows = [-s[i] * VX[i] + c[i] * VY[i] + x * W[i] for i, x in zip(pc.drag_link, pc.drag_x)]
    else:
        rows = [-s[i] * VX[i] + c[i] * VY[i] for i in range(pc.N)]
    if pc.structure == "links":
        hl = 0.5 * pc.l
        rows += list(VX[:-1] - (hl[:-1] * s[:-1])[:, None] * W[:-1] - VX[1:] - (hl[1:] * s[1:])[:, None] * W[1:])
        rows += list(VY[:-1] + (hl[:-1] * c[:-1])[:, None] * W[:-1] - VY[1:] + (hl[1:] * c[1:])[:, None] * W[1:])
    if pc.friction == "contact":
        for i in range(pc.N):
            r = np.zeros(nv)
            r[pc.vz[i]] = 1.0
            rows.append(r)
    A = np.asarray(rows)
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

    friction : 'drag' (lateral no-slip as an implicit viscous drag, default) or 'contact' (literal
    anisotropic Coulomb contact of one skate per link); c_lat : lateral drag per unit length
    [N s/m^2]; v_eps : velocity scale of the regularised axial Coulomb friction [m/s]; record_dt :
    spacing of the time series [s]; contact_options : mapping for friction='contact' (mu, mu_lat,
    timeconst, solimp, skate_radius, skate_half_length, skate_tilt); stall_speed [m/s]."""

    friction: str = "drag"
    c_lat: float = C_LAT
    v_eps: float = V_EPS
    record_dt: float = RECORD_DT
    contact_options: object = None
    rest_block: int | None = None
    stall_speed: float = 0.0
    structure: str = "links"
    integrator: str | None = None
    tail_treatment: str | None = None
    tail_options: object = None
    drag_heading: str = "mid"

    def __post_init__(self):
        require(self.friction in FRICTIONS, "friction", self.friction, "one of " + ", ".join(FRICTIONS))
        require(isinstance(self.c_lat, (int, float)) and math.isfinite(self.c_lat) and self.c_lat > 0, "c_lat",
                self.c_lat, "a finite lateral drag per unit length > 0 N s/m^2")
        require(isinstance(self.v_eps, (int, float)) and math.isfinite(self.v_eps) and self.v_eps > 0, "v_eps",
                self.v_eps, "> 0 m/s")


# the stated limit of the time step: the tail travels at most DT_TRAVEL x L per step at the launch
# speed. The implicit springs and drag do not limit dt; the joint constraints do: the serpentine-bend
# chain came apart at dt = 0.1 s for N = 16, 64 and 128 alike (joint gap > 0.05 ds), the turn at
# 0.5-1 s (docs/chains-free-path.md, "time-step limit"); 0.005 L/V is 0.065 s on the serpentines.
DT_TRAVEL = 0.005


class MujocoEngine(_Engine):
    """MuJoCo chain on a plane with anisotropic friction: the free-path problems of Section 4."""

    name = "mujoco"
    kinds = ("free-path",)
    default_layout = "end-corrected"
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
        return default_dt(build_chain(problem.rod, settings.N, settings.layout))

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
        return _Diagnostics(energy_balance=float(d.get("energy_residual_rel", math.nan)),
                            max_joint_gap=float(d.get("max_joint_gap_m", math.nan)),
                            wall_seconds=float(d.get("wall_time_s", math.nan)), steps=int(d.get("steps", 0)),
                            stall_time=d.get("t_s0dot_below_v_eps"), extra=d)


class _ProgressRun:
    def __init__(self, run, progress):
        self.inner, self.progress = run, progress

    def run(self):
        return self.inner.run(self.progress)
