"""The 2-PUS+RR ankle robot as a MuJoCo model, generated from its geometry, masses and actuator.

Bodies (world frame of the thesis: Y up along the post, gravity along -Y):

* the **platform** hangs on the RR joint at O: a hinge about Y (psi_y), then a
  hinge about X (psi_x, mode 1) or Z (psi_z, mode 2), in the order of the
  rotation R = R_y R_x or R_y R_z the kinematics uses. Mode 2 as built
  (``lock_psi_y``, thesis §5.4) has no psi_y hinge;
* each **carriage** slides along Z on its guide at (x_A, -c): a slide joint
  whose position is the actuator coordinate q_i, driven by a motor actuator;
* each **rod** hangs on its carriage by a universal joint (two hinges
  perpendicular to the rod) and meets the platform point B_i at a spherical
  joint, closed by a ``connect`` equality constraint.

The actuator model (6.8), ``J_eq q'' = -alpha q' + beta u - p xi``, divided
by p, is ``(J_m/p^2 + m) q'' = -(alpha/p) q' + (beta/p) u - xi``: the carriage
mass m is the body's, the rotor's reflected inertia J_m/p^2 is the slide
joint's ``armature``, alpha/p its ``damping`` (back-emf and friction), and the
actuator's gear is beta/p (N per volt), with the supply's +-12 V as control
range. Masses and inertias are the documented estimates of
:data:`rehabkit.mechanisms.ankle.statics.PROTOTYPE_MASSES` (spec §1.6).

Loads: gravity on every body; the passive ankle torque M_P(psi_x) about X on
the platform (applied each step by the plant); the leg load F_P = 157 N along
-Y acts through the fixed point O, so it has no generalized force on any
joint and only loads the post: it is not applied (it changes no motion and no
actuator force).

Constraint settings (why they are not MuJoCo's defaults): the default
``solref`` (0.02 s, damping ratio 1) lets each closed loop sag by millimetres
under the leg's torque. The loops are made stiff: ``solimp`` at MuJoCo's
largest impedance (0.9999) and ``solref`` at the deadbeat limit of the step
(time constant 2 dt, ratio 1), with the Euler integrator (implicit in the joint
damping). What remains is the constraint's regularisation, (1 - d)/d times its
inverse effective mass, which is large at the tip of a 5-g rod: at a 1-ms step
the loops close to 7e-6 m under the flexion loads (about 100 N per rod). The
error scales with the time constant squared, so the model steps at 0.25 ms
(four steps per 1-ms control period, the command held): about 4e-7 m, tested
over a 60-s session.
"""

from __future__ import annotations

import math

import numpy as np

from rehabkit.actuators.dc_motor import ScrewActuator
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_mode, check_pose
from rehabkit.mechanisms.ankle.kinematics import platform_points, solve_inverse_kinematics
from rehabkit.mechanisms.ankle.statics import GRAVITY, PROTOTYPE_MASSES, AnkleMassModel
from rehabkit.multibody.engine import MujocoModel, check_timestep, mjcf_header, substeps_per_period

__all__ = ["ankle_mjcf", "build_ankle", "set_ankle_pose", "rod_frames", "TIMESTEP", "SOLIMP"]

#: MuJoCo's step (s): four per 1-ms control period (see the module docstring).
TIMESTEP = 2.5e-4
#: The largest impedance MuJoCo allows (mjMAXIMP); the time constant of ``solref`` is 2 timesteps.
SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)


#: A three-quarter view with Y (the post) up: from the front right, slightly above.
_CAMERA_POS = np.array([0.42, 0.16, 0.40])
_CAMERA_TARGET = np.array([0.0, -0.03, 0.06])


def _camera_axes() -> np.ndarray:
    """The camera's image x and y axes (MuJoCo ``xyaxes``), with the world's Y up in the picture."""
    forward = _CAMERA_TARGET - _CAMERA_POS
    x = np.cross(forward, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, forward)
    return np.concatenate([x, y / np.linalg.norm(y)])


