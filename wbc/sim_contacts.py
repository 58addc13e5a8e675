r"""The simulated pad–object contact: explicit MuJoCo pairs whose friction sticks.

MuJoCo's friction has no position: a contact's friction rows ask for the
tangential relative acceleration ``a_t = −b·v_t`` (a velocity reference,
``b = 2 / (d_max · τ_f)`` for the time constant ``τ_f`` of its ``solref``),
and noslip enforces that without regularisation. That acceleration is
``J_t q̈``: the velocity-product part ``J̇_t q̇`` of the true relative
acceleration is left out. A held object whose contact points move along
curved paths in the arms' joint space (``J̇_t q̇ ≠ 0``, any motion of the
arms) therefore slides at the steady rate

.. math::

    v_t = \frac{\dot J_t \dot q}{b} = \frac{d_{max}\, τ_f}{2}\, \dot J_t \dot q,

which grows with the square of the speed and with ``τ_f``, and does not
depend on the squeeze, ``impratio`` or the noslip iterations. Measured in
``wbc run lift`` (box at up to 0.17 m/s): the slip rate goes with the square
of the box's speed, and a pad walks 1.2 mm on the box at ``τ_f`` = 20 ms,
0.25 mm at 5 ms (the normal contact's time constant) and 0.06 mm at 2 ms. A
real sticking pad does not walk.

:func:`add_pad_object_pairs` makes each pad–object geom pair an explicit
``<pair>`` with the contact MuJoCo would make (condim, friction, solref,
solimp, margin, gap) and a shorter friction time constant ``solreffriction``
(:data:`FRICTION_TIMECONST`, 2 ms: MuJoCo's floor of two 1 ms timesteps).
The normal direction keeps its own ``solref``, so squeeze, centre of
pressure and F/T readings keep their dynamics. An explicit pair replaces
MuJoCo's own contact of those two geoms (no contact is counted twice).

The pair needs one set of parameters for the two geoms: those of the geom
of higher ``priority``, or the common ones when both have the same priority;
two geoms of one priority with different parameters are refused (MuJoCo
mixes them by rules of its options that this module does not repeat).
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from .exceptions import ConfigurationError

#: Time constant of the pad–object contacts' friction rows [s] (``solreffriction``).
FRICTION_TIMECONST = 0.002


def _collide(a: mujoco.MjsGeom, b: mujoco.MjsGeom) -> bool:
    """Whether MuJoCo's contype/conaffinity filter lets ``a`` and ``b`` touch."""
    return bool((a.contype & b.conaffinity) or (b.contype & a.conaffinity))


def _parameters(a: mujoco.MjsGeom, b: mujoco.MjsGeom) -> mujoco.MjsGeom:
    """The geom whose contact parameters the pair of ``a`` and ``b`` takes."""
    if a.priority != b.priority:
        return a if a.priority > b.priority else b
    same = (
        a.condim == b.condim
        and np.array_equal(a.friction, b.friction)
        and np.array_equal(a.solref, b.solref)
        and np.array_equal(a.solimp, b.solimp)
    )
    if not same:
        raise ConfigurationError(
            f"geoms {a.name!r} and {b.name!r} have the same priority {a.priority} and different "
            "condim, friction, solref or solimp: give the object geom a higher priority, "
            "or build with friction_timeconst=None to keep MuJoCo's own contacts"
        )
    return a


def add_pad_object_pairs(
    spec: mujoco.MjSpec,
    pad_geoms: Sequence[str],
    object_body: str,
    friction_timeconst: float = FRICTION_TIMECONST,
) -> list[mujoco.MjsPair]:
    """Add an explicit contact pair per pad geom and object geom (module docstring).

    Pairs the spec already has for two of these geoms are kept as they are,
    and geoms that MuJoCo's contype/conaffinity filter or an ``<exclude>`` of
    their bodies keeps apart get none (a pair would bypass both).

    Args:
        spec: The scene, modified in place (before compilation).
        pad_geoms: Names of the pads' box geoms.
        object_body: Name of the object body; each of its geoms is paired.
        friction_timeconst: Time constant of the pairs' friction rows [s],
            positive; MuJoCo raises it to two timesteps if shorter.

    Returns:
        The pairs added.

    Raises:
        ConfigurationError: If ``friction_timeconst`` is not positive and
            finite, a geom or the body is missing, or two geoms have the same
            priority and different contact parameters.
    """
    if not (np.isfinite(friction_timeconst) and friction_timeconst > 0.0):
        raise ConfigurationError(
            f"friction_timeconst = {friction_timeconst!r} s must be positive and finite"
        )
    body = spec.body(object_body)
    if body is None:
        raise ConfigurationError(f"object body {object_body!r} not found in the scene")
    objects = list(body.find_all(mujoco.mjtObj.mjOBJ_GEOM))
    pads = []
    for name in pad_geoms:
        geom = spec.geom(name)
        if geom is None:
            raise ConfigurationError(f"pad geom {name!r} not found in the scene")
        pads.append(geom)
    existing = {frozenset((p.geomname1, p.geomname2)) for p in spec.pairs}
    excluded = {frozenset((e.bodyname1, e.bodyname2)) for e in spec.excludes}
    added = []
    for pad in pads:
        apart = frozenset((pad.parent.name, object_body)) in excluded
        for obj in objects:
            if apart or not _collide(pad, obj) or frozenset((pad.name, obj.name)) in existing:
                continue
            source = _parameters(obj, pad)
            slide, spin, roll = (float(f) for f in source.friction)
            pair = spec.add_pair(
                geomname1=obj.name,
                geomname2=pad.name,
                condim=source.condim,
                friction=[slide, slide, spin, roll, roll],
                solref=list(source.solref),
                solimp=list(source.solimp),
                solreffriction=[friction_timeconst, 1.0],
                margin=max(pad.margin, obj.margin),
                gap=max(pad.gap, obj.gap),
            )
            added.append(pair)
    return added


def pairs_of(mj_model: mujoco.MjModel, geom: int) -> np.ndarray:
    """Mask ``(npair,)`` of the explicit pairs ``geom`` is part of."""
    return (mj_model.pair_geom1 == geom) | (mj_model.pair_geom2 == geom)


def scale_object_friction(mj_model: mujoco.MjModel, geom: int, scale: float) -> None:
    """Multiply the sliding friction of ``geom`` by ``scale``, in its own
    parameters and in every explicit pair it is part of (the pairs of
    :func:`add_pad_object_pairs` hold a copy).

    Args:
        mj_model: The compiled model, modified in place.
        geom: Geom id.
        scale: Factor, positive.
    """
    mj_model.geom_friction[geom, 0] *= scale
    mj_model.pair_friction[pairs_of(mj_model, geom), :2] *= scale
