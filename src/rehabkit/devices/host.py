"""The real-time host: a therapy session on a device (the robot's DAQ, or the simulated one), tick by tick.

The session runs the offline closed loop's components (sensor, controller, supervisor, stopper: the same
compiled code) with the robot as the plant (:class:`~rehabkit.mechanisms.ankle.plant.DevicePlant`). Each tick
the host waits for its deadline on the clock (it sleeps until :attr:`HostOptions.spin` before it, then spins),
takes the newest sample the device sent, writes its readings into the loop, runs one tick, and sends the
command. The record is the offline one's format (:class:`~rehabkit.mechanisms.ankle.closed_loop.ClosedLoopResult`),
with the host's deadline statistics and the link's counts added to its metrics.

Before the programme the host says hello (:mod:`rehabkit.devices.protocol`), checks that the platform rests at
the programme's first pose, and calibrates the IMU on the device's registers at rest for
:data:`~rehabkit.mechanisms.ankle.platform_imu.CALIBRATION_TIME`, as the offline loop does on its model.

Stops that only the host can see are requested of the loop (:meth:`~rehabkit.sim.loop.Loop.request_stop`) and
recorded as the supervisor's are:

* ``device-lost`` (category 0): no sample for :attr:`HostOptions.host_timeout`; the device brakes by its own
  watchdog, and the host sends an emergency stop in case it can still hear;
* ``device-fault`` (category 0): the device reports that it braked on its own (its watchdog, an emergency
  stop, a bridge fault);
* ``deadline-missed`` (category 1): one tick later than :attr:`HostOptions.max_lateness` (10 ms, half the
  device's watchdog), or more than
  :attr:`HostOptions.deadline_budget` ticks later than :attr:`HostOptions.late` within the last
  :attr:`HostOptions.budget_window`;
* ``operator-stop`` (category 1, :meth:`LiveSession.stop`) and ``emergency-stop`` (category 0,
  :meth:`LiveSession.emergency_stop`: the device is sent an emergency stop at once, which it latches).

:meth:`LiveSession.pause` is a category-2 stop: the programme's rate falls to zero over
:data:`PAUSE_RAMP` (the reference decelerates to a hold), the position held under control with the drive
powered, until :meth:`LiveSession.resume` ramps it back.

Examples
--------
>>> HostOptions().host_timeout, HostOptions().late
(0.02, 0.001)
"""

from __future__ import annotations

import gc
import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rehabkit.actuators.dc_motor import encoder_counts_per_metre
from rehabkit.devices.hardware import DaqHardware
from rehabkit.devices.protocol import (
    PROTOCOL_VERSION,
    Capability,
    Command,
    DeviceState,
    EmergencyStop,
    Fault,
    FrameDecoder,
    Heartbeat,
    Hello,
    Refused,
    Reset,
    Sample,
    encode,
)
from rehabkit.devices.transport import Link, connect
from rehabkit.errors import DeviceError, InvalidParameterError
from rehabkit.mechanisms.ankle.closed_loop import (
    ClosedLoopOptions,
    ClosedLoopResult,
    build_closed_loop,
    result_from_record,
)
from rehabkit.mechanisms.ankle.geometry import AnkleGeometry, OperatingMode, check_mode
from rehabkit.mechanisms.ankle.kinematics import solve_inverse_kinematics
from rehabkit.mechanisms.ankle.plant import DevicePlant
from rehabkit.mechanisms.ankle.platform_imu import CALIBRATION_TIME, ImuState
from rehabkit.mechanisms.ankle.session import Session, programme_options, validate_session
from rehabkit.mechanisms.ankle.signals import Aux, Platform, Ref
from rehabkit.sim.loop import compiled_for
from rehabkit.sim.safety import StopCategory, StopReason
from rehabkit.trajectories.therapy import AngleReference, TherapyProgramme

__all__ = [
    "PAUSE_RAMP",
    "HostOptions",
    "DeviceInfo",
    "DeviceConnection",
    "LiveSession",
    "deadline_metrics",
    "run_device_session",
]

PAUSE_RAMP = 0.5
"""How long a pause takes the programme's rate from 1 to 0, and a resume back (s)."""

_LATCHED = (DeviceState.WATCHDOG, DeviceState.EMERGENCY_STOP)