def _vec(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def rod_frames(geometry: AnkleGeometry, mode) -> tuple[np.ndarray, np.ndarray]:
    """Home rod directions ``d0`` (2, 3) and universal-joint axes ``(e1, e2)`` (2, 2, 3), (e1, e2, d0) right-handed."""
    m = check_mode(geometry, mode)
    q = solve_inverse_kinematics(geometry, m, np.zeros(3))
    d0 = (geometry.home_points - geometry.guide_points(q)) / geometry.rod_lengths[:, None]
    axes = np.zeros((2, 2, 3))
    for i in range(2):
        e1 = np.cross([0.0, 0.0, 1.0], d0[i])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(d0[i], e1)
        axes[i] = (e1, e2)
    return d0, axes


def ankle_mjcf(
    geometry: AnkleGeometry,
    mode=1,
    masses: AnkleMassModel = PROTOTYPE_MASSES,
    actuator: ScrewActuator | None = None,
    lock_psi_y: bool | None = None,
    timestep: float = TIMESTEP,
    solref: tuple[float, float] | None = None,
    solimp: tuple[float, ...] = SOLIMP,
    include_motor: bool = True,
) -> str:
    """The MJCF text of the ankle robot (see the module docstring). ``lock_psi_y`` defaults to True in mode 2;
    ``solref`` to (2 timestep, 1). ``include_motor=False`` leaves the motor's reflected inertia and damping
    out of the slider joints (the mechanism alone, as the Newton-Euler inverse dynamics sees it)."""
    timestep = check_timestep(timestep)
    solref = (2.0 * timestep, 1.0) if solref is None else solref
    m = check_mode(geometry, mode)
    lock = (m is OperatingMode.MODE_2) if lock_psi_y is None else bool(lock_psi_y)
    if lock and m is not OperatingMode.MODE_2:
        from rehabkit.errors import InvalidParameterError

        raise InvalidParameterError("the psi_y lock belongs to mode 2 (the built robot's inversion/eversion mode)")
    act = ScrewActuator() if actuator is None else actuator
    p = act.p
    d0, axes = rod_frames(geometry, m)
    i5 = np.asarray(masses.platform_inertia, dtype=float)
    second = "psi_x" if m is OperatingMode.MODE_1 else "psi_z"
    second_axis = (1, 0, 0) if m is OperatingMode.MODE_1 else (0, 0, 1)
    invisible = 'contype="0" conaffinity="0"'
    platform = f"""
        <body name="platform">
          <joint name="{second}" type="hinge" axis="{_vec(second_axis)}"/>
          <inertial pos="{_vec(masses.platform_cog)}" mass="{masses.platform_mass:.17g}"
                    fullinertia="{_vec([i5[0, 0], i5[1, 1], i5[2, 2], i5[0, 1], i5[0, 2], i5[1, 2]])}"/>
          <geom type="box" pos="0 0.006 {0.55 * geometry.home_points[0, 2]:.6g}"
                size="{abs(geometry.home_points[0, 0]) * 1.15:.6g} 0.004 {0.6 * geometry.home_points[0, 2]:.6g}"
                rgba="0.3 0.5 0.8 0.9" {invisible}/>
          <geom type="capsule" fromto="0 0 0 0 0 {geometry.home_points[0, 2]:.6g}" size="0.006" {invisible}/>
          <site name="B1" pos="{_vec(geometry.home_points[0])}" size="0.006"/>
          <site name="B2" pos="{_vec(geometry.home_points[1])}" size="0.006"/>
        </body>"""
    if lock:
        rr = platform
    else:
        rr = f"""
      <body name="rr_yaw">
        <joint name="psi_y" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>{platform}
      </body>"""
    armature, damping = (act.rotor_inertia / p**2, act.alpha / p) if include_motor else (0.0, 0.0)
    legs = []
    for i in range(2):
        rod_l = geometry.rod_lengths[i]
        d = d0[i]
        cog = d * rod_l * masses.rod_cog_fraction
        it = masses.rod_transverse_inertia * (np.eye(3) - np.outer(d, d)) + 1e-9 * np.outer(d, d)
        legs.append(f"""
    <body name="carriage{i + 1}" pos="{geometry.guide_x[i]:.17g} {-geometry.c:.17g} 0">
      <joint name="slider{i + 1}" type="slide" axis="0 0 1" armature="{armature:.17g}" damping="{damping:.17g}"/>
      <inertial pos="0 0 0" mass="{act.carriage_mass:.17g}" diaginertia="1e-5 1e-5 1e-5"/>
      <geom type="box" size="0.015 0.015 0.02" rgba="0.6 0.6 0.6 1" {invisible}/>
      <body name="rod{i + 1}">
        <joint name="u{i + 1}a" type="hinge" axis="{_vec(axes[i, 0])}"/>
        <joint name="u{i + 1}b" type="hinge" axis="{_vec(axes[i, 1])}"/>
        <inertial pos="{_vec(cog)}" mass="{max(masses.rod_mass, 1e-6):.17g}"
                  fullinertia="{_vec([it[0, 0], it[1, 1], it[2, 2], it[0, 1], it[0, 2], it[1, 2]])}"/>
        <geom type="capsule" fromto="0 0 0 {_vec(d * rod_l)}" size="0.004" rgba="0.8 0.4 0.2 1" {invisible}/>
        <site name="rod_end{i + 1}" pos="{_vec(d * rod_l)}" size="0.004"/>
      </body>
    </body>""")
    sr, si = _vec(solref), _vec(solimp)
    name = f"ankle-2PUS-RR-{geometry.name}-mode{int(m)}{'-locked' if lock else ''}"
    return (
        mjcf_header(name, timestep, "Euler", GRAVITY)
        + f"""
  <worldbody>
    <light pos="0.3 0.8 0.6" dir="-0.3 -0.8 -0.6" diffuse="0.8 0.8 0.8"/>
    <light pos="-0.4 0.5 0.5" dir="0.4 -0.5 -0.5" diffuse="0.4 0.4 0.4"/>
    <camera name="view" pos="{_vec(_CAMERA_POS)}" xyaxes="{_vec(_camera_axes())}"/>
    <geom type="cylinder" fromto="0 -0.12 0 0 -0.005 0" size="0.01" rgba="0.4 0.4 0.4 1"
          {invisible}/>{rr}{"".join(legs)}
  </worldbody>
  <equality>
    <connect site1="rod_end1" site2="B1" solref="{sr}" solimp="{si}"/>
    <connect site1="rod_end2" site2="B2" solref="{sr}" solimp="{si}"/>
    <joint name="seize1" joint1="slider1" polycoef="0 1 0 0 0" active="false" solref="{sr}" solimp="{si}"/>
    <joint name="seize2" joint1="slider2" polycoef="0 1 0 0 0" active="false" solref="{sr}" solimp="{si}"/>
  </equality>
  <actuator>
    <motor name="motor1" joint="slider1" gear="{act.beta / p:.17g}" ctrllimited="true"
           ctrlrange="{-act.voltage_limit:g} {act.voltage_limit:g}"/>
    <motor name="motor2" joint="slider2" gear="{act.beta / p:.17g}" ctrllimited="true"
           ctrlrange="{-act.voltage_limit:g} {act.voltage_limit:g}"/>
  </actuator>
</mujoco>
"""
    )


def build_ankle(geometry: AnkleGeometry, mode=1, **kwargs) -> MujocoModel:
    """Compile :func:`ankle_mjcf` and record the joint, site and body indices the adapters need."""
    import mujoco

    xml = ankle_mjcf(geometry, mode, **kwargs)
    mm = MujocoModel.from_xml(xml)
    model = mm.model
    names = {}
    for j in range(model.njnt):
        names[mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)] = j
    info = {
        "geometry": geometry,
        "mode": check_mode(geometry, mode),
        "qpos": {n: int(model.jnt_qposadr[j]) for n, j in names.items()},
        "dof": {n: int(model.jnt_dofadr[j]) for n, j in names.items()},
        "sites": {
            n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n) for n in ("B1", "B2", "rod_end1", "rod_end2")
        },  # fmt: skip
        "platform_body": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "platform"),
        "locked": "psi_y" not in names,
        "seize_eq": [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"seize{i}") for i in (1, 2)],
    }
    mm.info.update(info)
    return mm


