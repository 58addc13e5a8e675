r"""Contacts that come and go: the QP's layout changes between ticks, the torque does not jump.

The lift scene starts with the pads touching the box as it rests on the
table. Here the grasp is first empty (the box is not in the controlled
dynamics' contact set: the QP sees a box that the table carries,
``Formulation.support = 1``), then both pad contacts are added in one tick
(the decision vector grows from 20 to 32 entries) and the box's weight is
handed from the table to the pads over a ramp (``σ: 1 → 0``) while the
squeeze ramps from 0. The reverse: squeeze to 0 and weight back to the table
(``σ: 0 → 1``), then the contacts are removed.

The claim (issue 20, item 1): the torque at the switch tick changes by no
more than it changes from tick to tick during the ramp that follows, since
the new contact's wrench starts from (and a removed one ends at) zero. Each
test has a contrast run that switches without the handover and must jump:
by ``J_aᵀ λ`` of the box's weight (about ``m g`` times a lever of half a
metre, several N·m), which shows the check can fail.
"""

from __future__ import annotations

import numpy as np
import pytest

from wbc.constraints import NormalForceLimits
from wbc.log import Log
from wbc.loop import simulate
from wbc.scenario import load_scenario

SWITCH = 0.1  # [s] time of the switch
RAMP = 0.3  # [s] handover
DURATION = 0.5  # [s]
SQUEEZE = 30.0  # [N]


def _run(*, add: bool, handover: bool) -> tuple[Log, int]:
    """Lift's scene with the contacts added (``add``) or removed at :data:`SWITCH`.

    The contrast run (no handover) runs without the grip reflex: it puts the box's
    weight on the pads at once at zero squeeze, which the reflex answers a tick
    later with a squeeze step of its own (1.8 N·m measured), not the switch's."""
    scenario = load_scenario("lift")(tank=False, grip_reflex=handover)
    world, state, controller = scenario.setup(solver="proxsuite", seed=0)
    formulation = controller.formulation
    for constraint in controller.constraints:
        if isinstance(constraint, NormalForceLimits):
            constraint.minimum = 0.0  # the contact may carry nothing: it starts or ends at 0
    if add:
        state.set_grasp([])
        formulation.support = 1.0
        scenario.internal.set_squeeze(0.0)
    else:
        scenario.internal.set_squeeze(SQUEEZE)

    def on_tick(t: float, st, w) -> None:
        s = min(max((t - SWITCH) / RAMP, 0.0), 1.0) if add else min(t / RAMP, 1.0)
        if add:
            if t >= SWITCH - 1e-9 and not st.grasp:
                st.set_grasp()
            if st.grasp:
                formulation.support = (1.0 - s) if handover else 0.0
                scenario.internal.set_squeeze(SQUEEZE * s)
        else:
            if handover:
                formulation.support = s
                scenario.internal.set_squeeze(SQUEEZE * (1.0 - s))
            if t >= SWITCH + RAMP - 1e-9 and st.grasp:
                st.set_grasp([])
                formulation.support = 1.0

    switch = SWITCH if add else SWITCH + RAMP
    log = simulate(world, state, controller, duration=DURATION, on_tick=on_tick)
    return log, int(round(switch / world.control_dt))


def _jumps(log: Log) -> np.ndarray:
    """Largest joint torque change from each tick to the next ``(n − 1,)`` [N·m]."""
    return np.abs(np.diff(log["tau"], axis=0)).max(axis=1)


@pytest.mark.parametrize("add", [True, False], ids=["add", "remove"])
def test_a_contact_handed_over_switches_without_a_torque_jump(add: bool) -> None:
    log, k = _run(add=add, handover=True)
    assert not log["fallback"].any()
    jumps = _jumps(log)
    # the switch happens between tick k − 1 and tick k
    ramp = jumps[k : k + int(RAMP / 1e-3)] if add else jumps[k - int(RAMP / 1e-3) : k - 1]
    assert jumps[k - 1] <= ramp.max(), (jumps[k - 1], ramp.max())


@pytest.mark.parametrize("add", [True, False], ids=["add", "remove"])
def test_a_contact_switched_without_handover_jumps(add: bool) -> None:
    log, k = _run(add=add, handover=False)
    jumps = _jumps(log)
    # the pads' share of the weight appears or vanishes at once: J_aᵀ λ of about m g
    weight = 9.81 * 1.0  # [N] the default box
    assert jumps[k - 1] > 0.1 * weight, jumps[k - 1]  # a lever of over 0.1 m
    assert jumps[k - 1] > 5 * np.delete(jumps, [k - 1, 0]).max()
