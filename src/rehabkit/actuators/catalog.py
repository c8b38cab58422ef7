"""Datasheet numbers of the actuators the reference systems use.

The ankle thesis selects a Pololu 37D metal gearmotor 19:1 with encoder
(Table 5.1, ref. [70], product 2822) but prints none of its numbers. The
values below are the manufacturer's published figures for that product
(12 V version), as collected in spec ``ankle.md`` §8.4; they agree with the
thesis's Table 6.1 (R_a = 12 V / 5 A, k_m = stall torque / stall current) and
with its 150 counts/mm encoder scaling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["GearMotor", "POLOLU_37D_19"]


@dataclass(frozen=True)
class GearMotor:
    """A DC gear motor's output-shaft ratings (SI)."""

    name: str
    nominal_voltage: float  # V
    free_speed: float  # rad/s at nominal voltage, output shaft
    free_current: float  # A
    stall_torque: float  # N m, output shaft
    stall_current: float  # A
    gear_ratio: float
    encoder_counts_per_motor_rev: int

    @property
    def free_speed_rpm(self) -> float:
        return self.free_speed * 60.0 / (2.0 * math.pi)

    @property
    def armature_resistance(self) -> float:
        """``R_a = V / I_stall`` (Ohm)."""
        return self.nominal_voltage / self.stall_current

    @property
    def torque_constant(self) -> float:
        """``k_m = tau_stall / I_stall`` (N m / A), at the output shaft."""
        return self.stall_torque / self.stall_current

    @property
    def back_emf_constant(self) -> float:
        """``k_e`` from the free-running point: ``(V - I_free R_a) / omega_free`` (V s/rad)."""
        return (self.nominal_voltage - self.free_current * self.armature_resistance) / self.free_speed

    @property
    def counts_per_output_rev(self) -> float:
        return self.encoder_counts_per_motor_rev * self.gear_ratio

    def torque_at_speed(self, speed: float, voltage: float | None = None) -> float:
        """Available output torque (N m) at ``speed`` (rad/s) on the linear torque-speed line."""
        v = self.nominal_voltage if voltage is None else voltage
        scale = v / self.nominal_voltage
        return self.stall_torque * scale * (1.0 - speed / (self.free_speed * scale))


#: Pololu 37D 19:1 (18.75:1) metal gearmotor, 12 V, 64 CPR encoder (product 2822).
POLOLU_37D_19 = GearMotor(
    name="Pololu 37D 19:1 with 64 CPR encoder",
    nominal_voltage=12.0,
    free_speed=500.0 * 2.0 * math.pi / 60.0,
    free_current=0.3,
    stall_torque=0.593,  # 84 oz in
    stall_current=5.0,
    gear_ratio=18.75,
    encoder_counts_per_motor_rev=64,
)
