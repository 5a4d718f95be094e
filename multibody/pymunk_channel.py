"""The N-link chain in a frictionless channel (Section 3's direct problem), simulated with pymunk.

simulate() builds the chain of multibody.chain, places it on the problem's path, drives it by the
joints' rest angles alpha(s_j, t) l_j and returns a multibody.record.Trajectory. Two channel
representations: 'groove' (node bodies held on the centreline by re-aimed groove joints) and
'walls' (the literal channel: wall polylines and a bead at every node). SI units throughout.

Model (both channels)
---------------------
- N link bodies and N+1 node bodies. A fraction f (node_mass_fraction, default 1/2) of each link's
  mass rhoA l sits on its two end nodes (f/2 each): the channel then holds bodies without a lever
  arm, and an even split keeps the mass ratios the iterative solver sees near one. Nodes do not
  rotate (infinite moment). Links are pinned to their nodes by PivotJoints at the nodes' centres.
- Bending: DampedRotarySpring(link[j+1], link[j], rest, c_j, 0) at every joint, c_j of the layout
  (multibody.chain). Damping 0 (a damper would fight the drive). Chipmunk evaluates the spring
  torque after the position update, so the rest angle of a step from t to t + dt is
  alpha(s_j, t + dt) l_j. drive='rest' writes it into every spring before each step;
  drive='torque' (default, the same equations) keeps rest angle 0 in the springs and adds the
  constant part c_j rest_j as a torque pair (+ on link j+1, - on link j) through pymunk.batch,
  one call for all links: the spring torque is linear in (angle - rest).
- 'groove': each node has a GrooveJoint on a kinematic carrier body, anchored at the node's centre
  of gravity (an anchor elsewhere is wrong in Chipmunk: it projects the point impulse onto the
  groove normal). Before each step every carrier is moved onto the centreline's tangent segment
  (+-l/2) at the projection of its node's predicted position p + v dt (Chipmunk moves the bodies
  first, then solves the constraints at the new positions). Carriers instead of the static body:
  their poses are written for all nodes in one pymunk.batch call.
- 'walls': static Segment polylines at distance +-w from the centreline (w = wall_half_width,
  segments of wall_segment, chained by set_neighbors) and a Circle bead of radius w on every node;
  beads do not collide with each other. Frictionless contacts, collision_slop in metres.
- Longitudinal Coulomb friction gamma per unit length, per link, against the link's sliding
  velocity u = v_c . e (v_c the velocity of the link's centre, e its axis), regularised:
  F = -gamma l tanh(u / v_f) e at the link's centre; v_f = friction_speed (default
  max(1e-3 m/s, 2 gamma dt / rhoA)). The channel cases slide at 0.05-0.5 m/s: u/v_f >= 20 at the
  default dt for N >= 32, where tanh equals Sgn to 1e-17, and ~6 for the sinusoids at N = 16 (v_f
  = 16.8 mm/s; tanh within 1.2e-5 of Sgn); there is no stick phase (a rod that stops creeps at speeds
  ~ v_f |F|/(gamma L)). The force is explicit: stable for dt < 2 rhoA v_f / gamma, and a
  friction_speed below twice that bound is refused.
- Solver: Space.solver_mode SOLVER_MODE[channel] (AUTO for the walls: the same s0 bit for bit
  as BASELINE on every case measured, docs/pymunk-channel.md), recorded in params.

Run loop
--------
ChannelRun is a multibody.driver.ChainDriver: the driver keeps the records, snapshots, energy
balance, drift checks and progress; the hooks here read the bodies (pymunk.batch's public
get/set_space_bodies, column order asserted at import against pymunk.batch.get_body_layout),
project the nodes and drive the next step. Planar vectors are complex numbers x + iy (views on the
batch rows), and the rest angles are evaluated for 64 steps at a time when the actuation takes an
array of times (checked bit for bit against one call per step), to keep per-step numpy calls few;
the hooks compute into work arrays allocated once (ChannelRun._buffers). With numba installed
(kernel 'numba', the default then) the projection, carriers, friction and energy sample run as
compiled functions (multibody.pymunk_kernel), one call each per step, the same arithmetic as the
numpy hooks (kernel 'numpy', kept as the reference; the two agree to round-off).

Time step
---------
Two stability limits, both measured (benchmarks/bench_pymunk.py --limits): the explicit springs,
dt < ChainGeometry.stable_dt(0) (chain of rotational springs on links of inertia m l^2/12; the
energy error grows sharply from 1.1-1.2 times it, N = 32, 64), and the joints' error correction:
Chipmunk corrects a fraction beta = 1 - error_bias^dt of every joint error per step, and with
30 iterations the solver (Gauss-Seidel on a chain of 2N+1 bodies) goes unstable on any curved path
once beta > about 3 iterations / N^2 (measured for N = 16..64, 30..100 iterations, on circles,
spirals and sinusoids, independent of EJ, rhoA and L). With a fixed error_bias (the walls; or
given) stable_dt() is the smaller of the two and the default dt SAFETY (1/2) of it. The grooves'
default (error_bias None) fixes the correction per step instead (step_error_bias): 0.5^60 per
second while 1 - 0.5^(60 dt) <= correction_cap(N) (the correction per step of the earlier default
step), that fraction per step beyond; the springs' limit alone is then the stable limit, and the
default step (default_dt) is the larger of the earlier one and the largest step within half the
springs' limit whose default friction speed v_f stays <= FRICTION_SPEED_MAX (chains short enough
for BETA_MAX to decide keep the earlier step). A dt above the stable limit raises ParameterError.
The time error is first order (passive spiral exit speed ~0.1 dt relative, per second of flight):
results that must be exact to 1e-5 use two step sizes. docs/pymunk-channel.md gives the measured
errors of the two rules.

Outputs
-------
- s0: the projection of the tail node on the path, tracked by Newton from the previous step
  (continuous); s0_dot by the central difference of the projections (second order).
- Lateral force per link f_link (record.py sign: the environment exerts -f b): 'groove' recovers
  the groove impulses g_j with their signs (pymunk gives magnitudes only), and the pivot impulses,
  from every body's momentum balance over one step, M dv = J^T lambda + spring and friction
  impulses, by sparse least squares; 'walls' sums the beads' contact impulses (pymunk.batch
  arbiters). A node's load is shared half and half by its two links (all of it for an end node),
  then divided by the link's length. Snapshot forces are averaged over force_window seconds
  centred on the snapshot (default one step for 'groove', 10 ms for 'walls', whose contacts
  chatter). Tension per link from the pivot impulses ('groove').
- Diagnostics: pymunk and Chipmunk versions and every solver setting (params), the chain's own
  energy balance E = T + U - W_act + D (kinetic, spring, work of the actuation, friction
  dissipation; sampled every 1 ms, W_act and D by the trapezoidal rule between samples) with its
  largest drift relative to max(T, U, |W_act|, D), 'energy_balance'; the largest joint gap and
  off-centre distance, steps, wall time and the time spent in space.step.
"""
from __future__ import annotations

import math
import time as _time

import numpy as np
import pymunk
import pymunk.batch as _batch
import scipy.sparse as _sp
import scipy.sparse.linalg as _spla