@dataclass(frozen=True)
class HostOptions:
    """How the host paces its loop and what it tolerates.

    Parameters
    ----------
    host_timeout : float
        With no valid sample for this long (s) the session stops (``device-lost``, category 0).
    spin : float
        Sleep until this long (s) before each deadline, then spin on the clock.
    late : float
        A tick started later than this after its deadline (s) is a missed deadline.
    deadline_budget : int
        More missed deadlines than this within the last ``budget_window`` ticks stop the session.
    budget_window : int
    max_lateness : float
        One tick this late (s) stops the session at once.
    realtime : bool
        Ask for ``SCHED_FIFO`` (as root, or with ``CAP_SYS_NICE``); without the right it runs as it is.
    hello_timeout : float
        How long (s) to wait for the device's answer to the hello.
    calibration_time : float
        How long (s) the IMU is calibrated at rest before the programme.
    start_tolerance : float
        How far (m) a carriage may be from the programme's first position for the session to start.
    device_watchdog : float
        The command watchdog to ask the device for (s; 0: the device's own, 20 ms).
    simulated_only : bool
        Refuse a device that is not simulated (its hello without the simulated capability): set by
        :meth:`relaxed`, whose limits are for rehearsals, not for a patient.

    Examples
    --------
    >>> HostOptions.relaxed().max_lateness
    0.25
    >>> HostOptions(late=-1.0)
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: late = -1.0 s is not a positive time (limit > 0)
    """

    host_timeout: float = 0.02
    spin: float = 2e-4
    late: float = 1e-3
    deadline_budget: int = 50
    budget_window: int = 1000
    max_lateness: float = 1e-2
    realtime: bool = False
    hello_timeout: float = 1.0
    calibration_time: float = CALIBRATION_TIME
    start_tolerance: float = 5e-4
    device_watchdog: float = 0.0
    simulated_only: bool = False

    @classmethod
    def relaxed(cls, **changes) -> HostOptions:
        """The timing limits for a simulated device on a shared machine (a laptop, a build server), where the
        operating system can hold a process for ten milliseconds and more: a tick may start up to 250 ms late
        and the device may be silent as long, no budget of late ticks, a device watchdog of 500 ms. The default
        limits are for the clinic's PC and the robot; these refuse a device that is not simulated."""
        base = {"host_timeout": 0.25, "max_lateness": 0.25, "deadline_budget": 1000, "budget_window": 1000,
                "device_watchdog": 0.5, "simulated_only": True}  # fmt: skip
        return cls(**{**base, **changes})

    @classmethod
    def named(cls, timing: str, **changes) -> HostOptions:
        """``"strict"`` (the defaults) or ``"relaxed"`` (:meth:`relaxed`), as the command line and console say.

        Examples
        --------
        >>> HostOptions.named("loose")
        Traceback (most recent call last):
        ...
        rehabkit.errors.InvalidParameterError: timing = 'loose' (limit: strict or relaxed)
        """
        if timing == "strict":
            return cls(**changes)
        if timing == "relaxed":
            return cls.relaxed(**changes)
        raise InvalidParameterError(f"timing = {timing!r} (limit: strict or relaxed)")

    def __post_init__(self) -> None:
        for name in ("host_timeout", "spin", "late", "max_lateness", "hello_timeout", "start_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidParameterError(f"{name} = {v!r} s is not a positive time (limit > 0)")
        if not (isinstance(self.device_watchdog, (int, float)) and 0 <= self.device_watchdog <= 1.0):
            raise InvalidParameterError(f"device_watchdog = {self.device_watchdog!r} s (limit 0 to 1 s)")
        if not (isinstance(self.calibration_time, (int, float)) and 0 <= self.calibration_time <= 60):
            raise InvalidParameterError(f"calibration_time = {self.calibration_time!r} s (limit 0 to 60 s)")
        for name in ("deadline_budget", "budget_window"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidParameterError(f"{name} = {v!r} is not a whole number of ticks >= 1")


@dataclass(frozen=True)
class DeviceInfo:
    """What a device said in its hello.

    Examples
    --------
    >>> DeviceInfo("tcp://127.0.0.1:5555", 1, Capability.ENCODERS | Capability.SIMULATED, 1000, 20).simulated
    True
    """

    address: str
    version: int
    capabilities: Capability
    period_us: int
    watchdog_ms: int

    @property
    def simulated(self) -> bool:
        """The device says its plant is a model."""
        return bool(self.capabilities & Capability.SIMULATED)

    @property
    def kind(self) -> str:
        """``"simulated"`` or ``"real"``, as a user is told."""
        return "simulated" if self.simulated else "real"


class DeviceConnection:
    """The host's side of one device: the hello, the newest samples, commands, and the link's counts.

    Parameters
    ----------
    link : Link
        Connected (:func:`~rehabkit.devices.transport.connect`).

    Examples
    --------
    >>> import socket
    >>> a, b = socket.socketpair()
    >>> conn = DeviceConnection(Link(a, "device"))
    >>> device = Link(b, "host")
    >>> conn.command((100, -100), (False, False))
    0
    >>> FrameDecoder().feed(device.receive(timeout=1.0))
    [Command(sequence=0, duty=(100, -100), brake=(False, False))]
    >>> conn.close(); device.close()
    """

    def __init__(self, link: Link) -> None:
        self.link = link
        self.decoder = FrameDecoder()
        self.sequence = 0
        self.info: DeviceInfo | None = None
        self.latest: Sample | None = None
        self.samples = 0
        self.sent: dict[int, float] = {}
        self.round_trips: list[float] = []

    @classmethod
    def open(cls, address: str, timeout: float = 1.0) -> DeviceConnection:
        """Connect to ``address`` (``tcp://`` or ``serial://``)."""
        return cls(connect(address, timeout=timeout))

    def _send(self, message_type: type, **fields: object) -> int:
        seq = self.sequence
        self.link.send(encode(message_type(seq, **fields)))
        self.sequence = (seq + 1) & 0xFFFF
        return seq

    def hello(self, period: float, timeout: float = 1.0, watchdog: float = 0.0) -> DeviceInfo:
        """Say hello with the control ``period`` (s) and wait for the device's answer.

        Raises
        ------
        DeviceError
            No answer within ``timeout``, a refusal (busy, version, period), another protocol version.
        """
        period_us = int(round(period * 1e6))
        watchdog_ms = int(round(watchdog * 1e3))
        self._send(Hello, version=PROTOCOL_VERSION, capabilities=Capability(0), period_us=period_us,
                   watchdog_ms=watchdog_ms)  # fmt: skip
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            data = self.link.receive(timeout=max(0.0, min(0.05, end - time.monotonic())))
            if not data:
                continue
            for message in self._feed(data):
                if isinstance(message, Refused):
                    raise DeviceError(_refusal(self.link.name, message, period_us))
                if isinstance(message, Hello):
                    if message.period_us != period_us:
                        raise DeviceError(f"the device at {self.link.name} samples every {message.period_us} us; "
                                          f"the session needs {period_us} us")  # fmt: skip
                    self.info = DeviceInfo(self.link.name, message.version, message.capabilities, message.period_us,
                                           message.watchdog_ms)  # fmt: skip
                    return self.info
        if self.decoder.last_version is not None:
            raise DeviceError(f"the device at {self.link.name} speaks protocol version {self.decoder.last_version}; "
                              f"this host speaks {PROTOCOL_VERSION}")  # fmt: skip
        raise DeviceError(f"the device at {self.link.name} did not answer the hello within {timeout:g} s")

    def _feed(self, data: bytes) -> list:
        out = self.decoder.feed(data)
        now = time.perf_counter()
        for m in out:
            if isinstance(m, Sample):
                self.latest = m
                self.samples += 1
                sent = self.sent.pop(m.ack, None)
                if sent is not None:
                    self.round_trips.append(now - sent)
        return out

    def poll(self, timeout: float = 0.0) -> int:
        """Read what has arrived (waiting up to ``timeout`` s for it); returns how many samples came."""
        before = self.samples
        data = self.link.receive(timeout=timeout)
        while data:
            self._feed(data)
            data = self.link.receive()
        return self.samples - before

    def command(self, duty: tuple[int, int], brake: tuple[bool, bool]) -> int:
        """Send a command; returns its sequence (the device acknowledges it in its samples)."""
        seq = self._send(Command, duty=duty, brake=brake)
        self.sent[seq] = time.perf_counter()
        if len(self.sent) > 64:  # commands the device never acknowledged (it applies only the newest)
            for old in list(self.sent)[:-64]:
                del self.sent[old]
        return seq

    def heartbeat(self) -> None:
        """Keep the connection while no command is due."""
        self._send(Heartbeat)

    def emergency_stop(self) -> None:
        """Brake both motors now; the device latches until :meth:`reset`."""
        self._send(EmergencyStop)

    def reset(self) -> None:
        """Clear a latched emergency stop or watchdog brake on the device."""
        self._send(Reset)

    def close(self) -> None:
        """Close the link (the device brakes and forgets this host)."""
        self.link.close()


def _refusal(name: str, message: Refused, period_us: int) -> str:
    reason = getattr(message.reason, "name", str(message.reason))
    if reason == "BUSY":
        return f"the device at {name} is in use by another host (refused: busy)"
    if reason == "VERSION":
        return f"the device at {name} speaks protocol version {message.version}; this host speaks {PROTOCOL_VERSION}"
    if reason == "PERIOD":
        return f"the device at {name} cannot sample every {period_us} us (refused: period)"
    return f"the device at {name} refused the hello (reason {reason})"


def deadline_metrics(lateness: NDArray, starts: NDArray, dt: float, late: float, round_trips: NDArray) -> dict:
    """The host's timing over a session: the period's error, missed deadlines and the link's round trip.

    Parameters
    ----------
    lateness : ndarray
        How late each tick started after its deadline (s).
    starts : ndarray
        When each tick started (s, any origin).
    dt : float
        The control period (s).
    late : float
        The lateness that counts as a missed deadline (s).
    round_trips : ndarray
        Command sent to its acknowledging sample received (s).

    Returns
    -------
    dict
        ``ticks``, ``period_p50_ms``, ``period_error_p50_ms``, ``period_error_p99_ms``, ``period_error_max_ms``,
        ``lateness_p99_ms``, ``lateness_max_ms``, ``missed_deadlines``, ``missed_deadline_pct``,
        ``round_trip_p50_ms``, ``round_trip_p99_ms`` (None without data).

    Examples
    --------
    >>> starts = np.array([0.0, 1.0e-3, 2.1e-3, 3.0e-3])
    >>> m = deadline_metrics(starts - np.arange(4) * 1e-3, starts, 1e-3, 1e-3, np.array([1e-4]))
    >>> m["ticks"], m["period_error_max_ms"], m["missed_deadlines"], m["round_trip_p50_ms"]
    (4, 0.1, 0, 0.1)
    """

    def ms(v: float | None) -> float | None:
        return None if v is None or not math.isfinite(v) else round(float(v) * 1e3, 6)

    n = int(lateness.size)
    periods = np.diff(starts) if starts.size > 1 else np.zeros(0)
    err = np.abs(periods - dt)
    rt = np.asarray(round_trips, dtype=float)
    missed = int(np.count_nonzero(lateness > late))
    return {
        "ticks": n,
        "period_p50_ms": ms(np.median(periods)) if periods.size else None,
        "period_error_p50_ms": ms(np.median(err)) if err.size else None,
        "period_error_p99_ms": ms(np.percentile(err, 99)) if err.size else None,
        "period_error_max_ms": ms(err.max()) if err.size else None,
        "lateness_p99_ms": ms(np.percentile(lateness, 99)) if n else None,
        "lateness_max_ms": ms(lateness.max()) if n else None,
        "missed_deadlines": missed,
        "missed_deadline_pct": round(100.0 * missed / n, 4) if n else None,
        "round_trip_p50_ms": ms(np.median(rt)) if rt.size else None,
        "round_trip_p99_ms": ms(np.percentile(rt, 99)) if rt.size else None,
    }


@dataclass
class _Controls:
    """What another thread asks of a running session (the console's buttons); read once per tick."""

    pause: bool = False
    stop: bool = False
    emergency: bool = False
    lock: threading.Lock = field(default_factory=threading.Lock)


class LiveSession:
    """A therapy session on a device, paced by the clock (see the module's description).

    Parameters
    ----------
    geometry : AnkleGeometry
    mode : OperatingMode or int
    reference : AngleReference
        One row per control period (the options' period).
    address : str
        The device (``tcp://HOST:PORT`` or ``serial://PATH``); or give ``connection``.
    options : ClosedLoopOptions, optional
        As offline; faults cannot be injected into a device (a simulated device injects its own).
    host : HostOptions, optional
    connection : DeviceConnection, optional
        An open connection (its hello not yet said).
    on_tick : callable, optional
        Called after every tick with the session (in the loop's thread: keep it short).

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> programme = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3),), repetitions=1, rate=20.0)
    >>> LiveSession(load_ankle("prototype"), 1, programme.reference(), "udp://nowhere:1")
    Traceback (most recent call last):
    ...
    rehabkit.errors.InvalidParameterError: device address 'udp://nowhere:1' is not tcp://HOST:PORT or serial://PATH
    """

    def __init__(
        self,
        geometry: AnkleGeometry,
        mode: OperatingMode | int,
        reference: AngleReference,
        address: str | None = None,
        *,
        options: ClosedLoopOptions | None = None,
        host: HostOptions | None = None,
        connection: DeviceConnection | None = None,
        on_tick: Callable[[LiveSession], None] | None = None,
    ) -> None:
        from rehabkit.devices.transport import parse_address

        self.geometry = geometry
        self.mode = check_mode(geometry, mode)
        self.reference = reference
        self.options = ClosedLoopOptions() if options is None else options
        if self.options.faults:
            raise InvalidParameterError("faults cannot be injected into a device (a simulated device injects its own)")
        self.host = HostOptions() if host is None else host
        if connection is None:
            if address is None:
                raise InvalidParameterError("a live session needs a device address or an open connection")
            parse_address(address)
        self.address = address if connection is None else connection.link.name
        self.connection = connection
        self.on_tick = on_tick
        act = self.options.actuator
        self.hardware = DaqHardware(counts_per_metre=encoder_counts_per_metre(act), supply=float(act.voltage_limit))
        self.loop = None
        self.info: DeviceInfo | None = None
        self.phase = "idle"  # idle, compiling, connecting, calibrating, running, paused, stopping, ended
        self.stop_note: str | None = None
        self.stale_ticks = 0
        self.realtime_active = False  # SCHED_FIFO asked for (HostOptions.realtime) and granted
        self._controls = _Controls()
        self._rate = 1.0

    # --- the controls (thread-safe: another thread calls them while run() ticks) -------------------------

    def pause(self) -> None:
        """Hold the programme (a category-2 stop: the reference decelerates to a hold, the drive powered)."""
        with self._controls.lock:
            self._controls.pause = True

    def resume(self) -> None:
        """Play the programme on from where it was paused."""
        with self._controls.lock:
            self._controls.pause = False

    def stop(self) -> None:
        """Stop the session (category 1: decelerate under control to rest, then brake)."""
        with self._controls.lock:
            self._controls.stop = True

    def emergency_stop(self) -> None:
        """Emergency stop (category 0): the device is told to brake at once and latches until a reset."""
        with self._controls.lock:
            self._controls.emergency = True
        conn = self.connection
        if conn is not None:
            try:
                conn.emergency_stop()  # at once, from the caller's thread: the device brakes without waiting a tick
            except DeviceError:
                pass

    # --- what the session is doing -------------------------------------------------------------------------

    @property
    def tick(self) -> int:
        """Ticks run so far."""
        return 0 if self.loop is None else self.loop.tick

    @property
    def elapsed(self) -> float:
        """The session's time so far (s)."""
        return self.tick * self.options.gains.period

    @property
    def programme_time(self) -> float:
        """The programme's length (s)."""
        t = np.asarray(self.reference.time)
        return float(t[-1] - t[0]) + self.options.gains.period

    def status(self) -> dict:
        """Where the session is, for a display: ``phase`` (idle, compiling, connecting, calibrating, running,
        paused, stopping, ended), ``tick``, ``elapsed_s``, ``programme_s`` (how far into the programme),
        ``remaining_s``, ``device`` and ``device_kind``, and once stopped ``stop_reason``, ``stop_category``,
        ``stop_time_s``, ``stop_note``."""
        loop = self.loop
        dt = self.options.gains.period
        out = {"phase": self.phase, "tick": self.tick, "elapsed_s": round(self.elapsed, 3), "device": self.address,
               "device_kind": self.info.kind if self.info else None,
               "realtime": self.realtime_active, "programme_s": 0.0,
               "remaining_s": round(self.programme_time, 3), "stop_reason": None, "stop_category": None,
               "stop_time_s": None, "stop_note": self.stop_note}  # fmt: skip
        if loop is not None:
            done = min(float(loop.data.phase[0]) * dt, self.programme_time)
            out["programme_s"] = round(done, 3)
            out["remaining_s"] = round(self.programme_time - done, 3)
            if loop.stop_reason != StopReason.NONE:
                out["stop_reason"] = loop.stop_reason.label
                out["stop_category"] = int(loop.stop_category) if loop.stop_category is not None else None
                out["stop_time_s"] = round(loop.stop_tick * dt, 3) if loop.stop_tick is not None else None
        return out

    def rows(self, since: int, every: int = 10) -> dict:
        """The ticks recorded from ``since`` on, every ``every``-th, for live plots (human units): ``tick`` (the
        next ``since``), ``t`` (s), ``angle_ref`` and ``angle`` (deg, the reference and the pose estimated from
        the encoders: psi_x, psi_y, psi_z), ``q_ref`` and ``q`` (mm, the carriages' references and readings).
        ``tick`` is the ``since`` of the next call.

        Examples
        --------
        >>> from rehabkit.mechanisms.ankle import load_ankle
        >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
        >>> prog = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3),), repetitions=1, rate=20.0)
        >>> LiveSession(load_ankle("prototype"), 1, prog.reference(), "tcp://127.0.0.1:1").rows(0)
        {'tick': 0, 't': [], 'angle_ref': [], 'angle': [], 'q_ref': [], 'q': []}
        """
        loop = self.loop
        empty = {"tick": since, "t": [], "angle_ref": [], "angle": [], "q_ref": [], "q": []}
        if loop is None:
            return empty
        n = loop.tick
        start = max(0, int(since))
        if n <= start:
            return {**empty, "tick": start}  # nothing new yet: the same since next time
        idx = np.arange(start, n, max(1, int(every)))
        d = loop.data
        refs = loop.model.references
        rows = refs[np.minimum(d.rec_phase[idx, 0].astype(np.int64), refs.shape[0] - 1)]

        def listed(a: NDArray, scale: float) -> list:
            return np.where(np.isfinite(a), np.round(a * scale, 4), None).tolist()

        deg = 180.0 / math.pi
        return {
            "tick": int(idx[-1]) + max(1, int(every)),  # the next ``since``: the decimation stays even
            "t": np.round(idx * self.options.gains.period, 4).tolist(),
            "angle_ref": listed(rows[:, Ref.PSI_X : Ref.PSI_Z + 1], deg),
            "angle": listed(d.rec_aux[idx, Aux.PSI_X_ESTIMATED : Aux.PSI_Z_ESTIMATED + 1], deg),
            "q_ref": listed(rows[:, Ref.Q1 : Ref.Q2 + 1], 1e3),
            "q": listed(d.rec_y[idx, :2], 1e3),
        }

    # --- running ---------------------------------------------------------------------------------------

    def _compile(self) -> None:
        """The compiled loop loaded (from numba's cache, or compiled the first time) before the device is
        connected: a device would forget a host silent for the minutes a first compile takes. A loop of the
        session's first two rows has the session loop's types, so its kernel is the one the session runs."""
        self.phase = "compiling"
        r = self.reference
        head = AngleReference(np.asarray(r.time)[:2], np.asarray(r.angles)[:2], np.asarray(r.rates)[:2],
                              np.asarray(r.accels)[:2])  # fmt: skip
        build_closed_loop(self.geometry, self.mode, head, self.options, DevicePlant()).advance(0)

    def _open(self) -> DeviceConnection:
        if self.connection is None:
            self.connection = DeviceConnection.open(self.address, timeout=self.host.hello_timeout)
        return self.connection

    def _first_sample(self, conn: DeviceConnection) -> Sample:
        end = time.monotonic() + max(0.2, 20 * self.options.gains.period)
        while conn.latest is None and time.monotonic() < end:
            conn.poll(timeout=0.01)
        if conn.latest is None:
            raise DeviceError(f"the device at {self.address} said hello but sends no samples")
        return conn.latest

    def _check_start(self, sample: Sample, ref0: NDArray) -> NDArray:
        q = np.array([self.hardware.position(c) for c in sample.counts])
        for j in range(2):
            if sample.faults & (Fault.ENCODER_1 if j == 0 else Fault.ENCODER_2):
                raise DeviceError(f"encoder {j + 1} of the device reports a fault: the session cannot start")
            off = abs(q[j] - ref0[j])
            if off > self.host.start_tolerance:
                raise DeviceError(
                    f"carriage {j + 1} is at {q[j] * 1e3:.2f} mm, {off * 1e3:.2f} mm from the programme's first "
                    f"position {ref0[j] * 1e3:.2f} mm (limit {self.host.start_tolerance * 1e3:g} mm): bring the "
                    "platform to the programme's first pose first"
                )
        if sample.state in _LATCHED:
            raise DeviceError(f"the device is latched in {DeviceState(sample.state).name.lower().replace('_', ' ')}: "
                              "reset it before a session")  # fmt: skip
        return q

    def _calibrate(self, conn: DeviceConnection, loop) -> None:
        """The IMU's bias at rest from the device's own registers (the offline loop's calibration, on data)."""
        imu_p, imu_w = loop.model.sensor.imu, loop.data.sensor.imu
        if imu_p.enabled == 0.0 or not (self.info and self.info.capabilities & Capability.IMU):
            return
        n = 0
        total = np.zeros(6)
        last_seq = None
        end = time.monotonic() + self.host.calibration_time
        beat = time.monotonic()
        while time.monotonic() < end:
            conn.poll(timeout=0.005)
            s = conn.latest
            if s is not None and s.sequence != last_seq:
                last_seq = s.sequence
                total += np.array([*s.gyro, *s.accel], dtype=float)
                n += 1
            if time.monotonic() - beat > 0.1:
                conn.heartbeat()
                beat = time.monotonic()
        if n == 0:
            raise DeviceError("no IMU samples arrived during the calibration at rest")
        lsb = np.array([imu_p.device.gyro_lsb] * 3 + [imu_p.device.accel_lsb] * 3)
        mean = total / n * lsb
        rot, g = imu_w.poses[2], imu_p.gravity
        rest = -(rot.T @ g)
        imu_w.bias[:3] = mean[:3]
        imu_w.bias[3:] = mean[3:] - rest

    def _write_readings(self, loop, sample: Sample, previous: Sample | None, brake: NDArray) -> None:
        """The sample's readings into the loop's state and platform array (SI), before the tick."""
        x = loop.data.x
        hw = self.hardware
        for j in range(2):
            bad = sample.faults & (Fault.ENCODER_1 if j == 0 else Fault.ENCODER_2)
            q = math.nan if bad else hw.position(sample.counts[j])
            if previous is not None and not bad:
                dt_s = ((sample.time_us - previous.time_us) & 0xFFFFFFFF) * 1e-6
                x[2 + j] = (q - hw.position(previous.counts[j])) / dt_s if dt_s > 0 else x[2 + j]
            x[j] = q
            sign = 1.0 if loop.data.u[j] >= 0.0 else -1.0
            x[4 + j] = 0.0 if brake[j] else sign * hw.current(sample.current[j])
        platform = loop.model.sensor.platform
        if sample.faults & Fault.IMU:
            platform[Platform.OMEGA_X : Platform.FORCE_Z + 1] = math.nan
        else:
            platform[Platform.OMEGA_X : Platform.OMEGA_Z + 1] = sample.gyro
            platform[Platform.FORCE_X : Platform.FORCE_Z + 1] = sample.accel
        platform[Platform.SENSED] = 2.0

    def run(self) -> ClosedLoopResult:
        """Connect, check, calibrate and run the programme to its end or a stop; the record and its metrics.

        Raises
        ------
        DeviceError
            The device cannot be reached, refuses, is not at the first pose, or is latched: before anything
            moved. Once the programme runs, every failure is a recorded stop instead.
        """
        self._compile()
        # no collection pauses in the ticks: what exists now is collected and frozen out of the collector's scans
        # (a full collection of a process that has imported numba and scipy takes tens of milliseconds, and its
        # finalizers can take seconds in a long-lived process), before the device is connected: a device forgets
        # a host silent for 2 s. The collector is off while the loop runs (a tick's objects are freed by their
        # reference counts).
        was_enabled = gc.isenabled()
        gc.collect()
        gc.freeze()
        try:
            self.phase = "connecting"
            conn = self._open()
            try:
                dt = float(self.options.gains.period)
                self.info = conn.hello(dt, timeout=self.host.hello_timeout, watchdog=self.host.device_watchdog)
                if not self.info.capabilities & Capability.ENCODERS:
                    raise DeviceError(f"the device at {self.address} has no encoders: it cannot run a session")
                if self.host.simulated_only and not self.info.simulated:
                    raise DeviceError(f"the device at {self.address} is not simulated: relaxed timing is for a "
                                      "simulated device only (run the robot with the strict limits)")  # fmt: skip
                sample = self._first_sample(conn)
                ref0 = solve_inverse_kinematics(self.geometry, int(self.mode), np.asarray(self.reference.angles)[0])
                q0 = self._check_start(sample, ref0)
                loop = build_closed_loop(self.geometry, self.mode, self.reference, self.options, DevicePlant(q0))
                self.loop = loop
                self.phase = "calibrating"
                self._calibrate(conn, loop)
                if self.host.realtime:
                    self.realtime_active = _ask_realtime()
                self.phase = "running"
                gc.disable()
                conn.heartbeat()  # the host is heard from just before its first tick, whatever preparing took
                return self._ticks(conn, loop, dt)
            finally:
                self.phase = "ended"
                try:
                    conn.close()
                except DeviceError:
                    pass
        finally:
            if was_enabled:
                gc.enable()
            gc.unfreeze()

    def _ticks(self, conn: DeviceConnection, loop, dt: float) -> ClosedLoopResult:
        h = self.host
        n_max = loop.n_ticks
        lateness = np.zeros(n_max)
        starts = np.zeros(n_max)
        work = np.zeros(n_max)  # each tick's own time: the deadline to the command sent
        window: deque[int] = deque()
        previous = None
        used_seq = None
        brake = np.zeros(2, dtype=bool)
        last_sample_at = time.perf_counter()
        requested = escalated = False
        ramp = dt / PAUSE_RAMP
        imu_state = loop.data.sensor.imu.state
        model, data = loop.model, loop.data
        advance = compiled_for(loop.kernel, (model, data, 1))  # Loop.advance without numba's dispatch (200 us)
        imu_every = int(loop.model.sensor.imu.every)
        last_regs, unchanged = None, 0
        t0 = time.perf_counter() + 2 * dt
        k = 0
        sleep = time.sleep
        clock = time.perf_counter
        while not loop.finished and k < n_max:
            deadline = t0 + k * dt
            wait = deadline - clock() - h.spin
            if wait > 0:
                sleep(wait)
            while clock() < deadline:
                pass
            now = clock()
            late = now - deadline
            lateness[k] = late
            starts[k] = now
            try:
                conn.poll()
            except DeviceError as e:
                self.stop_note = str(e)
                if not requested:
                    loop.request_stop(StopReason.DEVICE_LOST, StopCategory.STOP_0)
                    requested = True
            sample = conn.latest
            fresh = sample is not None and sample.sequence != used_seq
            if fresh:
                last_sample_at = now
                self._write_readings(loop, sample, previous, brake)
                previous, used_seq = sample, sample.sequence
            else:
                self.stale_ticks += 1
            # the IMU is sampled when the device read it (its registers change with every read, by their noise),
            # not on the host's own count of ticks, which a late or missing sample would put out of step; registers
            # that stop changing are sampled on the host's count again, so that the IMU's stuck check sees them
            # (no sample at all is the host's watchdog's business, not the IMU's)
            regs = (sample.gyro, sample.accel) if fresh else None
            if regs is not None and regs != last_regs:
                imu_state[ImuState.WAIT] = 0.0
                last_regs, unchanged = regs, 0
            else:
                unchanged += 1 if fresh else 0
                if not fresh or unchanged <= imu_every:
                    imu_state[ImuState.WAIT] = 1.0
            if requested and not escalated and self._controls.emergency:  # an E-STOP during a milder stop
                loop.request_stop(StopReason.EMERGENCY_STOP, StopCategory.STOP_0)  # the loop makes it category 0
                escalated = True
            if not requested:
                reason = self._host_checks(sample, now - last_sample_at, late, window, k)
                if reason is not None:
                    loop.request_stop(*reason)
                    requested = True
                    if reason[0] in (StopReason.DEVICE_LOST, StopReason.EMERGENCY_STOP):
                        _quietly(conn.emergency_stop)
            with self._controls.lock:
                paused = self._controls.pause
            target = 0.0 if paused else 1.0
            if self._rate != target:
                self._rate = max(0.0, self._rate - ramp) if target < self._rate else min(1.0, self._rate + ramp)
            if not loop.latched:
                loop.data.phase[1] = self._rate
            self.phase = "paused" if paused and not loop.latched else ("stopping" if loop.latched else "running")
            ran = advance(model, data, 1)
            k += 1
            u = loop.data.u
            brake[0], brake[1] = u[2] == 1.0, u[3] == 1.0
            duty = (0 if brake[0] else self.hardware.duty(u[0]), 0 if brake[1] else self.hardware.duty(u[1]))
            try:
                conn.command(duty, (bool(brake[0]), bool(brake[1])))
            except DeviceError as e:
                self.stop_note = str(e)
                if not requested:
                    loop.request_stop(StopReason.DEVICE_LOST, StopCategory.STOP_0)
                    requested = True
            work[k - 1] = clock() - now
            if self.on_tick is not None:
                self.on_tick(self)
            if ran == 0:
                break
            if requested and loop.stop_reason in (StopReason.DEVICE_LOST,) and loop.latched:
                break  # nothing to bring to rest from here: the device brakes by its own watchdog
        _quietly(lambda: conn.command((0, 0), (True, True)))  # the session ends braked
        latched = conn.latest is not None and conn.latest.state in _LATCHED
        if not latched and loop.stop_reason not in (StopReason.EMERGENCY_STOP, StopReason.DEVICE_FAULT):
            _quietly(conn.reset)  # back to IDLE, so that the device's watchdog does not latch when the host leaves
        result = result_from_record(loop)
        metrics = deadline_metrics(lateness[:k], starts[:k], dt, h.late, np.asarray(conn.round_trips))
        metrics.update({
            "tick_work_p50_ms": round(float(np.median(work[:k])) * 1e3, 4) if k else None,
            "tick_work_p99_ms": round(float(np.percentile(work[:k], 99)) * 1e3, 4) if k else None,
            "device": self.address,
            "device_kind": self.info.kind if self.info else None,
            "realtime": self.realtime_active,
            "stale_ticks": self.stale_ticks,
            "samples_received": conn.samples,
            "host_frame_errors": conn.decoder.errors,
            "device_rx_errors": conn.latest.rx_errors if conn.latest is not None else None,
            "stop_note": self.stop_note,
        })  # fmt: skip
        result.metrics.update(metrics)
        result.plant = "device"
        return result

    def _host_checks(self, sample, silence, late, window, k):
        """The stops only the host can see, as ``(reason, category)`` or None."""
        h = self.host
        with self._controls.lock:
            emergency, stop = self._controls.emergency, self._controls.stop
        if emergency:
            return StopReason.EMERGENCY_STOP, StopCategory.STOP_0
        if silence > h.host_timeout:
            self.stop_note = f"no sample from the device for {silence * 1e3:.0f} ms (limit {h.host_timeout * 1e3:g} ms)"
            return StopReason.DEVICE_LOST, StopCategory.STOP_0
        if sample is not None and (sample.state in _LATCHED or sample.faults & (Fault.BRIDGE_1 | Fault.BRIDGE_2)):
            state = getattr(sample.state, "name", str(sample.state)).lower().replace("_", " ")
            self.stop_note = f"the device braked on its own: state {state}, faults {Fault(sample.faults)!s}"
            return StopReason.DEVICE_FAULT, StopCategory.STOP_0
        if late > h.late:
            window.append(k)
        while window and window[0] <= k - h.budget_window:
            window.popleft()
        if late > h.max_lateness:
            self.stop_note = f"a tick started {late * 1e3:.1f} ms late (limit {h.max_lateness * 1e3:g} ms)"
            return StopReason.DEADLINE_MISSED, StopCategory.STOP_1
        if len(window) > h.deadline_budget:
            self.stop_note = (f"{len(window)} ticks more than {h.late * 1e3:g} ms late within {h.budget_window} "
                              f"(limit {h.deadline_budget})")  # fmt: skip
            return StopReason.DEADLINE_MISSED, StopCategory.STOP_1
        if stop:
            return StopReason.OPERATOR_STOP, StopCategory.STOP_1
        return None


def _quietly(action: Callable[[], object]) -> None:
    try:
        action()
    except DeviceError:
        pass


def _ask_realtime() -> bool:
    """``SCHED_FIFO`` for this thread if the system grants it; False (and nothing changed) if not."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except (AttributeError, PermissionError, OSError):
        return False
    return True


def run_device_session(
    geometry: AnkleGeometry,
    mode: OperatingMode | int,
    reference: AngleReference,
    address: str,
    *,
    programme: TherapyProgramme | None = None,
    options: ClosedLoopOptions | None = None,
    ignore_motor_limits: bool = False,
    allow_beyond_range: bool = False,
    host: HostOptions | None = None,
    prepared: Callable[[LiveSession], None] | None = None,
) -> Session:
    """Validate the session as offline (:func:`~rehabkit.mechanisms.ankle.session.validate_session`), then run
    it on the device at ``address``: the same :class:`~rehabkit.mechanisms.ankle.session.Session` as
    :func:`~rehabkit.mechanisms.ankle.session.run_session` gives, its record from the device.

    Parameters
    ----------
    geometry, mode, reference, programme, options, ignore_motor_limits, allow_beyond_range
        As :func:`~rehabkit.mechanisms.ankle.session.run_session`.
    address : str
        ``tcp://HOST:PORT`` or ``serial://PATH?baud=N``.
    host : HostOptions, optional
    prepared : callable, optional
        Called with the :class:`LiveSession` before it connects (to keep it, for its controls).

    Returns
    -------
    Session

    Raises
    ------
    InvalidParameterError, LimitExceededError, UnreachablePoseError
        As :func:`~rehabkit.mechanisms.ankle.session.validate_session`, before anything connects.
    DeviceError
        As :meth:`LiveSession.run`, before anything moves.

    Examples
    --------
    >>> from rehabkit.mechanisms.ankle import load_ankle
    >>> from rehabkit.trajectories.therapy import Movement, TherapyProgramme
    >>> programme = TherapyProgramme(mode=1, movements=(Movement("flexion-extension", 0.3),), repetitions=1, rate=20.0)
    >>> run_device_session(load_ankle("prototype"), 1, programme.reference(), "tcp://127.0.0.1:1")
    Traceback (most recent call last):
    ...
    rehabkit.errors.DeviceError: no device answered at tcp://127.0.0.1:1 (Connection refused)
    """
    opts = programme_options(ClosedLoopOptions() if options is None else options, programme)
    report = validate_session(
        geometry,
        mode,
        reference,
        programme=programme,
        actuator=opts.actuator,
        ignore_motor_limits=ignore_motor_limits,
        allow_beyond_range=allow_beyond_range,
    )
    live = LiveSession(geometry, mode, reference, address, options=opts, host=host)
    if prepared is not None:
        prepared(live)
    result = live.run()
    return Session(mode=check_mode(geometry, mode), reference=reference, sizing=report, result=result,
                   programme=programme, geometry=geometry)  # fmt: skip
