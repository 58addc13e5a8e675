"""Metrics of a run, each with a physical pass criterion (DESIGN §7)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .controller import CLIP_TOLERANCE

if TYPE_CHECKING:
    from .log import Log


@dataclass(frozen=True)
class Metric:
    """One number of a run and its pass bound.

    A metric that the run cannot measure (a stiffness without a push: no
    force, no displacement) is *not applicable*: it has no value and is
    neither passed nor failed. It says why (``reason``); tables print it as
    ``n/a``, JSON gives ``"value": null, "ok": null``, and it does not count
    against a run (:attr:`failed`). Make one with :func:`not_applicable`.

    Attributes:
        name: Identifier (``"slip_max"``).
        value: Measured value (NaN when not applicable).
        bound: Pass bound.
        comparison: ``"<="`` (value must not exceed ``bound``) or ``">="``.
        unit: Unit of ``value`` and ``bound``.
        description: What was measured, and from what.
        applicable: Whether the run measures it.
        reason: Why it is not applicable (empty when it is).
    """

    name: str
    value: float
    bound: float
    comparison: str
    unit: str
    description: str
    applicable: bool = True
    reason: str = ""

    @property
    def passed(self) -> bool:
        """Whether it was measured and meets its bound (NaN never does)."""
        if not self.applicable:
            return False
        if not np.isfinite(self.value) and not (self.comparison == "<=" and self.value == -np.inf):
            return False
        return self.value <= self.bound if self.comparison == "<=" else self.value >= self.bound

    @property
    def failed(self) -> bool:
        """Whether it was measured and misses its bound."""
        return self.applicable and not self.passed

    @property
    def ok(self) -> bool:
        """Whether it does not fail the run: :attr:`passed`, or not applicable."""
        return not self.failed

    def as_dict(self) -> dict[str, object]:
        """JSON-friendly form (``value`` and ``ok`` are ``None`` when not applicable)."""
        return {
            "value": float(self.value) if self.applicable else None,
            "bound": float(self.bound),
            "comparison": self.comparison,
            "unit": self.unit,
            "ok": bool(self.passed) if self.applicable else None,
            "applicable": self.applicable,
            **({} if self.applicable else {"reason": self.reason}),
            "description": self.description,
        }


def not_applicable(metric: Metric, reason: str, *, description: str | None = None) -> Metric:
    """``metric`` marked not applicable because of ``reason`` (its value dropped;
    ``description`` replaces its own, e.g. one that quoted the value).

    Raises:
        ValueError: If ``reason`` is empty (a metric left out must say why).
    """
    if not reason:
        raise ValueError(f"metric {metric.name!r}: a not applicable metric needs a reason")
    return replace(
        metric,
        value=float("nan"),
        applicable=False,
        reason=reason,
        description=metric.description if description is None else description,
    )


def windowed(metric: Metric, window: np.ndarray | bool, what: str) -> Metric:
    """``metric``, or not applicable if the run has no cycle in its ``window``.

    A metric taken over a part of a run (the hold, a push's steady windows)
    is not measured by a run that ends, or faults, before that part (say
    ``wbc run lift --duration 0.3``): it says so, instead of failing on the
    NaN of an empty selection. A metric already not applicable is returned as
    it is.

    Args:
        metric: The metric, its value taken over ``window``.
        window: Mask of the cycles it is taken over ``(N,)``, or whether the
            run has them.
        what: That part of the run, for the reason (``"the hold (t >= 0.5 s)"``).
    """
    if not metric.applicable or np.any(window):
        return metric
    return not_applicable(metric, f"the run has no cycle in {what}")


def at_most(name: str, value: float, bound: float, unit: str, description: str) -> Metric:
    """A metric that passes when ``value <= bound``."""
    return Metric(name, float(value), float(bound), "<=", unit, description)


def at_least(name: str, value: float, bound: float, unit: str, description: str) -> Metric:
    """A metric that passes when ``value >= bound``."""
    return Metric(name, float(value), float(bound), ">=", unit, description)


def within(
    name: str, value: float, target: float, rel_tol: float, unit: str, description: str
) -> Metric:
    """A metric on the relative error ``|value − target| / |target| ≤ rel_tol`` (reported in %)."""
    err = abs(value - target) / abs(target) * 100.0 if target else np.inf
    return Metric(
        name,
        float(err),
        rel_tol * 100.0,
        "<=",
        "%",
        f"{description} (measured {value:.4g} {unit}, commanded {target:.4g} {unit})",
    )


def controller_metrics(log: Any, clip_tolerance: float = CLIP_TOLERANCE) -> list[Metric]:
    """Health of the controller in any run, from the columns :func:`wbc.loop.simulate` logs.

    Torques against their limits, law failures (the QP's status for the QP
    controller), fallbacks to the safe torque and non-finite torques. A law's
    torque may exceed its limit by the controller's ``clip_tolerance`` [N·m]
    (default :data:`wbc.controller.CLIP_TOLERANCE`), the rounding of its
    solver that clipping removes; more is a failure.
    """
    return [
        at_most(
            "torque_ratio_max",
            float(log["tau_ratio"].max()),
            1.0,
            "-",
            "largest |tau| / tau_max sent",
        ),
        at_most(
            "torque_limit_excess",
            float(log["clipped"].max()),
            clip_tolerance,
            "N·m",
            "largest amount a law's torque exceeded a limit before clipping (up to the "
            "controller's rounding tolerance)",
        ),
        at_least(
            "qp_solved",
            100.0 * float(np.mean(log["success"])),
            100.0,
            "%",
            "share of cycles whose law (QP) succeeded",
        ),
        at_most(
            "fallback_cycles",
            float(np.sum(log["fallback"])),
            0.0,
            "-",
            "cycles that sent the safe torque",
        ),
        at_most(
            "nan_count",
            float(np.sum(~np.isfinite(log["tau"]))),
            0.0,
            "-",
            "non-finite torques sent",
        ),
    ]


def masked_max(values: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Largest entry of ``values[mask]`` (NaN when the selection is empty)."""
    sel = np.asarray(values if mask is None else values[mask])
    return float(np.max(sel)) if sel.size else float("nan")


def masked_min(values: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Smallest entry of ``values[mask]`` (NaN when the selection is empty)."""
    sel = np.asarray(values if mask is None else values[mask])
    return float(np.min(sel)) if sel.size else float("nan")


def format_table(metrics: Sequence[Metric]) -> str:
    """Human-readable table of metrics; a not applicable one reads ``n/a`` with its reason."""
    lines = [f"{'metric':<28} {'value':>12} {'bound':>14}  {'unit':<8} ok"]
    for m in metrics:
        bound = f"{m.comparison + ' ' + format(m.bound, '.4g'):>14}"
        if not m.applicable:
            lines.append(f"{m.name:<28} {'n/a':>12} {bound}  {m.unit:<8} n/a ({m.reason})")
            continue
        lines.append(
            f"{m.name:<28} {m.value:>12.4g} {bound}  {m.unit:<8} {'yes' if m.passed else 'NO'}"
        )
    judged = [m for m in metrics if m.applicable]
    passed = sum(m.passed for m in judged)
    line = f"{passed}/{len(judged)} metrics within bounds"
    skipped = [m.name for m in metrics if not m.applicable]
    if skipped:
        line += f" ({len(skipped)} not applicable: {', '.join(skipped)})"
    lines.append(line)
    return "\n".join(lines)


def port_work(log: Log) -> np.ndarray:
    """Cumulative work [J] of the external wrench on the box, from MuJoCo poses."""
    ext = log["external"]
    dp = np.diff(log["object_position"], axis=0)
    R = log["object_rotation"]
    dtheta = np.array([pin.log3(R[k + 1] @ R[k].T) for k in range(len(R) - 1)])
    power = np.einsum("ij,ij->i", ext[:-1, :3], dp) + np.einsum("ij,ij->i", ext[:-1, 3:], dtheta)
    return np.concatenate([[0.0], np.cumsum(power)])


def energy_audit(log: Log, params: dict[str, Any]) -> float:
    """``max_t [ΔKE + ΔV − W_port](t) − (T(0) − T_min)`` [J]: ≤ 0 for a passive controller."""
    storage = log["kinetic_energy"] + log["spring_energy"]
    injected = storage - storage[0] - port_work(log)
    return float(np.max(injected) - (params["tank_initial"] - params["tank_minimum"]))
