"""Compiled MuJoCo plant of the ankle robot and its loop kernels (the parameters: :mod:`rehabkit.multibody.ankle`)."""

from __future__ import annotations

import math

from numba import njit

from rehabkit.mechanisms.ankle._kinematics_kernels import rotate_mode
from rehabkit.mechanisms.ankle._loop_kernels import (
    ankle_stop,
    ankle_supervisor,
    backstepping_eso_controller,
    coulomb_friction,
    det_a_of_pose,
    encoder_sensor,
    locked_ankle_stop,
    locked_backstepping_eso_controller,
    locked_encoder_sensor,
    locked_supervisor,
    passive_torque_value,
    terminal_voltage,
)
from rehabkit.mechanisms.ankle.signals import Aux, Platform
from rehabkit.multibody._engine_kernels import call_mj_step
from rehabkit.patient._kernels import patient_torque_into
from rehabkit.sim._loop_kernels import advance

__all__ = ["mujoco_ankle_plant_step", "advance_mujoco_mode_1", "advance_mujoco_mode_2_locked"]


@njit(cache=True, inline="always")
def _friction_control(j, v, control, load, p):
    """The drive train's and the thread's Coulomb friction on slider ``j``, as control (the motor's units).

    Moving: the friction of :func:`~rehabkit.mechanisms.ankle._loop_kernels.coulomb_friction` against the
    motion. At rest (below 10 um/s): it cancels the net force of the motor and the load of the period
    before up to that friction (static friction holds the carriage), and opposes the rest.
    """
    drv = p.drive
    per_control = p.control_force  # N per unit of control
    if abs(v) > 1e-5:
        direction = 1.0 if v > 0.0 else -1.0
        return -direction * coulomb_friction(j, direction, load, drv) / drv.gain_xi[j] / per_control
    net = control * per_control - load
    direction = 1.0 if net > 0.0 else -1.0
    fc = coulomb_friction(j, direction, load, drv) / drv.gain_xi[j]
    if abs(net) <= fc:
        return -net / per_control
    return -direction * fc / per_control


