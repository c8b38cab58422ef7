"""The ankle robot's stops, its command's chatter and its platform IMU: the tables of ``docs/safety.md`` and D23.

Stops: each fault kind (encoder dropout, actuator stall, sensor spike, emergency stop, the IMU frozen, an
encoder's coupling slipping) injected 0.15 s into
the flexion test's first movement, at its top speed, and 0.15 s before its last movement ends, on the model
plant and on MuJoCo. Each row gives the reason and category of the stop and, on the TRUE plant state, the
time from the fault to standstill (both carriages below 0.5 mm/s for good; target <= 0.3 s), the carriages'
travel after the stop (target <= 1 mm) and the platform's rotation after it (target <= 1 deg).

Chatter: Table 6.1's gains against rehabkit's default on the default session (``rehabkit ankle therapy``)
and on the flexion test: time at the voltage limit (target <= 1 %), voltage sign changes per second (target
<= 10), the RMS of the voltage above 50 Hz, the copper losses and the tracking.

IMU: the attitude estimate against the TRUE platform at its samples (RMS and largest error) and its largest
disagreement with the encoders, over the default session and the flexion test on both plants, and mode 2;
and the detection time of a slipped coupling (from the slip to the stop) at several moments, at an IMU
sample and between two, with the same slip left to the encoders alone (no IMU: the observer reads the false
step as a load on the carriage).

Run: ``python benchmarks/bench_ankle_stops.py`` (``--model-only`` skips MuJoCo).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from rehabkit.mechanisms.ankle.closed_loop import (
    THESIS_GAINS,
    ClosedLoopOptions,
    ControllerGains,
    run_closed_loop,
    time_to_standstill,
)
from rehabkit.mechanisms.ankle.geometry import load_ankle
from rehabkit.sim.safety import Fault, FaultKind
from rehabkit.trajectories.therapy import Movement, TherapyProgramme, named_profile

DT = 1e-3
KINDS = (FaultKind.ENCODER_DROPOUT, FaultKind.ACTUATOR_STALL, FaultKind.SENSOR_SPIKE, FaultKind.EMERGENCY_STOP,
         FaultKind.IMU_STUCK, FaultKind.COUPLING_SLIP)  # fmt: skip


def timings(reference) -> dict[str, float]:
    """Early, at peak speed and near the end of a reference's movement (s)."""
    speed = np.abs(np.asarray(reference.rates)).max(axis=1)
    moving = np.flatnonzero(speed > 0.02 * speed.max())
    return {"early": (moving[0] + 150) * DT, "peak": int(np.argmax(speed)) * DT, "near end": (moving[-1] - 150) * DT}


def stop_rows(plant_name: str) -> list[str]:
    g = load_ankle("prototype")
    mode, ref = named_profile("flexion-test")
    plant = None
    if plant_name == "mujoco":
        from rehabkit.multibody.ankle import MujocoPlant

        plant = MujocoPlant()
    rows = []
    for kind in KINDS:
        for when, t in timings(ref).items():
            r = run_closed_loop(g, mode, ref, ClosedLoopOptions(faults=(Fault(kind, t),)), plant)
            m = r.metrics
            still = time_to_standstill(r, int(round(t / DT)))
            rows.append(
                f"| {plant_name} | {kind.value} | {when} ({t:.2f} s) | {m['stop_reason'] or 'none (completed)'} | "
                f"{m['stop_category']} | {'-' if still is None or m['stop_reason'] is None else f'{still:.3f}'} | "
                f"{m['travel_after_halt_mm']:.3f} | {m['platform_travel_after_halt_deg']:.3f} | "
                f"{'yes' if m['ended_braked'] else 'no'} |"
            )
    return rows


def default_session():
    """The default session of ``rehabkit ankle therapy``: flexion-extension +30/-20 deg, three times, at 5 deg/s."""
    programme = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", math.radians(30),
                                                             math.radians(20)),), repetitions=3, rate=5.0)  # fmt: skip
    return 1, programme.reference(DT)