def set_ankle_pose(mm: MujocoModel, angles, rates=None) -> None:
    """Put the model at platform angles (rad) with the sliders and rods assembled exactly (and the rates)."""
    import mujoco

    info = mm.info
    g, m = info["geometry"], info["mode"]
    a = check_pose(g, m, angles, allow_beyond_range=True)
    q = solve_inverse_kinematics(g, m, a, allow_beyond_range=True)
    d0, axes = rod_frames(g, m)
    data = mm.data
    mujoco.mj_resetData(mm.model, data)
    qa = info["qpos"]
    if not info["locked"]:
        data.qpos[qa["psi_y"]] = a[1]
    second = "psi_x" if m is OperatingMode.MODE_1 else "psi_z"
    data.qpos[qa[second]] = a[0] if m is OperatingMode.MODE_1 else a[2]
    pts = platform_points(g, a)
    guide = g.guide_points(q)
    for i in range(2):
        data.qpos[qa[f"slider{i + 1}"]] = q[i]
        d = (pts[i] - guide[i]) / g.rod_lengths[i]
        e1, e2 = axes[i]
        # d = sin(t2) e1 + cos(t2) (cos(t1) d0 - sin(t1) e2) for hinge t1 about e1, then t2 about e2
        t2 = math.asin(float(np.clip(d @ e1, -1.0, 1.0)))
        t1 = math.atan2(-float(d @ e2), float(d @ d0[i]))
        data.qpos[qa[f"u{i + 1}a"]] = t1
        data.qpos[qa[f"u{i + 1}b"]] = t2
    if rates is not None:
        from rehabkit.mechanisms.ankle.kinematics import slider_motion

        r = np.asarray(rates, dtype=float)
        sm = slider_motion(g, m, a[None, :], r[None, :], np.zeros((1, 3)))[0]
        dq = info["dof"]
        if not info["locked"]:
            data.qvel[dq["psi_y"]] = r[1]
        data.qvel[dq[second]] = r[0] if m is OperatingMode.MODE_1 else r[2]
        for i in range(2):
            data.qvel[dq[f"slider{i + 1}"]] = sm[2 + i]
    mujoco.mj_forward(mm.model, data)


