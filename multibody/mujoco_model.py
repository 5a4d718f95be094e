"""The chain on the plane as a MuJoCo model you can open: an mjSpec / MJCF file.

build_spec() builds the fixed-frame chains ('contact': anisotropic skate contact; 'native': the drag
chain with no per-step Python) with visual capsules and the drive as position actuators on the
bending tendons; export() writes a case's model with a keyframe holding its initial state. The
solver settings of every MuJoCo model of the project (SOLVER, set_options) live here. SI units.
"""
from __future__ import annotations

import math

import numpy as np
import mujoco

from ..continuum.rod import G_ACCEL, require

# The solver settings of every compiled model, recorded in each run's params: Newton (MuJoCo's
# default; CG gives the same runs here) to a tight tolerance. The drag model's axial Coulomb
# friction is joint frictionloss: its rows relax in FRICTION_TIMECONST dt (with MuJoCo's default
# 0.02 s a stop takes ~0.1 s) and noslip post-processing removes the soft rows' creep once stuck.
# The skates' elliptic-cone friction rows are soft: a stuck skate creeps at ~R f / b (R = the normal
# row's R / impratio; noslip does not act on these rows). impratio 100 makes the native chain's stop
# as clean as the re-aimed model's (docs/chains-free-path.md 1.6); the contact model's stuck chain
# still creeps above the stall speed with 100 and stalls at its stop with 1e4, while its slip when
# sliding and the budget's thresholds do not change (1.4).
SOLVER = {"integrator": "discrete", "solver": "newton", "tolerance": 1e-10, "iterations": 100,
          "ls_iterations": 50, "ls_tolerance": 0.01, "noslip_tolerance": 1e-10}
NOSLIP_ITERATIONS = {"drag": 3, "contact": 0, "native": 0}
IMPRATIO = {"drag": 1.0, "contact": 1e4, "native": 100.0}
CONE = {"drag": "pyramidal", "contact": "elliptic", "native": "elliptic"}
FRICTION_TIMECONST = 2.0   # x dt: relaxation time of the frictionloss rows (MuJoCo's floor, 2 dt)
MIN_MU = 1e-5              # MuJoCo clamps friction coefficients to mjMINMU = 1e-5
MODELS = ("contact", "native")

_HINGE, _SLIDE = mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE


def solver_settings(friction: str) -> dict:
    """The solver options a model of this friction model is compiled with (and the library version)."""
    out = dict(SOLVER, noslip_iterations=NOSLIP_ITERATIONS[friction], cone=CONE[friction],
               impratio=IMPRATIO[friction], mujoco=mujoco.__version__)
    if friction == "drag":
        out["frictionloss_timeconst_dt"] = FRICTION_TIMECONST
    return out


def set_options(opt, dt: float, friction: str) -> None:
    """Write SOLVER (and the friction model's gravity, contact flag, cone, noslip) into spec.option."""
    s = solver_settings(friction)
    opt.timestep = float(dt)
    opt.integrator = getattr(mujoco.mjtIntegrator, "mjINT_" + s["integrator"].upper())
    opt.solver = getattr(mujoco.mjtSolver, "mjSOL_" + s["solver"].upper())
    for name in ("tolerance", "iterations", "ls_iterations", "ls_tolerance", "noslip_tolerance", "impratio",
                 "noslip_iterations"):
        setattr(opt, name, s[name])
    opt.cone = getattr(mujoco.mjtCone, "mjCONE_" + s["cone"].upper())
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET   # a blow-up must stop, not reset
    if friction == "drag":
        opt.gravity = [0.0, 0.0, 0.0]
        opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    else:
        opt.gravity = [0.0, 0.0, -G_ACCEL]


def _quat_z(phi: float) -> list:
    return [math.cos(0.5 * phi), 0.0, 0.0, math.sin(0.5 * phi)]


def build_spec(chain, dt: float, kind: str, c_lat: float, contact_opts: dict, theta0, centre0) -> mujoco.MjSpec:
    """The chain's spec with its body frames along the initial links (angles theta0, centres centre0).

    Per link: a body with slides along the frame's x, y, z and a hinge about z (in that order), a
    visual capsule, a tilted skate capsule touching the ground through a condim-3 <pair> (friction
    [mu along, mu_lat across]; 'native': [mu, MIN_MU], the lateral no-slip being a drag actuator).
    Links joined by site <connect> constraints; bending tendons th_{j+1} - th_j driven by position
    actuators bend{j} (kp = c_j, bias [0, -kp, 0]; ctrl = rest angle minus the frames' turn); 'native'
    adds, per link, an actuator lat{i} on the site mid{i} along the link's left normal with affine
    velocity bias -c_lat l (implicit in the step)."""
    require(kind in MODELS, "model", kind, "one of " + ", ".join(MODELS))
    N, l, co = chain.N, chain.link_lengths.astype(float), contact_opts
    spec = mujoco.MjSpec()
    spec.modelname = f"activerod-chain-{kind}"
    spec.compiler.degree = False          # angles in radians
    set_options(spec.option, dt, kind)
    vis = 0.01 * chain.rod.L              # visual radius [m]
    spec.worldbody.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], contype=0,
                            conaffinity=0, rgba=[0.85, 0.85, 0.8, 1.0])
    for i in range(N):
        _add_link(spec, chain, i, float(theta0[i]), centre0[i], co, vis)
    for j in range(N - 1):
        e = spec.add_equality(type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_SITE,
                              name1=f"head{j}", name2=f"tail{j + 1}")
        e.solref = [2 * dt, 1.0]
        e.solimp = [0.9999, 0.9999, 0.001, 0.5, 2.0]
        t = spec.add_tendon(name=f"bend{j}")
        t.wrap_joint(f"th{j + 1}", 1.0)
        t.wrap_joint(f"th{j}", -1.0)
    c = chain.joint_stiffness.astype(float)
    for j in range(N - 1):
        a = spec.add_actuator(name=f"bend{j}", target=f"bend{j}", trntype=mujoco.mjtTrn.mjTRN_TENDON,
                              gaintype=mujoco.mjtGain.mjGAIN_FIXED, biastype=mujoco.mjtBias.mjBIAS_AFFINE)
        a.gainprm[0] = float(c[j])
        a.biasprm[:3] = [0.0, -float(c[j]), 0.0]
    if kind == "native":
        for i in range(N):
            a = spec.add_actuator(name=f"lat{i}", target=f"mid{i}", trntype=mujoco.mjtTrn.mjTRN_SITE,
                                  gear=[0, 1, 0, 0, 0, 0], biastype=mujoco.mjtBias.mjBIAS_AFFINE)
            a.gainprm[0] = 0.0
            a.biasprm[:3] = [0.0, 0.0, -float(c_lat * l[i])]
    mu_lat = MIN_MU if kind == "native" else co["mu_lat"]
    for i in range(N):
        # MuJoCo clamps friction to MIN_MU: a frictionless rod (gamma = 0) slides with that residue
        spec.add_pair(name=f"pair{i}", geomname1=f"skate{i}", geomname2="ground", condim=3,
                      friction=[max(co["mu"], MIN_MU), mu_lat, 0.0, 0.0, 0.0],
                      solref=[co["timeconst"], 1.0], solimp=list(co["solimp"]))
    return spec