from ..continuum.actuation import Zero
from ..continuum.rod import ParameterError, require
from . import pymunk_kernel as _kernel
from .chain import build_chain
from .driver import ChainDriver, Drift
from .record import SimulationError, Trajectory

CHANNELS = ("groove", "walls")
DRIVES = ("torque", "rest")
SOLVER_MODES = ("BASELINE", "AUTO")   # pymunk.SolverMode names
KERNELS = ("numba", "numpy")          # the per-step hooks: compiled (multibody.pymunk_kernel) or numpy


def default_kernel() -> str:
    """'numba' when numba is installed, else 'numpy' (the per-step hooks; the same numbers to round-off)."""
    return "numba" if _kernel.AVAILABLE else "numpy"

#: settings that change results (all recorded in Trajectory.params)
ITERATIONS = 30
ERROR_BIAS = 0.5 ** 60          # fraction of a joint's error left after 1 s (Chipmunk's error_bias)
COLLISION_SLOP = 1e-6           # m, allowed overlap of the walls' contacts
COLLISION_BIAS = 0.9 ** 60      # fraction of a contact overlap left after 1 s (pymunk's default)
COLLISION_PERSISTENCE = 3       # steps a contact is kept (pymunk's default)
NODE_MASS_FRACTION = 0.5
#: Space.solver_mode of each channel: AUTO for the walls (the same s0, docs/ gives the measurement),
#: BASELINE for the grooves (no contacts, nothing for AUTO to choose)
SOLVER_MODE = {"groove": "BASELINE", "walls": "AUTO"}
FRICTION_SPEED = 1e-3           # m/s, smallest v_f of the regularised friction tanh(u/v_f)
FRICTION_SPEED_MAX = 5e-3       # m/s, largest default v_f a step longer than the earlier default may bring
                                # (default_dt; short chains keep the earlier step and its v_f)
SAFETY = 0.5                    # default dt = SAFETY * stable_dt() (fixed error_bias), or default_dt()
GS_STABILITY = 3.0              # the solver stays stable for beta < GS_STABILITY * iterations / N^2
BETA_MAX = 0.3                  # ... and never beyond this (beta = 0.5 fails at N = 16)
WALL_SEGMENT = 2.5e-4           # m, length of the walls' segments
WALL_FORCE_WINDOW = 1e-2        # s, default averaging window of the wall contacts' forces
CHECK_EVERY = 25                # steps between constraint-drift and NaN checks
ENERGY_EVERY = 1e-3             # s, spacing of the energy-balance samples
TABLE_STEP = 2.5e-4             # m, knot spacing of the path's cubic tables

_F = _batch.BodyFields
_GET = _F.ANGLE | _F.POSITION | _F.VELOCITY | _F.ANGULAR_VELOCITY        # [a, x, y, vx, vy, w]
_SET_POSE = _F.ANGLE | _F.POSITION | _F.FORCE | _F.TORQUE               # [a, x, y, fx, fy, t]
_SET_LOAD = _F.FORCE | _F.TORQUE                                        # [fx, fy, t]
_ARB = (_batch.ArbiterFields.BODY_A_ID | _batch.ArbiterFields.BODY_B_ID
        | _batch.ArbiterFields.TOTAL_IMPULSE)


# ----------------------------------------------------------------------------------------------
# the path as cubic tables: cheap vectorised Gamma, Theta, k
# ----------------------------------------------------------------------------------------------
class _PathTable:
    """Cubic Hermite tables of x, y (slopes cos, sin Theta), Theta (slope k) and k (slope k_s) on
    knots of spacing h over [x0, x_hi], rebuilt wider when a node gets near an end.
    Error ~ h^4 max|d^4/dxi^4| / 384: below 1e-12 m for h = 0.25 mm on the paper's paths."""

    def __init__(self, path, lo: float, hi: float, h: float = TABLE_STEP):
        self.path, self.h = path, float(h)
        self._U = None                 # powers [1, u, u^2, u^3] of the last evaluation (reused)
        self.dmin, self.dmax = path.xi_min, path.xi_max
        self._build(lo, hi)

    def _build(self, lo, hi):
        h = self.h
        lo = max(lo, self.dmin)
        hi = min(max(hi, lo + 8 * h), self.dmax)
        n = int(math.ceil((hi - lo) / h))
        xi = lo + h * np.arange(n + 1)
        xi[-1] = min(xi[-1], self.dmax)
        P = self.path.point(xi)
        th = self.path.theta(xi)
        k = self.path.k(xi)
        ks = self.path.k_s(xi)
        c, s = np.cos(th), np.sin(th)
        # columns x, y, cos Theta, sin Theta, Theta, k and their derivatives in xi
        val = np.stack([P[:, 0], P[:, 1], c, s, th, k], axis=1)
        der = np.stack([c, s, -k * s, k * c, k, ks], axis=1) * h
        v0, v1, d0, d1 = val[:-1], val[1:], der[:-1], der[1:]
        # p(u) = c0 + c1 u + c2 u^2 + c3 u^3 on each knot interval, u in [0, 1]
        coef = np.stack([v0, d0, 3 * (v1 - v0) - 2 * d0 - d1, 2 * (v0 - v1) + d0 + d1], axis=1)
        # one padding interval: a node exactly at the table's end (xi = x_hi) stays indexable
        self.coef = np.ascontiguousarray(np.concatenate([coef, coef[-1:]]))
        self.x0, self.n, self.inv_h = lo, n, 1.0 / h
        self.x_hi = lo + n * h
        # the loop rebuilds when a node passes these
        self.safe_lo = lo + 2 * h if lo > self.dmin else lo
        self.safe_hi = self.x_hi - 2 * h if self.x_hi < self.dmax else self.x_hi

    def ensure(self, a: float, b: float, t=None, step=None):
        """Make [a, b] (node coordinates) lie inside the table, or raise SimulationError."""
        if not (math.isfinite(a) and math.isfinite(b)):
            raise SimulationError("non-finite node positions (the chain blew up)", t, step)
        if a < self.dmin or b > self.dmax:
            raise SimulationError(f"a node left the path's domain [{self.dmin:g}, {self.dmax:g}] m "
                                  f"(xi = {min(a, self.dmin):.6g} .. {b:.6g} m)", t, step)
        if a < self.safe_lo or b > self.safe_hi:
            span = self.x_hi - self.x0
            self._build(min(self.x0, a - 0.5 * span), max(self.x_hi, b + 0.5 * span))

    def eval(self, xi):
        """(n, 6) columns x, y, cos Theta, sin Theta, Theta, k at xi (n,)."""
        s = (xi - self.x0) * self.inv_h
        i = s.astype(np.intp)          # in range: the loop keeps the chain's ends inside the table
        U = self._U
        if U is None or len(U) != len(xi):
            U = self._U = np.ones((len(xi), 1, 4))
        u = U[:, 0, 1]
        np.subtract(s, i, out=u)
        np.multiply(u, u, out=U[:, 0, 2])
        np.multiply(U[:, 0, 2], u, out=U[:, 0, 3])
        return np.matmul(U, self.coef.take(i, axis=0))[:, 0]