# --- the plant adapter: MuJoCo stepped from inside the compiled loop --------------------------------

from numba import njit  # noqa: E402

from rehabkit.mechanisms.ankle.kinematics import _rotate_mode  # noqa: E402
from rehabkit.mechanisms.ankle.plant import det_a_of_pose, passive_torque_value  # noqa: E402
from rehabkit.multibody.engine import mujoco_library  # noqa: E402

_MJ_STEP = mujoco_library().mj_step

# index layout of the adapter's ``idx`` array
_I_SLIDER_QPOS, _I_SLIDER_DOF, _I_PSI_Y, _I_SECOND, _I_BODY, _I_SITES, _I_SEIZE = 0, 2, 4, 5, 6, 7, 11


@njit(cache=False)
def mujoco_ankle_plant_step(t, dt, x, u, params, work, aux):
    """One control period of the MuJoCo plant: voltages to the motors, M_P on the platform, ``mj_step``.

    ``params``: (model address, data address, qpos, qvel, ctrl, xfrc_applied, site_xpos, qfrc_constraint,
    eq_active, eq_data, idx, stall_time (2,), mp_coeffs, passive, home, guide_x, c, rods, mode, det_scale);
    the arrays are views of the bindings' own ``mjData``/``mjModel`` buffers. ``work``: (pts (2, 3),).
    Writes ``x`` = (q1, q2, q1', q2') after the step and ``aux`` 0-6 and 11 (see
    :mod:`rehabkit.mechanisms.ankle.plant`); the loads are the constraint forces on the sliders during the
    step, the closure error that at its start.
    """
    (mp, dp, qpos, qvel, ctrl, xfrc, site_xpos, qfrc_c, eq_active, eq_data, idx, stall_time, mp_coeffs, passive,
     home, guide_x, c, rods, mode, det_scale, substeps) = params  # fmt: skip
    pts = work[0]
    for j in range(2):
        ctrl[j] = u[j]
        if t >= stall_time[j] and not eq_active[idx[_I_SEIZE + j]]:  # a seized actuator: lock the slider
            eq_data[idx[_I_SEIZE + j], 0] = qpos[idx[_I_SLIDER_QPOS + j]]
            eq_active[idx[_I_SEIZE + j]] = True
    worst = 0.0
    for _ in range(substeps):
        psi_x = qpos[idx[_I_SECOND]] if mode == 1 else 0.0  # M_P follows psi_x from step to step
        xfrc[idx[_I_BODY], 3] = passive * passive_torque_value(mp_coeffs, psi_x)  # about X, as in (4.79)
        _MJ_STEP(mp, dp)
        for i in range(2):  # the closure error at the start of each MuJoCo step
            s_b, s_r = idx[_I_SITES + i], idx[_I_SITES + 2 + i]
            e = 0.0
            for k in range(3):
                dd = site_xpos[s_b, k] - site_xpos[s_r, k]
                e += dd * dd
            worst = max(worst, math.sqrt(e))
    aux[11] = worst
    finite = True
    for j in range(2):
        x[j] = qpos[idx[_I_SLIDER_QPOS + j]]
        x[2 + j] = qvel[idx[_I_SLIDER_DOF + j]]
        aux[3 + j] = -qfrc_c[idx[_I_SLIDER_DOF + j]]
        if not (math.isfinite(x[j]) and math.isfinite(x[2 + j])):
            finite = False
    a = qpos[idx[_I_PSI_Y]] if idx[_I_PSI_Y] >= 0 else 0.0
    b = qpos[idx[_I_SECOND]]
    aux[0] = b if mode == 1 else 0.0
    aux[1] = a
    aux[2] = b if mode == 2 else 0.0
    k1 = 0 if mode == 1 else 1
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    if mode == 1:  # _rotate_mode takes (psi_x, psi_y) in mode 1 and (psi_y, psi_z) in mode 2
        ca, sa, cb, sb = cb, sb, ca, sa
    for i in range(2):
        p0, p1, p2, _, _, _, _, _, _ = _rotate_mode(k1, ca, sa, cb, sb, home[i, 0], home[i, 1], home[i, 2])
        pts[i, 0], pts[i, 1], pts[i, 2] = p0, p1, p2
    aux[5] = det_a_of_pose(pts, x[:2], guide_x, c, rods, mode) / det_scale
    aux[6] = 0.0 if finite else 1.0


