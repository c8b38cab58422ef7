"""The motor driver: an H-bridge (the ankle robot's VNH2SP30) as the loop sees it, its PWM averaged.

A period of the control loop (1 ms) spans twenty periods of the bridge's 20 kHz PWM, and the motor's
electrical time constant (0.42 ms with the assumed 1 mH) is eight PWM periods: the current's ripple
at the PWM frequency is a few percent and averages out over a control period. The bridge is modelled
by its average: the voltage a duty cycle applies, quantised to the duty's resolution, and its three
states (:class:`BridgeMode`):

* ``DRIVE``: the duty cycle applies ``d V_supply`` to the motor (``d`` in [-1, 1]);
* ``BRAKE``: both low-side switches on, the motor's terminals shorted: dynamic braking through the
  armature resistance (the VNH2SP30's "brake to GND", INA = INB = 0 with PWM high);
* ``COAST``: all switches off: no current flows (below the supply, the back-EMF does not forward-bias
  the body diodes at the prototype's speeds), the motor runs free.

The duty resolution is the TMS570LC43x ePWM's: a 75 MHz time base counting up and down at 20 kHz
has 1875 steps per half range (``docs/therapy.md``).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from rehabkit.core.bounds import Bound

__all__ = ["BridgeMode", "HBridge", "VNH2SP30", "IDEAL_BRIDGE", "BRIDGE_BOUNDS"]

BRIDGE_BOUNDS: dict[str, Bound] = {
    "pwm_frequency": Bound("bridge pwm_frequency", "Hz", 0.0, 1e6, open_lower=True),
    "duty_steps": Bound("bridge duty_steps", "steps", 0.0, 1e9),
}
"""The fields of :class:`HBridge`: a PWM frequency in (0, 1] MHz, a duty resolution of 0 (continuous) to 1e9
steps."""


class BridgeMode(enum.IntEnum):
    """The state of an H-bridge channel, as a loop's command carries it (``bridge1``, ``bridge2``).

    Examples
    --------
    >>> [m.label for m in BridgeMode]
    ['drive', 'brake', 'coast']
    """

    DRIVE = 0  # the duty cycle's average voltage on the motor
    BRAKE = 1  # terminals shorted: dynamic braking through R_a
    COAST = 2  # all switches off: no current

    @property
    def label(self) -> str:
        """The mode as records and reports print it."""
        return self.name.lower()


@dataclass(frozen=True)
class HBridge:
    """An H-bridge driven by PWM, averaged over a control period (SI).

    Parameters
    ----------
    pwm_frequency : float
        Hz (the VNH2SP30 runs up to 20 kHz).
    duty_steps : float
        Duty-cycle steps from 0 to full; 0 applies any voltage exactly (no quantisation).

    Examples
    --------
    >>> VNH2SP30.applied_voltage(5.0, 12.0), IDEAL_BRIDGE.applied_voltage(5.0, 12.0)
    (4.9984, 5.0)
    """

    pwm_frequency: float = 20e3
    duty_steps: float = 1875.0

    def __post_init__(self) -> None:
        for key, bound in BRIDGE_BOUNDS.items():
            object.__setattr__(self, key, bound.check(getattr(self, key)))

    def applied_voltage(self, command: float, supply: float) -> float:
        """The average voltage a command (V) gives: saturated at the supply, quantised to the duty's steps.

        Parameters
        ----------
        command : float
            The controller's voltage (V).
        supply : float
            The supply (V).

        Returns
        -------
        float
        """
        duty = max(-1.0, min(1.0, command / supply))
        if self.duty_steps > 0:
            duty = math.floor(duty * self.duty_steps + 0.5) / self.duty_steps
        return duty * supply


VNH2SP30 = HBridge()
"""The prototype's bridge: 20 kHz, 1875 duty steps (the TMS570's ePWM at 75 MHz, up-down)."""

IDEAL_BRIDGE = HBridge(duty_steps=0.0)
"""A bridge that applies any voltage exactly (the thesis's model)."""