# ----------------------------------------------------------------------------------------------
# stability
# ----------------------------------------------------------------------------------------------
def stable_dt(chain, iterations: int = ITERATIONS, error_bias: float | None = ERROR_BIAS) -> float:
    """The stability limit of this model [s]. With a fixed error_bias: the smaller of the joint
    springs' explicit limit (ChainGeometry.stable_dt(0)) and the step at which the joints' error
    correction per step, 1 - error_bias^dt, reaches GS_STABILITY * iterations / N^2 (module
    docstring). error_bias None (the grooves' default, step_error_bias): the correction per step
    never exceeds correction_cap(), below that bound at any dt, and the springs' limit alone remains;
    the default step it allows (default_dt, 4.5 times the earlier one on the snake rod at N >= 64)
    moves s0 by 0.2 % of the chain's own error at N = 64 and 128, its dt/2 change 200-400 times below
    that error (sinusoid-bend: `python benchmarks/bench_pymunk.py --dt-rule`, docs/pymunk-channel.md
    section 4)."""
    spring = chain.stable_dt(0.0)
    if error_bias is None or error_bias >= 1.0:
        return spring
    beta = min(BETA_MAX, GS_STABILITY * iterations / chain.N ** 2)
    return min(spring, math.log1p(-beta) / math.log(error_bias))


def correction_cap(N: int, iterations: int = ITERATIONS) -> float:
    """The largest joint error correction per step of the default rule: 1 - (1 - beta_max)^SAFETY
    with beta_max = min(BETA_MAX, GS_STABILITY iterations / N^2), i.e. the correction per step that
    ERROR_BIAS gives at SAFETY times its own error-correction limit (the earlier default step)."""
    beta = min(BETA_MAX, GS_STABILITY * iterations / N ** 2)
    return -math.expm1(SAFETY * math.log1p(-beta))


def step_error_bias(chain, dt: float, iterations: int = ITERATIONS) -> float:
    """error_bias of the default rule at step dt: ERROR_BIAS (0.5^60 per second) while its correction
    per step 1 - ERROR_BIAS^dt stays within correction_cap(); beyond, the error_bias whose correction
    per step is correction_cap(): the joints are corrected by the same fraction per step, more slowly
    per second, and the solver stays as far below its limit as at the earlier default step."""
    cap = correction_cap(chain.N, iterations)
    if -math.expm1(dt * math.log(ERROR_BIAS)) <= cap * (1 + 1e-9):
        return ERROR_BIAS
    return math.exp(math.log1p(-cap) / dt)


def default_dt(chain, rod, iterations: int = ITERATIONS, safety: float = SAFETY, friction_speed=None) -> float:
    """The grooves' default step under step_error_bias [s]: the larger of the earlier default
    (safety * stable_dt(chain, iterations, ERROR_BIAS)) and the largest step within safety times the
    springs' limit that keeps the friction regularisation at its default share: v_f = 4 gamma dt /
    (2 rhoA) <= FRICTION_SPEED_MAX (or <= friction_speed when given). The default v_f grows with dt,
    and beyond that speed it moves s0 by more than the time step does. Chains short enough for BETA_MAX
    to set the correction limit keep the earlier step (measurements: docs/pymunk-channel.md)."""
    old = safety * stable_dt(chain, iterations, ERROR_BIAS)
    if GS_STABILITY * iterations / chain.N ** 2 >= BETA_MAX:
        return old          # short chains (BETA_MAX decides): the earlier step (docs/pymunk-channel.md)
    v_f = FRICTION_SPEED_MAX if friction_speed is None else float(friction_speed)
    fric = math.inf if rod.gamma <= 0 else v_f * rod.rhoA / (2.0 * rod.gamma)
    return max(old, min(safety * chain.stable_dt(0.0), fric))


def _dt_rule(chain, rod, channel, iterations, error_bias, safety, friction_speed):
    """(stability limit, default dt, fixed error_bias or None for step_error_bias) of a run: the
    per-step rule for the grooves with error_bias None, ERROR_BIAS (or the given one) otherwise."""
    if error_bias is None and channel == "groove":
        return stable_dt(chain, iterations, None), default_dt(chain, rod, iterations, safety, friction_speed), None
    eb = ERROR_BIAS if error_bias is None else float(error_bias)
    limit = stable_dt(chain, iterations, eb)
    return limit, safety * limit, eb


def energy_speed(chain, path, xi1: float, xi2: float, node_mass_fraction: float = NODE_MASS_FRACTION):
    """s0'(xi2) of the chain released from rest at s0 = xi1 with no friction and no actuation, by its
    own energy balance: the inscribed chain has one degree of freedom, U(xi1) - U(xi2) = M(xi2)
    s0'^2 / 2 (ChainGeometry.inscribed_energy). Sign: that of xi2 - xi1."""
    U1, _ = chain.inscribed_energy(path, xi1, node_mass_fraction=node_mass_fraction)
    U2, M2 = chain.inscribed_energy(path, xi2, node_mass_fraction=node_mass_fraction)
    if U1 < U2:
        raise ParameterError(f"the chain cannot reach xi2 = {xi2:g} m from rest at xi1 = {xi1:g} m: "
                             f"U(xi2) = {U2:.6g} J > U(xi1) = {U1:.6g} J")
    return math.copysign(math.sqrt(2.0 * (U1 - U2) / M2), xi2 - xi1)


# ----------------------------------------------------------------------------------------------
# the model
# ----------------------------------------------------------------------------------------------
def _rows(where, bodies):
    """Row indices of bodies in the batch arrays: a slice when contiguous (views, no copies)."""
    idx = np.array([where[b.id] for b in bodies], dtype=np.intp)
    if len(idx) and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


def _columns(fields, names):
    """The float columns of `names` (BodyFields, in the order the code reads them) in pymunk.batch's
    layout for `fields`; the code's column order is asserted against it once, at import."""
    lay = _batch.get_body_layout(fields)
    cols = []
    for f in names:
        off, size = lay[f]
        cols += range(off, off + size)
    if cols != list(range(lay.float_stride)):
        raise ImportError(f"pymunk {pymunk.version}: pymunk.batch packs {fields} as {lay.fields}, not in "
                          f"the order {[f.name for f in names]} this module reads")
    return lay.float_stride


_W_GET = _columns(_GET, (_F.ANGLE, _F.POSITION, _F.VELOCITY, _F.ANGULAR_VELOCITY))
_W_POSE = _columns(_SET_POSE, (_F.ANGLE, _F.POSITION, _F.FORCE, _F.TORQUE))
_W_LOAD = _columns(_SET_LOAD, (_F.FORCE, _F.TORQUE))
_ARB_LAYOUT = _batch.get_arbiter_layout(_ARB)
if (_ARB_LAYOUT[_batch.ArbiterFields.BODY_A_ID], _ARB_LAYOUT[_batch.ArbiterFields.BODY_B_ID],
        _ARB_LAYOUT[_batch.ArbiterFields.TOTAL_IMPULSE], _ARB_LAYOUT.float_stride) != ((0, 1), (1, 1), (0, 2), 2):
    raise ImportError(f"pymunk {pymunk.version}: unexpected pymunk.batch arbiter layout {_ARB_LAYOUT.fields}")