def chatter_rows() -> list[str]:
    g = load_ankle("prototype")
    sessions = {"default session": default_session(), "flexion test": named_profile("flexion-test")}
    rows = []
    for name, (mode, ref) in sessions.items():
        for label, gains in (("thesis (Table 6.1)", THESIS_GAINS), ("default", ControllerGains())):
            m = run_closed_loop(g, mode, ref, ClosedLoopOptions(gains=gains)).metrics
            rows.append(
                f"| {name} | {label} | {m['time_at_voltage_limit_pct']:.1f} | {m['voltage_sign_changes_per_s']:.1f} | "
                f"{m['voltage_rms_above_50hz_V']:.2f} | {m['copper_loss_J']:.1f} | {m['max_actuator_error_mm']:.3f} | "
                f"{m['max_platform_error_deg']:.3f} | {m['stop_reason'] or 'none'} |"
            )
    return rows


def _plant(name: str):
    if name == "mujoco":
        from rehabkit.multibody.ankle import MujocoPlant

        return MujocoPlant()
    return None


def imu_rows(plants: tuple[str, ...]) -> list[str]:
    g = load_ankle("prototype")
    mode_2 = TherapyProgramme(mode=2, movements=(Movement("inversion-eversion", math.radians(15),
                                                          math.radians(15)),), repetitions=3, rate=5.0)  # fmt: skip
    sessions = {"default session": default_session(), "flexion test": named_profile("flexion-test"),
                "inversion-eversion (mode 2)": (2, mode_2.reference(DT))}  # fmt: skip
    rows = []
    for plant in plants:
        for name, (mode, ref) in sessions.items():
            m = run_closed_loop(g, mode, ref, None, _plant(plant)).metrics
            rms, peak = m["imu_orientation_error_rms_deg"], m["imu_orientation_error_max_deg"]
            rows.append(f"| {plant} | {name} | {rms:.3f} | {peak:.3f} | {m['max_imu_disagreement_deg']:.3f} |")
    return rows


def slip_rows(plants: tuple[str, ...]) -> list[str]:
    g = load_ankle("prototype")
    mode, ref = named_profile("flexion-test")
    rows = []
    for plant in plants:
        for when, t in timings(ref).items():
            for shift in (0.0, 0.002):  # at an IMU sample (every 5 ms from 0), and between two
                fault = Fault(FaultKind.COUPLING_SLIP, round(t / 0.005) * 0.005 + shift)
                m = run_closed_loop(g, mode, ref, ClosedLoopOptions(faults=(fault,)), _plant(plant)).metrics
                blind = run_closed_loop(g, mode, ref, ClosedLoopOptions(faults=(fault,), imu=None), _plant(plant))
                detected = "-" if m["stop_time_s"] is None else f"{(m['stop_time_s'] - fault.time) * 1e3:.0f}"
                bm = blind.metrics
                unseen = bm["stop_reason"] or "none (completed)"
                late = "-" if bm["stop_time_s"] is None else f"{(bm['stop_time_s'] - fault.time) * 1e3:.0f}"
                rows.append(f"| {plant} | {when} ({fault.time:.3f} s) | {m['stop_reason'] or 'none'} | {detected} | "
                            f"{m['travel_after_halt_mm']:.3f} | {m['platform_travel_after_halt_deg']:.3f} | "
                            f"{unseen} | {late} | {bm['travel_after_halt_mm']:.3f} |")  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model-only", action="store_true", help="skip the MuJoCo plant")
    args = parser.parse_args()
    print("| plant | fault | injected | stop | category | fault to standstill (s) | travel after (mm) | "
          "platform after (deg) | ends braked |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for plant in ("model",) if args.model_only else ("model", "mujoco"):
        for row in stop_rows(plant):
            print(row, flush=True)
    print()
    print("| session | gains | at the limit (%) | sign changes (1/s) | RMS > 50 Hz (V) | copper losses (J) | "
          "max error (mm) | max platform error (deg) | stop |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for row in chatter_rows():
        print(row, flush=True)
    plants = ("model",) if args.model_only else ("model", "mujoco")
    print()
    print("| plant | session | IMU error RMS (deg) | IMU error max (deg) | max disagreement with the encoders (deg) |")
    print("|---|---|---|---|---|")
    for row in imu_rows(plants):
        print(row, flush=True)
    print()
    print("| plant | slip | stop | slip to stop (ms) | travel after (mm) | platform after (deg) | "
          "without the IMU: stop | slip to stop (ms) | travel after (mm) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for row in slip_rows(plants):
        print(row, flush=True)


if __name__ == "__main__":
    main()