def mujoco_plant_args(mm: MujocoModel, faults_stall_time: np.ndarray, passive_torque: bool, det_scale: float,
                      dt: float = 1e-3):  # fmt: skip
    """``(plant_step, params, work)`` of :func:`mujoco_ankle_plant_step` for the loop."""
    from rehabkit.mechanisms.ankle.statics import PASSIVE_TORQUE_COEFFICIENTS

    info, data, model = mm.info, mm.data, mm.model
    g, m = info["geometry"], info["mode"]
    qa, dof = info["qpos"], info["dof"]
    second = "psi_x" if m is OperatingMode.MODE_1 else "psi_z"
    idx = np.zeros(13, dtype=np.int64)
    idx[_I_SLIDER_QPOS : _I_SLIDER_QPOS + 2] = [qa["slider1"], qa["slider2"]]
    idx[_I_SLIDER_DOF : _I_SLIDER_DOF + 2] = [dof["slider1"], dof["slider2"]]
    idx[_I_PSI_Y] = qa.get("psi_y", -1)
    idx[_I_SECOND] = qa[second]
    idx[_I_BODY] = info["platform_body"]
    s = info["sites"]
    idx[_I_SITES : _I_SITES + 4] = [s["B1"], s["B2"], s["rod_end1"], s["rod_end2"]]
    idx[_I_SEIZE : _I_SEIZE + 2] = info["seize_eq"]
    params = (
        mm.model_address, mm.data_address, data.qpos, data.qvel, data.ctrl, data.xfrc_applied, data.site_xpos,
        data.qfrc_constraint, data.eq_active, model.eq_data, idx, np.asarray(faults_stall_time, dtype=float),
        np.array(PASSIVE_TORQUE_COEFFICIENTS), 1.0 if passive_torque else 0.0, g.home_points, g.guide_x, g.c,
        g.rod_lengths, int(m), float(det_scale), substeps_per_period(model, dt),
    )  # fmt: skip
    return mujoco_ankle_plant_step, params, (np.zeros((2, 3)),)


__all__ += ["mujoco_ankle_plant_step", "mujoco_plant_args"]