class _Model:
    """Bodies, constraints and the batch-array bookkeeping of one pymunk space."""

    def __init__(self, chain, problem, channel, settings, table):
        self.chain, self.channel = chain, channel
        self.space = self._space(settings)
        self.mL, self.IL, self.mN = chain.masses(settings["node_mass_fraction"])
        self.placement = chain.placement(problem.path, problem.s0_init, problem.s0dot_init, fit="chord")
        self._bodies()
        eb = settings["error_bias"]
        cons = self._pivots(eb) + self._springs(problem, settings)
        self.carriers, self.grooves, self.beads = [], [], []
        if channel == "groove":
            cons += self._grooves(problem, eb)
        else:
            self._build_walls(problem, table, settings["wall_half_width"], settings["wall_segment"])
        self.space.add(*cons)
        self._batch_io()

    @staticmethod
    def _space(settings):
        space = pymunk.Space()
        space.iterations = settings["iterations"]
        space.collision_slop = settings["collision_slop"]
        space.collision_bias = COLLISION_BIAS
        space.collision_persistence = COLLISION_PERSISTENCE
        space.solver_mode = getattr(pymunk.SolverMode, settings.get("solver_mode", "BASELINE"))
        space.damping = 1.0
        space.gravity = (0.0, 0.0)
        return space

    def _bodies(self):
        """N link bodies and N+1 node bodies (no rotation) on the placement of ChainGeometry."""
        pl, N = self.placement, self.chain.N
        self.links = []
        for i in range(N):
            b = pymunk.Body(float(self.mL[i]), float(self.IL[i]))
            b.position = tuple(pl["link_centre"][i])
            b.angle = float(pl["link_angle"][i])
            b.velocity = tuple(pl["link_velocity"][i])
            b.angular_velocity = float(pl["link_omega"][i])
            self.links.append(b)
        self.nodes = []
        for j in range(N + 1):
            b = pymunk.Body(float(self.mN[j]), math.inf)
            b.position = tuple(pl["node_xy"][j])
            b.velocity = tuple(pl["node_velocity"][j])
            self.nodes.append(b)
        self.space.add(*self.links, *self.nodes)

    def _pivots(self, eb):
        l = self.chain.link_lengths
        self.pivots = []
        for i in range(self.chain.N):
            for end, j in ((-0.5, i), (0.5, i + 1)):
                pj = pymunk.PivotJoint(self.links[i], self.nodes[j], (end * l[i], 0.0), (0.0, 0.0))
                pj.error_bias = eb
                pj.collide_bodies = False
                self.pivots.append(pj)
        return list(self.pivots)

    def _springs(self, problem, settings):
        chain, links = self.chain, self.links
        self.drive_rest = settings["drive"] == "rest"
        rest0 = chain.rest_angles(problem.actuation, 0.0) if self.drive_rest else np.zeros(chain.N - 1)
        c = chain.joint_stiffness
        self.springs = [pymunk.DampedRotarySpring(links[j + 1], links[j], float(rest0[j]), float(c[j]), 0.0)
                        for j in range(chain.N - 1)]
        return list(self.springs)

    def _grooves(self, problem, eb):
        """A kinematic carrier per node, aimed along the path's tangent, and its groove (+-l/2)."""
        l, pl = self.chain.link_lengths, self.placement
        half = 0.5 * np.concatenate([[l[0]], np.maximum(l[:-1], l[1:]), [l[-1]]])
        th = problem.path.theta(pl["xi"])
        for j in range(self.chain.N + 1):
            k = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            k.position = tuple(pl["node_xy"][j])
            k.angle = float(th[j])
            self.carriers.append(k)
        self.space.add(*self.carriers)
        for j in range(self.chain.N + 1):
            g = pymunk.GrooveJoint(self.carriers[j], self.nodes[j], (-half[j], 0.0), (half[j], 0.0), (0.0, 0.0))
            g.error_bias = eb
            self.grooves.append(g)
        return list(self.grooves)

    def _batch_io(self):
        """Row indices of the bodies in pymunk.batch's arrays (bodies come in the space's native
        order), and the reused buffers: two for reads (alternating, so the previous state stays a
        valid view) and one bound to set_arr for writes."""
        buf = _batch.Buffer()
        _batch.get_space_bodies(self.space, _F.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        where = {int(v): i for i, v in enumerate(ids)}
        self.n_bodies = len(ids)
        self.rl = _rows(where, self.links)
        self.rn = _rows(where, self.nodes)
        self.rc = _rows(where, self.carriers)
        self.node_of_id = {b.id: j for j, b in enumerate(self.nodes)}
        groove = self.channel == "groove"
        self.set_arr = np.zeros((self.n_bodies, _W_POSE if groove else _W_LOAD))
        self.set_fields = _SET_POSE if groove else _SET_LOAD
        self.set_buf = _batch.Buffer()
        self.set_buf.set_float_buf(self.set_arr.reshape(-1))
        self.arb_buf = _batch.Buffer()
        self._get_bufs = (_batch.Buffer(), _batch.Buffer())
        self._turn = 0

    def read(self):
        """[angle, x, y, vx, vy, omega] of every body: a view on a batch buffer, valid until the next
        read but one (reads alternate between two buffers); .Z the same rows as complex pairs."""
        self._turn ^= 1
        buf = self._get_bufs[self._turn]
        buf.clear()
        _batch.get_space_bodies(self.space, _GET, buf)
        fb = buf.float_buf()
        # the same memory as complex numbers from the second float on: x + iy at 3 r, vx + i vy at 3 r + 1
        self.Z = np.frombuffer(fb, dtype=np.complex128, count=3 * self.n_bodies - 1, offset=8)
        return np.frombuffer(fb, dtype=np.float64).reshape(self.n_bodies, _W_GET)

    def write(self):
        """set_arr into every body (the set_fields columns)."""
        _batch.set_space_bodies(self.space, self.set_fields, self.set_buf)

    def set_rest_angles(self, rest):
        for sp, r in zip(self.springs, rest.tolist()):
            sp.rest_angle = r

    def _build_walls(self, problem, table, w, seg):
        space = self.space
        n = max(2, int(math.ceil((table.x_hi - table.x0) / seg)))
        xi = np.linspace(table.x0, table.x_hi, n + 1)
        P = problem.path.point(xi)
        B = problem.path.normal(xi)
        for side in (1.0, -1.0):
            W = P + side * w * B
            segs = [pymunk.Segment(space.static_body, tuple(W[i]), tuple(W[i + 1]), 0.0) for i in range(n)]
            for i, s in enumerate(segs):
                s.elasticity = 0.0
                s.friction = 0.0
                if 0 < i < n - 1:
                    s.set_neighbors(tuple(W[i - 1]), tuple(W[i + 2]))
            space.add(*segs)
        flt = pymunk.ShapeFilter(group=1)
        for b in self.nodes:
            c = pymunk.Circle(b, w)
            c.filter = flt
            c.elasticity = 0.0
            c.friction = 0.0
            self.beads.append(c)
        space.add(*self.beads)


# ----------------------------------------------------------------------------------------------
# forces
# ----------------------------------------------------------------------------------------------
class _ImpulseRecovery:
    """Constraint impulses of one step from every body's momentum balance ('groove').

    Unknowns: the pivot impulses on each link at its tail (P-) and head (P+) ends (2D) and the
    groove impulses g_j along the grooves' normals n_j. Equations: linear and angular momentum of
    each link, linear momentum of each node, with the spring, actuation and friction impulses on
    the right. The constraints are independent, so the (5N+2) x (5N+1) system has full column rank;
    it is consistent up to round-off (its residual is reported). Solved by sparse normal equations."""

    def __init__(self, model):
        chain = model.chain
        N = self.N = chain.N
        rows, cols = [], []
        for i in range(N):
            r0, cm, cp = 3 * i, 4 * i, 4 * i + 2
            rows += [r0, r0, r0 + 1, r0 + 1, r0 + 2, r0 + 2, r0 + 2, r0 + 2]
            cols += [cm, cp, cm + 1, cp + 1, cm, cm + 1, cp, cp + 1]
        self.n_link = len(rows)
        for j in range(N + 1):
            r0 = 3 * N + 2 * j
            for a in (0, 1):
                if j < N:
                    rows.append(r0 + a)
                    cols.append(4 * j + a)
                if j > 0:
                    rows.append(r0 + a)
                    cols.append(4 * (j - 1) + 2 + a)
                rows.append(r0 + a)
                cols.append(4 * N + j)
        self.rows, self.cols = np.array(rows), np.array(cols)
        vals = np.zeros(len(rows))
        vals[: self.n_link] = np.tile([1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0], N)
        self.groove_pos = np.nonzero(self.cols >= 4 * N)[0]
        vals[self.n_link:] = -1.0
        self.base = vals
        self.ang_pos = (np.arange(N)[:, None] * 8 + np.arange(4, 8)).ravel()
        self.groove_axis = (self.rows[self.groove_pos] - 3 * N) % 2
        self.groove_node = self.cols[self.groove_pos] - 4 * N
        self.model = model

    def solve(self, S_prev, S_now, rest, F_links, normals, dt):
        """Returns g (N+1,) [N s], P- (N, 2), P+ (N, 2) [N s], relative residual."""
        m, N = self.model, self.N
        chain = m.chain
        l = chain.link_lengths
        th = S_now[m.rl, 0]
        ex, ey = np.cos(th), np.sin(th)
        rx, ry = 0.5 * l * ex, 0.5 * l * ey
        vals = self.base.copy()
        # cross(r, P) with r- = -(l/2) e on P-, r+ = +(l/2) e on P+
        vals[self.ang_pos] = np.stack([ry, -rx, -ry, rx], axis=1).ravel()
        vals[self.groove_pos] = normals[self.groove_node, self.groove_axis]
        A = _sp.csr_matrix((vals, (self.rows, self.cols)), shape=(5 * N + 2, 5 * N + 1))
        dv = S_now - S_prev
        jimp = chain.joint_stiffness * (np.diff(th) - rest) * dt   # spring (a = link j+1, b = link j)
        tau = np.zeros(N)
        tau[1:] -= jimp
        tau[:-1] += jimp
        rhs = np.empty(5 * N + 2)
        lin = m.mL[:, None] * dv[m.rl, 3:5] - F_links * dt
        rhs[0:3 * N:3] = lin[:, 0]
        rhs[1:3 * N:3] = lin[:, 1]
        rhs[2:3 * N:3] = m.IL * dv[m.rl, 5] - tau
        rhs[3 * N:] = (m.mN[:, None] * dv[m.rn, 3:5]).ravel()
        At = A.T.tocsr()
        lam = _spla.spsolve((At @ A).tocsc(), At @ rhs)
        res = float(np.linalg.norm(A @ lam - rhs) / max(np.linalg.norm(rhs), 1e-300))
        P = lam[:4 * N].reshape(N, 2, 2)
        return lam[4 * N:], P[:, 0], P[:, 1], res


def _zrows(rows, k):
    """Indices, in the complex view Z = rows.reshape(-1)[1:-1].view(complex) of a (n, 6) batch array,
    of the pair (columns 2k+1, 2k+2) of the given rows: a strided slice when rows is a slice."""
    if isinstance(rows, slice):
        return slice(3 * rows.start + k, 3 * rows.stop + k, 3)
    return 3 * np.asarray(rows) + k


class _RestTable:
    """Rest angles alpha(s_j, t_n + dt) l_j of step n (chain.rest_angles) and the torque pairs c_j rest_j
    they make (link i gets c_{i-1} rest_{i-1} - c_i rest_i), for BLOCK steps at a time when the
    actuation takes an array of times and gives, on the first block, the same numbers as one call
    per step (bit for bit); otherwise one call per step."""

    BLOCK = 64

    def __init__(self, chain, actuation, dt, drive_rest):
        self.act, self.dt, self.drive_rest = actuation, float(dt), drive_rest
        self.s, self.lt, self.c = chain.joint_s.copy(), chain.joint_turn_length, chain.joint_stiffness
        self.N = chain.N
        self.n0 = self.n1 = 0
        self.blocks = self._blocks_agree()

    def _single(self, n):
        return self.act.alpha(self.s, n * self.dt + self.dt) * self.lt

    def _torque(self, rest):
        tq = self.c * rest
        pad = np.zeros(rest.shape[:-1] + (self.N + 1,))
        pad[..., 1:-1] = tq
        return pad[..., :-1] - pad[..., 1:]

    def _fill(self, n0):
        t = np.arange(n0, n0 + self.BLOCK) * self.dt + self.dt       # as n dt + dt, one step's t_n + dt
        rest = np.asarray(self.act.alpha(self.s[None, :], t[:, None]), dtype=float) * self.lt
        if rest.shape != (self.BLOCK, self.N - 1):
            raise ValueError("the actuation does not broadcast over times")
        self.rest_rows, self.torque_rows = rest, None if self.drive_rest else self._torque(rest)
        self.n0, self.n1 = n0, n0 + self.BLOCK

    def _blocks_agree(self) -> bool:
        try:
            self._fill(0)
        except Exception:            # any failure of an array of times: one call per step
            return False
        single = np.array([self._single(n) for n in range(self.BLOCK)])
        return bool(np.array_equal(single, self.rest_rows))

    def row(self, n):
        """(rest (N-1,), torque (N,) or None) for the step from t_n to t_n + dt."""
        if not self.blocks:
            rest = self._single(n)
            return rest, None if self.drive_rest else self._torque(rest)
        if not self.n0 <= n < self.n1:
            self._fill(n)
        i = n - self.n0
        return self.rest_rows[i], None if self.torque_rows is None else self.torque_rows[i]


def _wall_loads(model, dt):
    """Node loads G (N+1, 2) [N] (environment on node) from the last step's bead-wall contacts.
    Arbiter total_impulse is the impulse on body A (tests/test_pymunk_channel.py checks it)."""
    buf = model.arb_buf
    buf.clear()
    _batch.get_space_arbiters(model.space, _ARB, buf)
    G = np.zeros((model.chain.N + 1, 2))
    ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).reshape(-1, 2)
    if len(ids) == 0:
        return G
    J = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 2) / dt
    for (a, b), jj in zip(ids.tolist(), J):
        ja = model.node_of_id.get(a)
        if ja is not None:
            G[ja] += jj
        else:
            jb = model.node_of_id.get(b)
            if jb is not None:
                G[jb] -= jj
    return G


