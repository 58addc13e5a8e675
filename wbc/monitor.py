r"""Grasp monitor: events raised while a grasp runs, from what the robot and the controller know.

Metrics judge a run after it ends; the monitor says *during* the run that
something is going wrong, at the cycle it can first tell, with its cause and
numbers. It is fed once per control cycle (:meth:`GraspMonitor.update`) with

* the :class:`~wbc.state.State` of the cycle (joint kinematics, and the
  object pose the controller works with);
* the controller's :class:`~wbc.controller.StepInfo` (fallback, its reason,
  and an ``overrun`` flag where a solve deadline sets one);
* the tasks' own state: the object impedance's requested target and the
  share of it the tank granted (``reference_rate``), the tank's books (level
  and floor), the squeeze setpoint, and the friction the contact cone assumes;
* optionally, the pad wrenches measured by force/torque sensors, ``(k, 6)``
  in the grasp contact frames (force on the object, as the QP's ``λ``).

and raises :class:`Event` s. Each condition must hold for a stated time
before it is raised (one noisy cycle is not a failure), is raised once, and
is cleared (an ``info`` event) only after it has been absent for
``clear_time`` (hysteresis):

==============  ========  =====================================================
kind            severity  condition
==============  ========  =====================================================
slip            warning   a pad's tangential drift on the object since the grasp
                          ``‖(e_x, e_y)‖`` (``State.contact_error``) ≥ ``slip_warning``
slip            error     the same ≥ ``slip_error``
pad_distance    error     the distance between two grasping pads (joint
                          kinematics only) changed by ≥ ``pad_distance_tolerance``
                          since the grasp: the object is no longer between them
contact_loss    error     F/T: a pad's normal force < ``normal_force_floor``
                          while the squeeze setpoint is ≥ ``2 normal_force_floor``
friction        warning   F/T: a pad's ``‖f_t‖ / f_n`` > the controller's ``μ``
cone            warning   F/T: a pad's wrench outside the contact wrench cone
                          of the controller's ``μ`` (inscribed pyramid, full pad)
tank            warning   the tank is at its floor (``T − T_min − 2δ`` ≤ ``tank_band``)
                          and the gate holds the reference back (rate < 1)
target          warning   the object is farther than ``position_tolerance`` or
                          ``rotation_tolerance`` from the *requested* target
target          error     the same for ``target_error_time``
fallback        warning   ``fallback_burst`` safe-torque cycles within ``burst_window``
fallback        error     safe torque for ``fallback_error_time`` in a row
overrun         warning   ``overrun_burst`` overruns within ``burst_window``
overrun         error     overruns for ``overrun_error_time`` in a row
==============  ========  =====================================================

The F/T checks run only when wrenches are given. Without F/T the slip cue
is the contact drift of the state: it is the measured slip when the object
pose comes from a tracker (today: the simulator); with an object pose
estimated from the pads alone it reads zero, and the pads' distance, the
target and the tank remain.

The per-cycle arithmetic is one compiled kernel (:func:`monitor_tick`);
Python runs only when a condition is raised or cleared, to write the event.

Why one file of ~700 lines: the settings, the event bookkeeping and the
kernel that tests every condition share one list of conditions and their
indices; split, each would have to restate it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, fields

import numpy as np

from .exceptions import ConfigurationError
from .jit import kernel, read_only, warms
from .tank import new_books
from .wrench_cone import contact_wrench_cone, inner_friction_coefficient

#: Event severities, mildest first.
SEVERITIES = ("info", "warning", "error")


@dataclass(frozen=True)
class Event:
    """One thing the monitor noticed.

    Attributes:
        time: Control time of the cycle that raised it [s].
        kind: What (``slip``, ``contact_loss``, ``tank``, ``target``, ...).
        severity: ``info``, ``warning`` or ``error``.
        message: The cause, with its numbers and units.
    """

    time: float
    kind: str
    severity: str
    message: str

    def __post_init__(self) -> None:
        if self.severity not in SEVERITIES:
            raise ConfigurationError(
                f"event severity {self.severity!r} is not one of {list(SEVERITIES)}"
            )

    def line(self) -> str:
        """One line, time first: ``   1.234 s  error    slip: ...``."""
        return f"{self.time:8.3f} s  {self.severity:<8} {self.kind}: {self.message}"

    def as_dict(self) -> dict[str, object]:
        """JSON-friendly form."""
        return asdict(self)


@dataclass
class MonitorSettings:
    """Thresholds of :class:`GraspMonitor` (plain attributes; units in the names' comments).

    Times are rounded to whole control cycles; a time of one cycle or less
    raises on the first cycle the condition holds.
    """

    slip_warning: float = 0.5e-3  # [m] half the slip metric's 1 mm bound
    slip_error: float = 5e-3  # [m]
    slip_time: float = 0.01  # [s]
    pad_distance_tolerance: float = 8e-3  # [m]
    pad_distance_time: float = 0.02  # [s]
    normal_force_floor: float = 1.0  # [N]
    contact_time: float = 0.02  # [s] contact_loss, friction and cone
    position_tolerance: float = 2e-3  # [m] the height metric's bound
    rotation_tolerance: float = 0.05  # [rad]
    target_time: float = 0.3  # [s] to the warning
    target_error_time: float = 1.0  # [s] to the error
    tank_band: float = 0.01  # [J] above T_min + 2δ
    tank_time: float = 0.05  # [s]
    burst_window: float = 0.1  # [s]
    fallback_burst: int = 3  # [cycles] within burst_window
    fallback_error_time: float = 0.02  # [s] in a row
    overrun_burst: int = 3  # [cycles] within burst_window
    overrun_error_time: float = 0.05  # [s] in a row
    clear_time: float = 0.05  # [s] absent before a raised condition clears

    def values(self) -> tuple:
        """The settings' values, in field order: the monitor compares them each
        cycle (under a µs) and re-checks and re-lays its kernel's array when
        one changed."""
        return tuple(self.__dict__.values())

    def check(self) -> None:
        """Raise :class:`ConfigurationError` naming a setting that is not finite and > 0
        (or an integer burst outside ``[1, 16]``)."""
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("_burst"):
                if not (isinstance(value, int) and 1 <= value <= _MAX_BURST):
                    raise ConfigurationError(
                        f"monitor setting {f.name} = {value!r} is outside [1, {_MAX_BURST}] cycles"
                    )
            elif not (np.isfinite(value) and value > 0):
                raise ConfigurationError(f"monitor setting {f.name} = {value!r} must be > 0")
        if self.slip_error < self.slip_warning:
            raise ConfigurationError(
                f"monitor setting slip_error = {self.slip_error!r} m is below "
                f"slip_warning = {self.slip_warning!r} m"
            )

    def as_array(self, dt: float) -> np.ndarray:
        """The kernel's settings ``(_N_SETTINGS,)``, times in cycles of ``dt`` [s]."""
        out = np.empty(_N_SETTINGS)
        out[_S_SLIP_WARNING] = self.slip_warning
        out[_S_SLIP_ERROR] = self.slip_error
        out[_S_PAD_DISTANCE] = self.pad_distance_tolerance
        out[_S_NORMAL_FLOOR] = self.normal_force_floor
        out[_S_POSITION] = self.position_tolerance
        out[_S_ROTATION] = self.rotation_tolerance
        out[_S_TANK_BAND] = self.tank_band
        out[_S_BURST_WINDOW] = self.burst_window
        out[_S_FALLBACK_BURST] = self.fallback_burst
        out[_S_OVERRUN_BURST] = self.overrun_burst
        out[_S_CLEAR] = _cycles(self.clear_time, dt)
        out[_S_MU] = 0.0  # the cone's friction, set by the monitor
        times = {
            SLIP_WARNING: self.slip_time,
            SLIP_ERROR: self.slip_time,
            PAD_DISTANCE: self.pad_distance_time,
            CONTACT_LOSS: self.contact_time,
            FRICTION: self.contact_time,
            CONE: self.contact_time,
            TANK: self.tank_time,
            TARGET_WARNING: self.target_time,
            TARGET_ERROR: self.target_error_time,
            FALLBACK_BURST: dt,
            FALLBACK_ERROR: self.fallback_error_time,
            OVERRUN_BURST: dt,
            OVERRUN_ERROR: self.overrun_error_time,
        }
        for condition, seconds in times.items():
            out[_S_DURATIONS + condition] = _cycles(seconds, dt)
        return out


def _cycles(seconds: float, dt: float) -> float:
    """Whole control cycles in ``seconds``, at least one."""
    return float(max(1, round(seconds / dt)))


# the conditions, in the kernel's order: (kind, severity)
(
    SLIP_WARNING,
    SLIP_ERROR,
    PAD_DISTANCE,
    CONTACT_LOSS,
    FRICTION,
    CONE,
    TANK,
    TARGET_WARNING,
    TARGET_ERROR,
    FALLBACK_BURST,
    FALLBACK_ERROR,
    OVERRUN_BURST,
    OVERRUN_ERROR,
) = range(13)
CONDITIONS = (
    ("slip", "warning"),
    ("slip", "error"),
    ("pad_distance", "error"),
    ("contact_loss", "error"),
    ("friction", "warning"),
    ("cone", "warning"),
    ("tank", "warning"),
    ("target", "warning"),
    ("target", "error"),
    ("fallback", "warning"),
    ("fallback", "error"),
    ("overrun", "warning"),
    ("overrun", "error"),
)
_N = len(CONDITIONS)
_MAX_BURST = 16

# settings array layout
(
    _S_SLIP_WARNING,
    _S_SLIP_ERROR,
    _S_PAD_DISTANCE,
    _S_NORMAL_FLOOR,
    _S_POSITION,
    _S_ROTATION,
    _S_TANK_BAND,
    _S_BURST_WINDOW,
    _S_FALLBACK_BURST,
    _S_OVERRUN_BURST,
    _S_CLEAR,
    _S_MU,
    _S_DURATIONS,
) = range(13)
_N_SETTINGS = _S_DURATIONS + _N

# memory columns per condition: cycles active in a row, raised (0/1), cycles absent in a
# row; then this cycle's value, the pad (or pair) it is at, and a second value
_M_ACTIVE, _M_RAISED, _M_ABSENT, _V_VALUE, _V_WHERE, _V_OTHER = range(6)


class GraspMonitor:
    """Watches a grasp once per control cycle and raises :class:`Event` s.

    Args:
        dt: Control period [s] (durations are counted in cycles of it).

    Keyword Args:
        impedance: The object impedance task (``requested_target``,
            ``reference_rate``), for the target and tank checks; ``None``: no
            target check.
        tank: The energy tank (``gate.books``, ``enabled``); ``None`` or
            disabled: no tank check.
        internal: The squeeze task (``squeeze`` [N]), which arms the
            contact-loss check; ``None``: armed always.
        cone: The contact wrench cone constraint (``friction``, the ``μ`` the
            controller assumes); ``None``: no friction or cone check.
        settings: Thresholds (default :class:`MonitorSettings`).
        sensor: Called with the state each cycle, returns the measured pad
            wrenches ``(k, 6)`` [N, N·m] in the grasp contact frames (F/T
            sensors), or ``None`` where none is fitted; used by the loop
            (:func:`wbc.loop.simulate`) when the caller passes no wrenches.
        on_event: Called with each event as it is raised (e.g. to print it).

    Attributes:
        events: Every event raised so far, in time order.
    """

    def __init__(
        self,
        dt: float,
        *,
        impedance: object | None = None,
        tank: object | None = None,
        internal: object | None = None,
        cone: object | None = None,
        settings: MonitorSettings | None = None,
        sensor: Callable[[object], np.ndarray | None] | None = None,
        on_event: Callable[[Event], None] | None = None,
    ) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigurationError(f"monitor dt must be > 0 s, got {dt!r}")
        self.dt = float(dt)
        self.impedance = impedance
        self.tank = tank
        self.internal = internal
        self.cone = cone
        self.settings = settings or MonitorSettings()
        self.settings.check()
        self.sensor = sensor
        self.on_event = on_event
        self.events: list[Event] = []
        self._settings = self.settings.as_array(self.dt)
        self._settings_of = self.settings
        self._settings_values = self.settings.values()
        self._memory = np.zeros((_N, 6))
        self._bursts = np.full((2, _MAX_BURST), -np.inf)  # last fallback / overrun times [s]
        self._grasp: tuple | None = None  # the grasp the arrays below were built for
        self._pad_names: list[str] = []
        self._pairs = np.zeros((0, 3))  # pad a, pad b, their distance at the grasp [m]
        self._cone = np.zeros((0, 16, 7))  # per contact: cone rows, f_z column zeroed; -U[:, f_z]
        self._mu = 0.0  # friction the cone assumes (0: no cone check)
        self._no_wrenches = read_only(np.zeros((0, 6)))
        self._no_target = read_only(np.zeros((0, 4)))  # no target: as requested_pose
        self._no_books = new_books(np.inf)  # no tank: never at its floor
        self._reasons: dict[int, str] = {}

    def reset(self) -> None:
        """Forget every condition and event (a new run)."""
        self.events.clear()
        self._memory[:] = 0.0
        self._bursts[:] = -np.inf
        self._grasp = None

    def _rebuild(self, state: object) -> None:
        """Pad pairs, their distances at the grasp and the cones, for a new grasp."""
        grasp = state.grasp  # type: ignore[attr-defined]
        self._grasp = grasp
        self._pad_names = [p.name for p in state.robot.pads]  # type: ignore[attr-defined]
        pads = [state.robot.pads.index(c.pad) for c in grasp]  # type: ignore[attr-defined]
        positions = state.pad_arrays[0][:, :3, 3]  # type: ignore[attr-defined]
        pairs = [
            (a, b, float(np.linalg.norm(positions[a] - positions[b])))
            for i, a in enumerate(pads)
            for b in pads[i + 1 :]
        ]
        self._pairs = np.array(pairs, dtype=float).reshape(-1, 3)
        mu = getattr(self.cone, "friction", None)
        self._mu = 0.0 if mu is None else float(mu)
        self._settings[_S_MU] = self._mu
        self._cone = np.zeros((len(grasp), 16, 7))
        self._cone[:, :, 6] = 1.0
        if self._mu > 0:
            mu_pyramid = inner_friction_coefficient(self._mu)
            for j, contact in enumerate(grasp):
                U = contact_wrench_cone(mu_pyramid, contact.pad.half_length, contact.pad.half_width)
                self._cone[j, :, :6] = U
                self._cone[j, :, 2] = 0.0
                self._cone[j, :, 6] = -U[:, 2]

    def update(
        self,
        t: float,
        state: object,
        info: object,
        wrenches: np.ndarray | None = None,
    ) -> list[Event]:
        """Check one control cycle; the events it raised (usually none).

        Args:
            t: Time of the cycle [s].
            state: Its :class:`~wbc.state.State` (after ``update``).
            info: The controller's :class:`~wbc.controller.StepInfo` of the cycle
                (``fallback``, ``reason``; ``overrun`` read with a default of False).
            wrenches: Measured pad wrenches ``(k, 6)`` [N, N·m] in the grasp
                contact frames, one row per ``state.grasp`` contact (pad F/T
                sensors); ``None`` where no sensor is fitted (the F/T checks
                are skipped).

        Raises:
            ConfigurationError: If ``wrenches`` has a shape other than ``(k, 6)``.
        """
        if state.grasp is not self._grasp:  # type: ignore[attr-defined]
            self._rebuild(state)
        s = self.settings
        values = s.values()
        if s is not self._settings_of or values != self._settings_values:
            s.check()  # a setting changed: re-check, re-lay
            self._settings = s.as_array(self.dt)
            self._settings[_S_MU] = self._mu
            self._settings_of, self._settings_values = s, values
        impedance = self.impedance
        target, rate = self._no_target, 1.0
        if impedance is not None:
            target = impedance.requested_pose  # type: ignore[attr-defined]
            if target is None:
                target = self._no_target
            rate = impedance.reference_rate  # type: ignore[attr-defined]
        tank = self.tank
        gated = tank is not None and tank.enabled  # type: ignore[attr-defined]
        books = tank.gate.books if gated else self._no_books  # type: ignore[union-attr]
        internal = self.internal
        squeeze = np.inf if internal is None else internal.squeeze  # type: ignore[attr-defined]
        if wrenches is None:
            wrenches = self._no_wrenches
        elif wrenches.shape != (len(self._grasp), 6):  # type: ignore[arg-type]
            raise ConfigurationError(
                f"measured pad wrenches have shape {wrenches.shape}, expected "
                f"({len(self._grasp)}, 6) (one row per grasp contact)"  # type: ignore[arg-type]
            )
        else:  # read-only, the one kind the warm-up compiles
            wrenches = read_only(np.ascontiguousarray(wrenches, dtype=np.float64))
        changed = monitor_tick(
            state.contact_error,  # type: ignore[attr-defined]
            state.pad_arrays[0],  # type: ignore[attr-defined]
            self._pairs,
            state.T_world_object_homogeneous,  # type: ignore[attr-defined]
            target,
            books,
            wrenches,
            self._cone,
            self._settings,
            self._memory,
            self._bursts,
            float(t),
            float(rate),
            bool(info.fallback),  # type: ignore[attr-defined]
            bool(getattr(info, "overrun", False)),
            float(squeeze),
        )
        if not changed:
            return []
        if changed & ((1 << FALLBACK_BURST) | (1 << FALLBACK_ERROR)):
            self._reasons[0] = str(getattr(info, "reason", ""))
        return self._emit(t, changed)

    def note(self, t: float, kind: str, message: str) -> Event:
        """Record an ``info`` event that the schedule raises (a phase switch:
        ``approach``, ``contact``, ``release``, ...), in time order with the
        monitor's own, and pass it to :attr:`on_event`."""
        event = Event(float(t), kind, "info", message)
        self.events.append(event)
        if self.on_event is not None:
            self.on_event(event)
        return event

    def _emit(self, t: float, changed: int) -> list[Event]:
        new = []
        for i, (kind, severity) in enumerate(CONDITIONS):
            if changed & (1 << i):
                new.append(Event(t, kind, severity, self._message(i)))
            if changed & (1 << (i + _N)):
                new.append(Event(t, kind, "info", f"cleared ({severity} raised earlier)"))
        for event in new:
            self.events.append(event)
            if self.on_event is not None:
                self.on_event(event)
        return new

    def _message(self, i: int) -> str:
        value, where, other = self._memory[i, _V_VALUE:]
        s = self.settings
        pad = self._pad_name(int(where))
        if i in (SLIP_WARNING, SLIP_ERROR):
            bound = s.slip_warning if i == SLIP_WARNING else s.slip_error
            return (
                f"pad {pad} has slipped {1e3 * value:.2f} mm on the object since the grasp "
                f"(≥ {1e3 * bound:.2g} mm for {1e3 * s.slip_time:.3g} ms)"
            )
        if i == PAD_DISTANCE:
            a, b, _ = self._pairs[int(where)]
            names = self._pad_pair(int(a), int(b))
            return (
                f"pads {names} are {1e3 * value:+.2f} mm from their distance at the grasp "
                f"(tolerance {1e3 * s.pad_distance_tolerance:.3g} mm): the object is no longer "
                "between them"
            )
        if i == CONTACT_LOSS:
            return (
                f"pad {pad} measures {value:.2f} N normal force, below the "
                f"{s.normal_force_floor:.3g} N floor, with a {other:.3g} N squeeze set "
                f"(for {1e3 * s.contact_time:.3g} ms)"
            )
        if i == FRICTION:
            return (
                f"pad {pad} measures tangential/normal force {value:.3f}, beyond the "
                f"friction μ = {other:.3g} the controller assumes (for "
                f"{1e3 * s.contact_time:.3g} ms): it slides or carries an unplanned load"
            )
        if i == CONE:
            return (
                f"pad {pad}'s measured wrench is outside the contact wrench cone of "
                f"μ = {other:.3g} (margin {value:.3f}) for {1e3 * s.contact_time:.3g} ms: "
                "the pad slides, tips or twists"
            )
        if i == TANK:
            return (
                f"tank at its floor ({value:.4f} J above T_min + 2δ, band "
                f"{s.tank_band:.3g} J) with the reference held back (rate {other:.3f}) "
                f"for {1e3 * s.tank_time:.3g} ms: the requested motion is not being paid for"
            )
        if i in (TARGET_WARNING, TARGET_ERROR):
            seconds = s.target_time if i == TARGET_WARNING else s.target_error_time
            return (
                f"object {1e3 * value:.2f} mm and {np.degrees(other):.2f}° from the requested "
                f"target for {seconds:.3g} s (tolerance {1e3 * s.position_tolerance:.3g} mm, "
                f"{np.degrees(s.rotation_tolerance):.3g}°)"
            )
        if i == FALLBACK_BURST:
            return (
                f"{s.fallback_burst} safe-torque cycles within {1e3 * s.burst_window:.3g} ms "
                f"(last: {self._reasons.get(0, '')})"
            )
        run = self._memory[i, _M_ACTIVE] * self.dt  # [s] in a row, at the raise
        if i == FALLBACK_ERROR:
            return (
                f"safe torque for {1e3 * run:.3g} ms in a row "
                f"(≥ {1e3 * s.fallback_error_time:.3g} ms; {self._reasons.get(0, '')}): "
                "the law is not running and the squeeze is not commanded"
            )
        if i == OVERRUN_BURST:
            return (
                f"{s.overrun_burst} cycles overran their deadline within "
                f"{1e3 * s.burst_window:.3g} ms"
            )
        return (
            f"cycles overran their deadline for {1e3 * run:.3g} ms in a row "
            f"(≥ {1e3 * s.overrun_error_time:.3g} ms)"
        )

    def _pad_name(self, k: int) -> str:
        if self._grasp is not None and 0 <= k < len(self._grasp):
            return repr(self._grasp[k].pad.name)
        return "?"

    def _pad_pair(self, a: int, b: int) -> str:
        """``'left'–'right'`` of two rows of ``state.pad_arrays`` (robot pad indices)."""
        return f"{self._pad_names[a]!r}–{self._pad_names[b]!r}"

    @property
    def worst(self) -> str | None:
        """Severity of the worst event so far (``None`` if none)."""
        if not self.events:
            return None
        return max((e.severity for e in self.events), key=SEVERITIES.index)


# ---------------------------------------------------------------- kernels


@kernel
def monitor_tick(
    contact_error: np.ndarray,
    pads: np.ndarray,
    pairs: np.ndarray,
    T_object: np.ndarray,
    target: np.ndarray,
    books: np.ndarray,
    wrenches: np.ndarray,
    cone: np.ndarray,
    settings: np.ndarray,
    memory: np.ndarray,
    bursts: np.ndarray,
    t: float,
    rate: float,
    fallback: bool,
    overrun: bool,
    squeeze: float,
) -> int:
    r"""One cycle of :class:`wbc.monitor.GraspMonitor`; a bit mask of what changed.

    Evaluates each condition ``i`` of :data:`wbc.monitor.CONDITIONS` on this
    cycle's signals, counts the cycles it has held (``memory[i, 0]``) and been
    absent (``memory[i, 2]``), raises it (``memory[i, 1] = 1``) once it has
    held for its duration (``settings[_S_DURATIONS + i]`` cycles) and clears
    it once absent for ``settings[_S_CLEAR]`` cycles. ``memory[i, 3:6]`` gets
    the cycle's value, the pad (or pair) it is at and a second value. The
    signals:

    * slip: ``max_k ‖(e_k,x, e_k,y)‖`` [m] of the contact drifts ``contact_error`` ``(6k,)``;
    * pad distance: the largest ``‖p_a − p_b‖ − d_ab`` [m] over the rows
      ``(a, b, d_ab)`` of ``pairs`` ``(n, 3)``, ``a, b`` rows of ``pads``
      ``(P, 4, 4)`` and ``d_ab`` their distance at the grasp;
    * F/T (``wrenches`` ``(k, 6)`` [N, N·m], none when it has no rows), armed
      while ``squeeze ≥ 2 f_floor``: ``min f_z``, ``max ‖f_t‖ / f_z`` against
      ``μ = settings[_S_MU]`` and the cone margins ``1 − max_r a_r·w / (c_r f_z)``
      of ``cone[k]`` ``(16, 7)`` (``a_r`` with its ``f_z`` entry zeroed, then ``c_r``);
    * tank: ``T − T_min − 2δ`` [J] of ``books[0]`` and the reference ``rate``;
    * target: the position [m] and rotation [rad] error of ``T_object`` to
      ``target`` ``(4, 4)`` (none when it has no rows);
    * bursts: the times [s] of the last fallback (``bursts[0]``) and overrun
      (``bursts[1]``) cycles, ``t`` this cycle's.

    Returns bit ``i`` for each condition raised this cycle, bit ``i + N`` for
    each cleared (``N`` conditions).
    """
    n_conditions = memory.shape[0]
    active = np.zeros(n_conditions, dtype=np.bool_)
    # slip from the contact drifts
    slip, slip_pad = 0.0, -1.0
    for k in range(contact_error.shape[0] // 6):
        value = np.hypot(contact_error[6 * k], contact_error[6 * k + 1])
        if value > slip or slip_pad < 0:
            slip, slip_pad = value, float(k)
    for i in (SLIP_WARNING, SLIP_ERROR):
        memory[i, _V_VALUE], memory[i, _V_WHERE] = slip, slip_pad
    active[SLIP_WARNING] = slip >= settings[_S_SLIP_WARNING]
    active[SLIP_ERROR] = slip >= settings[_S_SLIP_ERROR]
    # distance between the pads, from the joints alone
    worst, worst_pair = 0.0, -1.0
    for j in range(pairs.shape[0]):
        a, b = int(pairs[j, 0]), int(pairs[j, 1])
        d = 0.0
        for r in range(3):
            d += (pads[a, r, 3] - pads[b, r, 3]) ** 2
        change = np.sqrt(d) - pairs[j, 2]
        if abs(change) > abs(worst) or worst_pair < 0:
            worst, worst_pair = change, float(j)
    memory[PAD_DISTANCE, _V_VALUE], memory[PAD_DISTANCE, _V_WHERE] = worst, worst_pair
    active[PAD_DISTANCE] = abs(worst) >= settings[_S_PAD_DISTANCE]
    # measured pad wrenches
    if wrenches.shape[0] > 0:
        floor, mu = settings[_S_NORMAL_FLOOR], settings[_S_MU]
        f_min, f_pad = np.inf, -1.0
        ratio, ratio_pad = -np.inf, -1.0
        margin, margin_pad = np.inf, -1.0
        for k in range(wrenches.shape[0]):
            fz = wrenches[k, 2]
            if fz < f_min:
                f_min, f_pad = fz, float(k)
            r = np.hypot(wrenches[k, 0], wrenches[k, 1]) / fz if fz > 0.0 else np.inf
            if r > ratio:
                ratio, ratio_pad = r, float(k)
            m = -np.inf
            if fz > 0.0:
                gauge = -np.inf
                for row in range(cone.shape[1]):
                    value = 0.0
                    for col in range(6):
                        value += cone[k, row, col] * wrenches[k, col]
                    gauge = max(gauge, value / (fz * cone[k, row, 6]))
                m = 1.0 - gauge
            if m < margin:
                margin, margin_pad = m, float(k)
        armed = squeeze >= 2.0 * floor
        memory[CONTACT_LOSS, _V_VALUE], memory[CONTACT_LOSS, _V_WHERE] = f_min, f_pad
        memory[CONTACT_LOSS, _V_OTHER] = squeeze
        active[CONTACT_LOSS] = armed and f_min < floor
        memory[FRICTION, _V_VALUE], memory[FRICTION, _V_WHERE] = ratio, ratio_pad
        memory[FRICTION, _V_OTHER] = mu
        active[FRICTION] = armed and mu > 0.0 and ratio > mu
        memory[CONE, _V_VALUE], memory[CONE, _V_WHERE] = margin, margin_pad
        memory[CONE, _V_OTHER] = mu
        active[CONE] = armed and mu > 0.0 and margin < 0.0
    # the tank at its floor, holding the reference back (no tank: an infinite level)
    b = books[0]
    above = b.level - b.floor - 2.0 * b.margin
    memory[TANK, _V_VALUE], memory[TANK, _V_OTHER] = above, rate
    active[TANK] = above <= settings[_S_TANK_BAND] and rate < 1.0 - 1e-9
    # the object against its requested target
    if target.shape[0] == 4:
        dp = 0.0
        for r in range(3):
            dp += (T_object[r, 3] - target[r, 3]) ** 2
        dp = np.sqrt(dp)
        trace = 0.0  # trace(R R_dᵀ) = Σ R_ij R_d,ij
        for r in range(3):
            for col in range(3):
                trace += T_object[r, col] * target[r, col]
        angle = np.arccos(min(max(0.5 * (trace - 1.0), -1.0), 1.0))
        off = dp > settings[_S_POSITION] or angle > settings[_S_ROTATION]
        for i in (TARGET_WARNING, TARGET_ERROR):
            memory[i, _V_VALUE], memory[i, _V_OTHER] = dp, angle
            active[i] = off
    # fallback and overrun: bursts within the window, and runs
    window = settings[_S_BURST_WINDOW]
    for which in range(2):
        flag = fallback if which == 0 else overrun
        count = int(settings[_S_FALLBACK_BURST if which == 0 else _S_OVERRUN_BURST])
        burst = FALLBACK_BURST if which == 0 else OVERRUN_BURST
        run = FALLBACK_ERROR if which == 0 else OVERRUN_ERROR
        if flag:
            for j in range(count - 1):  # the last `count` times, oldest first
                bursts[which, j] = bursts[which, j + 1]
            bursts[which, count - 1] = t
            active[burst] = t - bursts[which, 0] <= window
        active[run] = flag
    changed = 0
    clear = settings[_S_CLEAR]
    for i in range(n_conditions):
        if active[i]:
            memory[i, _M_ACTIVE] += 1.0
            memory[i, _M_ABSENT] = 0.0
        else:
            memory[i, _M_ACTIVE] = 0.0
            memory[i, _M_ABSENT] += 1.0
        if memory[i, _M_RAISED] == 0.0:
            if memory[i, _M_ACTIVE] >= settings[_S_DURATIONS + i]:
                memory[i, _M_RAISED] = 1.0
                changed |= 1 << i
        elif memory[i, _M_ABSENT] >= clear:
            memory[i, _M_RAISED] = 0.0
            changed |= 1 << (i + n_conditions)
    return changed


@warms
def _warm_up() -> None:
    target = read_only(np.eye(4))  # as ObjectImpedance.requested_pose
    wrenches = read_only(np.zeros((2, 6)))  # as GraspMonitor.update hands them over
    monitor_tick(
        np.zeros(12), np.zeros((2, 4, 4)), np.zeros((1, 3)), np.eye(4), target,
        new_books(1.0), wrenches, np.ones((2, 16, 7)), MonitorSettings().as_array(1e-3),
        np.zeros((_N, 6)), np.full((2, _MAX_BURST), -np.inf), 0.0, 1.0, False, False, 1.0,
    )  # fmt: skip