@njit(cache=True, _nrt=False)
def mujoco_ankle_plant_step(t, dt, x, u, params, work, aux):
    """One control period of the MuJoCo plant: voltages to the motors, M_P on the platform, ``mj_step``.

    ``params`` is a :class:`~rehabkit.multibody.ankle.MujocoAnkleParams` whose arrays are views of the
    bindings' own ``mjData``/``mjModel`` buffers. Writes ``x`` = (q1, q2, q1', q2') after the step and
    the plant's ``aux`` (:class:`~rehabkit.mechanisms.ankle.signals.Aux`); the loads are the constraint
    forces on the sliders during the step, the closure error the largest at the start of a MuJoCo step.
    """
    p = params
    ix = p.index
    qpos, qvel = p.qpos, p.qvel
    kin = p.kin
    mode = kin.mode
    pts = work.pts
    drv = p.drive
    for j in range(2):
        if t >= p.stall_time[j] and not p.eq_active[ix.seize[j]]:  # a seized actuator: lock the slider
            p.eq_data[ix.seize[j], 0] = qpos[ix.slider_qpos[j]]
            p.eq_active[ix.seize[j]] = True
    worst = 0.0
    decay = p.current_decay
    tau = work.patient[1:4]
    h = dt / p.substeps
    for step in range(p.substeps):
        psi_x = qpos[ix.second] if mode == 1 else 0.0  # M_P follows psi_x from step to step
        p.xfrc_applied[ix.platform_body, 3] = p.passive * passive_torque_value(p.mp_coeffs, psi_x)  # about X (4.79)
        if p.patient.enabled != 0.0:  # the patient's generalised torques on the hinges, from step to step
            a = qpos[ix.psi_y] if ix.psi_y >= 0 else 0.0
            wa = p.qvel[ix.psi_y_dof] if ix.psi_y_dof >= 0 else 0.0
            b, wb = qpos[ix.second], p.qvel[ix.second_dof]
            work.patient[0] = t + step * h
            if mode == 1:
                patient_torque_into(t + step * h, b, a, 0.0, wb, wa, 0.0, p.patient, tau)
                p.qfrc_applied[ix.second_dof] = tau[0]
            else:
                patient_torque_into(t + step * h, 0.0, a, b, 0.0, wa, wb, p.patient, tau)
                p.qfrc_applied[ix.second_dof] = tau[2]
            if ix.psi_y_dof >= 0:
                p.qfrc_applied[ix.psi_y_dof] = tau[1]
        for j in range(2):
            bridge = int(u[2 + j])
            v = qvel[ix.slider_dof[j]]
            volts = terminal_voltage(u[j], bridge, drv)
            if p.electrical != 0.0:  # each armature current over the step, the carriage's speed held
                if math.isnan(volts):  # coasting
                    x[4 + j] = 0.0
                else:
                    target = (volts - drv.ke_p[j] * v) * drv.inv_r[j]
                    x[4 + j] = decay * x[4 + j] + (1.0 - decay) * target
                control = x[4 + j]
            else:  # (6.8) with L_a = 0: the control is the voltage (0 braking or coasting)
                control = 0.0 if math.isnan(volts) else volts
            p.ctrl[j] = control + _friction_control(j, v, control, aux[Aux.LOAD_1 + j], p)
        call_mj_step(p.step, p.model, p.data)
        for i in range(2):  # the closure error at the start of each MuJoCo step
            s_b, s_r = ix.sites[i], ix.sites[2 + i]
            e = 0.0
            for k in range(3):
                dd = p.site_xpos[s_b, k] - p.site_xpos[s_r, k]
                e += dd * dd
            worst = max(worst, math.sqrt(e))
    aux[Aux.LOOP_CLOSURE_ERROR] = worst
    mp_share = p.passive * passive_torque_value(p.mp_coeffs, qpos[ix.second]) if mode == 1 else 0.0
    a_y = qpos[ix.psi_y] if ix.psi_y >= 0 else 0.0
    aux[Aux.PATIENT_X] = tau[0] + mp_share * math.cos(a_y)  # M_P about X: its share on psi_x
    aux[Aux.PATIENT_Y] = tau[1]
    aux[Aux.PATIENT_Z] = tau[2]
    finite = True
    for j in range(2):
        x[j] = qpos[ix.slider_qpos[j]]
        x[2 + j] = qvel[ix.slider_dof[j]]
        if p.electrical == 0.0:  # the current (6.4) with L_a = 0 (the bridge's voltage, not the friction's share)
            volts = terminal_voltage(u[j], int(u[2 + j]), drv)
            x[4 + j] = 0.0 if math.isnan(volts) else (volts - drv.ke_p[j] * x[2 + j]) * drv.inv_r[j]
        aux[Aux.LOAD_1 + j] = -p.qfrc_constraint[ix.slider_dof[j]]
        if not (math.isfinite(x[j]) and math.isfinite(x[2 + j])):
            finite = False
    a = qpos[ix.psi_y] if ix.psi_y >= 0 else 0.0
    b = qpos[ix.second]
    aux[Aux.PSI_X] = b if mode == 1 else 0.0
    aux[Aux.PSI_Y] = a
    aux[Aux.PSI_Z] = b if mode == 2 else 0.0
    k1 = 0 if mode == 1 else 1
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    if mode == 1:  # rotate_mode takes (psi_x, psi_y) in mode 1 and (psi_y, psi_z) in mode 2
        ca, sa, cb, sb = cb, sb, ca, sa
    home = kin.home_points
    for i in range(2):
        p0, p1, p2, _, _, _, _, _, _ = rotate_mode(k1, ca, sa, cb, sb, home[i, 0], home[i, 1], home[i, 2])
        pts[i, 0], pts[i, 1], pts[i, 2] = p0, p1, p2
    aux[Aux.DET_A] = det_a_of_pose(pts, x[:2], kin) / p.det_scale
    aux[Aux.FK_FAILED] = 0.0 if finite else 1.0
    platform = work.platform  # the IMU site's gyro and accelerometer (signals.Platform), from the last step
    for i in range(3):
        platform[Platform.OMEGA_X + i] = p.sensordata[p.imu_sensors[0] + i]
        platform[Platform.FORCE_X + i] = p.sensordata[p.imu_sensors[1] + i]
        platform[Platform.PSI_X + i] = aux[Aux.PSI_X + i]


@njit(cache=True, _nrt=False, nogil=True)
def advance_mujoco_mode_1(model, data, ticks):
    """The mode-1 loop on the MuJoCo plant."""
    return advance(mujoco_ankle_plant_step, encoder_sensor, backstepping_eso_controller, ankle_supervisor,
                   ankle_stop, model, data, ticks)  # fmt: skip


@njit(cache=True, _nrt=False, nogil=True)
def advance_mujoco_mode_2_locked(model, data, ticks):
    """The loop of mode 2 as built (psi_y locked) on the MuJoCo plant."""
    return advance(mujoco_ankle_plant_step, locked_encoder_sensor, locked_backstepping_eso_controller,
                   locked_supervisor, locked_ankle_stop, model, data, ticks)  # fmt: skip