def _node_lateral(G, theta):
    """Lateral component of each node's load along the node's normal (bisector of its links) [N]."""
    phi = np.concatenate([[theta[0]], 0.5 * (theta[:-1] + theta[1:]), [theta[-1]]])
    return -G[:, 0] * np.sin(phi) + G[:, 1] * np.cos(phi)


def _link_loads(chain, G, theta):
    """f_link [N/m] (record.py sign) from node loads G (N+1, 2) [N]: half of each interior node's
    load to each of its two links, an end node's load to its link."""
    a = np.full(chain.N, 0.5)
    a[0] = 1.0
    c = np.full(chain.N, 0.5)
    c[-1] = 1.0
    F = a[:, None] * G[:-1] + c[:, None] * G[1:]
    return (F[:, 0] * np.sin(theta) - F[:, 1] * np.cos(theta)) / chain.link_lengths


# ----------------------------------------------------------------------------------------------
# the simulation
# ----------------------------------------------------------------------------------------------
def simulate(problem, N: int, layout: str = "end-corrected", channel: str = "groove", dt=None,
             t_end=None, snapshot_times=(), record_dt=None, progress=False, force_window=None, *,
             drive: str = "torque", node_mass_fraction: float = NODE_MASS_FRACTION,
             iterations: int = ITERATIONS, error_bias: float | None = None,
             collision_slop: float = COLLISION_SLOP, friction_speed=None, safety: float = SAFETY,
             wall_half_width=None, wall_segment: float = WALL_SEGMENT, gap_bound=None,
             offset_bound=None, solver_mode=None, kernel=None) -> Trajectory:
    """Simulate the chain of N links in the channel of `problem` (continuum.problems.ChannelProblem).

    Parameters
    ----------
    problem : ChannelProblem (rod, path, actuation alpha(s, t), s0_init, s0dot_init, t_end, s0_stop).
    N, layout : the chain (multibody.chain.build_chain).
    channel : 'groove' (default) or 'walls' (module docstring).
    dt : time step [s]; default: for the grooves with error_bias None, default_dt(); otherwise
        safety * stable_dt(chain, iterations, error_bias); a dt above the stability limit raises
        ParameterError.
    error_bias : fraction of a joint error left after 1 s; None (default): step_error_bias(chain, dt)
        for the grooves, ERROR_BIAS for the walls.
    t_end : end time [s], default problem.t_end. The run also stops when the tail's s0 reaches
        problem.s0_stop; the last record is then interpolated to s0 = s0_stop.
    snapshot_times : times [s] of snapshots (node positions, link angles, f_link, tension).
    record_dt : spacing of the s0(t) records [s]; default every step.
    progress : tqdm bar on stderr (only when stderr is a terminal and the run lasts > 3 s).
    force_window : averaging window of the snapshot forces [s]; default one step ('groove'),
        10 ms ('walls').
    drive : 'torque' (default) or 'rest': how the rest angles enter (module docstring).
    node_mass_fraction, iterations, collision_slop [m], friction_speed [m/s],
    safety, wall_half_width [m] (default min(l/4, 2 mm)), wall_segment [m] : model settings.
    gap_bound, offset_bound : largest joint gap and off-centre distance of a node [m] before the
        run stops with SimulationError (default 1e-2 l; for 'walls' the offset bound is w).
    solver_mode : pymunk's Space.solver_mode, 'BASELINE' or 'AUTO' (default SOLVER_MODE[channel]).
    kernel : the per-step hooks, 'numba' (compiled, multibody.pymunk_kernel; the default when numba
        is installed) or 'numpy' (the reference; the default without numba). The two agree to
        round-off (tests/test_pymunk_kernel.py).

    Returns
    -------
    multibody.record.Trajectory, engine 'pymunk'.
    """
    return prepare(problem, N, layout=layout, channel=channel, dt=dt, t_end=t_end, snapshot_times=snapshot_times,
                   record_dt=record_dt, progress=progress, force_window=force_window,
                   drive=drive, node_mass_fraction=node_mass_fraction, iterations=iterations,
                   error_bias=error_bias, collision_slop=collision_slop,
                   friction_speed=friction_speed, safety=safety, wall_half_width=wall_half_width,
                   wall_segment=wall_segment, gap_bound=gap_bound, offset_bound=offset_bound,
                   solver_mode=solver_mode, kernel=kernel).run()