def link_inertia_and_ends(b, i: int, mass: float, inertia: float, li: float) -> None:
    """Link body i's inertia (centred, the planar moment on every axis, at least 1e-12 kg m^2 so that
    MuJoCo accepts it) and its end sites tail{i}, head{i} at -+li/2 along the body's x."""
    b.explicitinertial = True
    b.mass = float(mass)
    b.ipos = [0.0, 0.0, 0.0]
    Ii = max(float(inertia), 1e-12)
    b.inertia = [Ii, Ii, Ii]
    b.add_site(name=f"tail{i}", pos=[-0.5 * li, 0.0, 0.0])
    b.add_site(name=f"head{i}", pos=[0.5 * li, 0.0, 0.0])


def _add_link(spec, chain, i, phi, centre, co, vis):
    li = float(chain.link_lengths[i])
    r, h, tilt = co["skate_radius"], co["skate_half_length"], co["skate_tilt"]
    b = spec.worldbody.add_body(name=f"link{i}", pos=[float(centre[0]), float(centre[1]), r], quat=_quat_z(phi))
    for name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0]), ("z", [0, 0, 1])):
        b.add_joint(name=f"{name}{i}", type=_SLIDE, axis=axis)
    b.add_joint(name=f"th{i}", type=_HINGE, axis=[0, 0, 1])
    link_inertia_and_ends(b, i, chain.link_mass[i], chain.link_inertia[i], li)
    b.add_site(name=f"mid{i}", pos=[0.0, 0.0, 0.0])
    along_x = np.zeros(4)
    mujoco.mju_axisAngle2Quat(along_x, np.array([0.0, 1.0, 0.0]), math.pi / 2)
    # the link as you see it: a capsule along the link, no collisions, no mass
    b.add_geom(name=f"body{i}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[vis, 0.5 * li, 0],
               pos=[0.0, 0.0, vis - r], quat=along_x.tolist(), contype=0, conaffinity=0, mass=0.0, density=0.0, group=1,
               rgba=[0.2, 0.5, 0.3, 1.0])
    # a mini capsule along the link axis, tilted up by `tilt` so that only its rear cap touches
    # the plane, below the link centre: one contact per link, first friction axis along the link
    quat = np.zeros(4)
    mujoco.mju_axisAngle2Quat(quat, np.array([0.0, 1.0, 0.0]), math.pi / 2 - tilt)
    b.add_geom(name=f"skate{i}", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[r, h, 0],
               pos=[h * math.cos(tilt), 0.0, h * math.sin(tilt)], quat=quat.tolist(),
               contype=0, conaffinity=0, mass=0.0, density=0.0, group=3)


def add_keyframe(spec, data, name: str = "initial") -> None:
    """A keyframe holding data's state (qpos, qvel, ctrl) at its time."""
    spec.add_key(name=name, time=float(data.time), qpos=data.qpos.tolist(), qvel=data.qvel.tolist(),
                 ctrl=data.ctrl.tolist())


#: the model a file holds for each friction model of a run: the re-aimed drag model turns its body
#: frames every step, which no static file holds, so its file is the MuJoCo-native drag chain
FILE_MODEL = {"drag": "native", "contact": "contact"}


def export(problem, N: int, path, layout: str = "uniform", friction: str = "contact", **options) -> dict:
    """Write the model of `problem`'s chain (N links) as an MJCF file with its initial state as the
    keyframe 'initial'. friction 'contact': the contact model that MujocoEngine runs; 'native': the
    MuJoCo-native drag chain (the re-aimed drag model turns its body frames every step, which no
    static file holds). options: prepare()'s (c_lat, dt, contact_options). Returns what the file
    holds (path, model, N, nq, nu, dt)."""
    from .mujoco_plane import prepare
    require(friction in MODELS, "friction", friction, "one of " + ", ".join(MODELS))
    pc = prepare(problem, N, layout, friction, **options).pc
    with open(path, "w") as fh:
        fh.write(pc.xml)          # the model the run steps, keyframe included (PlaneChain.freeze)
    return {"path": str(path), "model": friction, "N": int(N), "nq": int(pc.model.nq), "nu": int(pc.model.nu),
            "dt": float(pc.model.opt.timestep)}