def prepare(problem, N: int, layout: str = "end-corrected", channel: str = "groove", dt=None,
             t_end=None, snapshot_times=(), record_dt=None, progress=False, force_window=None, *,
             drive: str = "torque", node_mass_fraction: float = NODE_MASS_FRACTION,
             iterations: int = ITERATIONS, error_bias: float | None = None,
             collision_slop: float = COLLISION_SLOP, friction_speed=None, safety: float = SAFETY,
             wall_half_width=None, wall_segment: float = WALL_SEGMENT, gap_bound=None,
             offset_bound=None, solver_mode=None, kernel=None) -> "ChannelRun":
    """The simulation of simulate() set up (chain placed, space built) but not run: a ChannelRun,
    whose .space is the pymunk space and .run() the simulation (once). Same parameters."""
    require(channel in CHANNELS, "channel", channel, "'groove' or 'walls'")
    require(drive in DRIVES, "drive", drive, "'torque' or 'rest'")
    solver_mode = SOLVER_MODE[channel] if solver_mode is None else solver_mode
    require(solver_mode in SOLVER_MODES, "solver_mode", solver_mode, "'BASELINE' or 'AUTO'")
    kernel = default_kernel() if kernel is None else kernel
    require(kernel in KERNELS, "kernel", kernel, "'numba' or 'numpy'")
    if kernel == "numba" and not _kernel.AVAILABLE:
        raise ParameterError("invalid parameter kernel = 'numba': numba is not installed "
                             "(pip install numba, or kernel='numpy')")
    rod, path = problem.rod, problem.path
    require(rod.rhoA > 0, "rod.rhoA", rod.rhoA, "> 0 kg/m (the chain needs mass)")
    chain = build_chain(rod, N, layout)
    require(isinstance(iterations, (int, np.integer)) and not isinstance(iterations, bool) and iterations >= 1,
            "iterations", iterations, "an integer >= 1")
    iterations = int(iterations)
    if error_bias is not None:
        error_bias = float(error_bias)
        require(0.0 < error_bias < 1.0, "error_bias", error_bias,
                "in (0, 1) (fraction of a joint error left after 1 s) or None")
    require(collision_slop >= 0, "collision_slop", collision_slop, ">= 0 m")
    require(0 < safety <= 1, "safety", safety, "in (0, 1]")
    t_end = float(problem.t_end if t_end is None else t_end)
    require(math.isfinite(t_end) and t_end > 0, "t_end", t_end, "a finite time > 0 s")
    limit, dt_default, eb_fixed = _dt_rule(chain, rod, channel, iterations, error_bias, safety, friction_speed)
    dt = float(dt_default if dt is None else dt)
    require(math.isfinite(dt) and dt > 0, "dt", dt, "a finite time step > 0 s")
    if dt > limit:
        bias = "the per-step error correction" if eb_fixed is None else f"error_bias = {eb_fixed:.3g}"
        raise ParameterError(
            f"invalid parameter dt = {dt!r}: must be <= {limit:.4g} s, the stability limit of this model "
            f"for N = {N} ({layout}) with {iterations} iterations and {bias} "
            f"(multibody.pymunk_channel.stable_dt)")
    error_bias = step_error_bias(chain, dt, iterations) if eb_fixed is None else eb_fixed
    v_min = rod.gamma * dt / (2 * rod.rhoA)     # the explicit friction drag is stable for v_f > v_min
    friction_speed = float(max(FRICTION_SPEED, 4 * v_min) if friction_speed is None else friction_speed)
    require(friction_speed > 0, "friction_speed", friction_speed, "> 0 m/s")
    if rod.gamma > 0 and friction_speed < 2 * v_min:
        raise ParameterError(
            f"invalid parameter friction_speed = {friction_speed!r}: must be >= {2 * v_min:.3g} m/s at "
            f"dt = {dt:g} s (the explicit regularised friction is stable for friction_speed > "
            f"gamma dt / (2 rhoA); factor 2 of margin)")
    l_min = chain.ds_min
    w = float(min(l_min / 4, 2e-3) if wall_half_width is None else wall_half_width)
    lo, hi = _span(problem)
    if channel == "walls":
        require(w > 0, "wall_half_width", w, "> 0 m")
        kmax = float(np.max(np.abs(path.k(np.linspace(lo, hi, 400)))))
        require(w * kmax < 0.5, "wall_half_width", w, f"< 1/(2 k_max) = {0.5 / kmax:.3g} m on this path")
        require(wall_segment > 0, "wall_segment", wall_segment, "> 0 m")
    gap_bound = float(1e-2 * l_min if gap_bound is None else gap_bound)
    offset_bound = float((1e-2 * l_min if channel == "groove" else w) if offset_bound is None else offset_bound)
    if force_window is None:
        force_window = 0.0 if channel == "groove" else WALL_FORCE_WINDOW
    require(force_window >= 0, "force_window", force_window, ">= 0 s")
    if record_dt is not None:
        require(record_dt > 0, "record_dt", record_dt, "> 0 s")
    settings = dict(channel=channel, drive=drive, iterations=iterations, error_bias=error_bias,
                    error_bias_rule="fixed" if eb_fixed is not None else "per-step",
                    error_correction=-math.expm1(dt * math.log(error_bias)),
                    collision_slop=collision_slop, collision_bias=COLLISION_BIAS,
                    collision_persistence=COLLISION_PERSISTENCE, solver_mode=solver_mode, damping=1.0,
                    node_mass_fraction=float(node_mass_fraction), friction_speed=friction_speed,
                    safety=safety, stable_dt=limit, wall_half_width=w if channel == "walls" else None,
                    wall_segment=wall_segment if channel == "walls" else None, gap_bound=gap_bound,
                    offset_bound=offset_bound, force_window=float(force_window),
                    kernel=kernel, numba=_kernel.VERSION if kernel == "numba" else None,
                    pymunk=pymunk.version, chipmunk=pymunk.chipmunk_version)
    table = _PathTable(path, lo - 0.05 * rod.L, hi + 0.05 * rod.L)
    model = _Model(chain, problem, channel, settings, table)
    return ChannelRun(problem, chain, model, table, dt, t_end, snapshot_times, record_dt, progress, settings)


def _span(problem):
    """The range of xi [m] a run is expected to visit (tables, walls)."""
    a = problem.s0_init
    b = problem.s0_stop if problem.s0_stop is not None else a
    lo, hi = min(a, b), max(a, b) + problem.rod.L
    if problem.s0_stop is None:
        reach = abs(problem.s0dot_init) * problem.t_end
        hi += 1.2 * reach + 0.1 * problem.rod.L
        lo -= 0.1 * problem.rod.L
    eps = 1e-9
    return max(lo, problem.path.xi_min + eps), min(hi, problem.path.xi_max - eps)


class ChannelRun(ChainDriver):
    """A prepared channel simulation (prepare()): .space, .chain, .dt, .settings; run() once (it
    continues from where step() left off), or step() by step (multibody.driver.ChainDriver). The
    hooks below are the pymunk physics of one step; records, snapshots, energy balance and checks
    are the driver's."""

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
        self.recovery = _ImpulseRecovery(m) if self.groove and self.plan.items else None
        self.need_write = self.groove or self.gamma > 0 or not self.passive and not m.drive_rest
        self.step_seconds = 0.0
        self.fit_res = 0.0
        self.neg_gl = -self.gl
        self.rest_table = _RestTable(chain, self.problem.actuation, self.dt, m.drive_rest)
        self.E_xy = np.zeros((chain.N, 2))               # link axes (cos, sin) at t_n ...
        self.E = self.E_xy.view(np.complex128)[:, 0]     # ... as cos + i sin
        # kinetic energy weights of the batch rows [a, x, y, vx, vy, omega]: T = (1/2) sum w v^2
        w = np.zeros((m.n_bodies, _W_GET))
        w[m.rl, 3] = w[m.rl, 4] = m.mL
        w[m.rl, 5] = m.IL
        w[m.rn, 3] = w[m.rn, 4] = m.mN
        self.w_kin = w
        # complex views: body row r has x + iy at 3 r and (vx + i vy or fx + i fy) at 3 r + 1
        self.z_node, self.z_node_v = _zrows(m.rn, 0), _zrows(m.rn, 1)
        self.z_link, self.z_link_v = _zrows(m.rl, 0), _zrows(m.rl, 1)
        self.z_carrier = _zrows(m.rc, 0)
        self.set_z = m.set_arr.reshape(-1)[1:-1].view(np.complex128) if self.groove else None
        # the rows whose pose the groove write must keep (all but the carriers, when those come last)
        rc = m.rc
        self.pose_rows = (slice(0, rc.start) if isinstance(rc, slice) and rc.stop == m.n_bodies
                          else slice(0, m.n_bodies))
        self._buffers()
        self.compiled = self.settings["kernel"] == "numba"
        if self.compiled:                # row indices and float views for multibody.pymunk_kernel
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
        self._vm = np.zeros((self.model.n_bodies, _W_GET))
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
        one compiled call (multibody.pymunk_kernel.observe, kernel 'numba') or the numpy hooks
        below (kernel 'numpy', the reference)."""
        if not self.compiled:
            return self._observe_numpy()
        m, table = self.model, self.table
        S = self.S = m.read()
        self.Z = m.Z
        rl, rn, rc = self._k_rows
        old, turn = self._turn, self._turn ^ 1
        self._turn = turn
        xi_next = self._xis[turn]
        for _ in range(3):                          # a rebuilt table holds the guesses: one retry suffices
            st = _kernel.observe(S, rl, rn, rc, self.dt, self.xi, self._k_tans[old], table.coef, table.x0,
                                 table.inv_h, table.safe_lo, table.safe_hi, self.groove, self._k_friction,
                                 self._k_gl, self.v_f, self._k_pose_n, self._guess, xi_next, self._k_tans[turn],
                                 self._k_dq, self._th_next, self._k_th, self._k_u, self._Fl, self._k_Pc, m.set_arr)
            if st == _kernel.OK:
                break
            if st == _kernel.OUT_OF_TABLE:          # an end node near the table's end: widen it, again
                g0, g1 = float(self._guess[0]), float(self._guess[-1])     # the kernel's own guesses
                table.ensure(min(g0, g1), max(g0, g1), self.t, self.n)
                continue
            raise SimulationError(f"pymunk chain N = {self.chain.N}: non-finite node positions (blow-up)",
                                  self.t, self.n)
        else:
            raise SimulationError(f"pymunk chain N = {self.chain.N}: the path table does not cover the nodes' "
                                  f"guesses [{self._guess[0]:.6g}, {self._guess[-1]:.6g}] m after rebuilding",
                                  self.t, self.n)
        self.P = self.Z[self.z_node]
        self.tan_c_next = self._tans[turn]
        self.dq, self.Pc, self.th_next, self.xi_next = self._dq, self._Pc, self._th_next, xi_next
        self.th, self.u, self.Fl = self._k_th, self._k_u, self._Fl
        return float(self.xi[0])

    def _observe_numpy(self) -> float:
        """_observe in numpy: planar vectors as complex numbers x + iy (views on the batch rows),
        into reused arrays."""
        m, dt, table = self.model, self.dt, self.table
        S = self.S = m.read()
        Z = self.Z = m.Z                           # x + iy at 3 r, vx + i vy at 3 r + 1
        P = self.P = Z[self.z_node]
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
        p = self.P[-1]
        return float(p.real), float(p.imag)

    def _energy(self):
        """T from the mean of the two half-step velocities around t_n, U at x_n."""
        if self.compiled:        # the drive's work is added to the ledger here (EnergyLedger: .work)
            S = self.S
            T, U, P, dW = _kernel.energy(S, S if self.S_prev is None else self.S_prev, self.w_kin, self.th,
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
            G = _wall_loads(self.model, self.dt)
            tension = None
        return {"f_link": _link_loads(self.chain, G, th), "F_node": _node_lateral(G, th), "tension": tension}

    def _shape(self) -> dict:
        return {"x": self.P.real.copy(), "y": self.P.imag.copy(), "link_angle": self.th.copy()}

    def _check(self):
        th, P = self.th, self.P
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
        t0 = _time.perf_counter()
        m.space.step(dt)
        self.step_seconds += _time.perf_counter() - t0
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

# ----------------------------------------------------------------------------------------------
# the engine contract (multibody.engine)
# ----------------------------------------------------------------------------------------------
from dataclasses import dataclass as _dataclass  # noqa: E402

from .engine import Diagnostics as _Diagnostics, Engine as _Engine  # noqa: E402


@_dataclass(frozen=True)
class PymunkOptions:
    """Settings of the pymunk channel chain (prepare()'s keywords; module docstring).

    channel : 'groove' (node grooves re-aimed at the centreline, default) or 'walls' (literal wall
    polylines and beads); drive : 'torque' or 'rest'; iterations : solver iterations (>= 1);
    error_bias : fraction of a joint error left after 1 s (None: step_error_bias for the grooves,
    ERROR_BIAS for the walls); collision_slop [m]; friction_speed [m/s]
    (None: from dt); safety : default dt = safety * stable_dt (fixed error_bias; the grooves' default: default_dt()); wall_half_width [m] (None: min(l/4,
    2 mm)); wall_segment [m]; force_window [s] (None: one step for grooves, 10 ms for walls);
    record_dt [s] (None: every step); node_mass_fraction : share of the mass on the nodes;
    solver_mode : 'BASELINE' or 'AUTO' (None: SOLVER_MODE[channel])."""

    channel: str = "groove"
    drive: str = "torque"
    iterations: int = ITERATIONS
    error_bias: float | None = None
    collision_slop: float = COLLISION_SLOP
    friction_speed: float | None = None
    safety: float = SAFETY
    wall_half_width: float | None = None
    wall_segment: float = WALL_SEGMENT
    force_window: float | None = None
    record_dt: float | None = None
    node_mass_fraction: float = NODE_MASS_FRACTION
    solver_mode: str | None = None

    def __post_init__(self):
        require(self.channel in CHANNELS, "channel", self.channel, "'groove' or 'walls'")
        require(self.drive in DRIVES, "drive", self.drive, "'torque' or 'rest'")
        require(isinstance(self.iterations, (int, np.integer)) and not isinstance(self.iterations, bool)
                and self.iterations >= 1, "iterations", self.iterations, "an integer >= 1")
        require(self.error_bias is None or 0.0 < float(self.error_bias) < 1.0, "error_bias", self.error_bias,
                "in (0, 1) or None")
        require(0 < float(self.safety) <= 1, "safety", self.safety, "in (0, 1]")
        require(self.solver_mode is None or self.solver_mode in SOLVER_MODES, "solver_mode", self.solver_mode,
                "'BASELINE', 'AUTO' or None")


class PymunkEngine(_Engine):
    """pymunk (Chipmunk 2D) chain in a frictionless-walled channel: the channel problems of Section 3."""

    name = "pymunk"
    kinds = ("channel",)
    default_layout = "end-corrected"
    Options = PymunkOptions
    dt_limit_reason = ("the joint springs' explicit limit, and with a fixed error_bias the joint solver's "
                       "error-correction bound (multibody.pymunk_channel.stable_dt)")

    def versions(self) -> dict:
        return {"pymunk": pymunk.version, "chipmunk": pymunk.chipmunk_version, "numba": _kernel.VERSION}

    def _rule(self, problem, settings, options):
        return _dt_rule(build_chain(problem.rod, settings.N, settings.layout), problem.rod, options.channel,
                        options.iterations, options.error_bias, options.safety, options.friction_speed)

    def stable_dt(self, problem, settings, options) -> float:
        return self._rule(problem, settings, options)[0]

    def default_dt(self, problem, settings, options) -> float:
        return self._rule(problem, settings, options)[1]

    def prepare(self, problem, settings, options):
        kw = {f: getattr(options, f) for f in options.__dataclass_fields__}
        return prepare(problem, settings.N, layout=settings.layout, dt=settings.dt, t_end=settings.t_end,
                       snapshot_times=settings.snapshot_times, progress=settings.progress, **kw)

    def diagnostics(self, trajectory) -> _Diagnostics:
        d = dict(trajectory.diagnostics or {})
        return _Diagnostics(energy_balance=float(d.get("energy_balance", math.nan)),
                            max_joint_gap=float(d.get("max_joint_gap", math.nan)),
                            wall_seconds=float(d.get("wall_seconds", math.nan)), steps=int(d.get("steps", 0)),
                            stall_time=None, extra=d)
