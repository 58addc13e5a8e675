"""Tests of wbc.contact_sensing: pad contact wrenches from F/T, and contact detection."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.contact_sensing import ContactDetector
from wbc.exceptions import ConfigurationError
from wbc.formulation import Formulation
from wbc.pad_load import PadLoadCompensation
from wbc.state import State


def test_pad_wrenches_match_mujocos_contact_wrenches_once_the_load_is_out(
    new_grasp_scene,
) -> None:
    """Holding the box at 30 N: every pad's F/T reading with its load taken out, in
    the pad site frames (what a guarded approach reads before any grasp), equals the
    wrench MuJoCo's contacts apply (the contact frames are the pad sites at the
    grasp, the pads barely move), and the grasp-frame compensation of the same tick;
    the raw readings are a pad weight off."""
    scene = new_grasp_scene()
    scene.run(300)
    state, world = scene.state, scene.world
    reading = world.read().wrenches
    state.update(state.q, state.v, state.t, pad_wrenches=reading)
    compensation = PadLoadCompensation(scene.robot)
    in_grasp = compensation.update(state)
    measured = compensation.pads(state)
    truth = world.contact_wrenches(state)
    weight = 0.1 * 9.81  # [N], the pads of dual_panda.xml
    # MuJoCo's contact wrench is taken about the contact frame, which moved by the
    # slip since the grasp (< 1 mm: 3e-2 N·m at 30 N)
    assert np.abs(measured[:, :3] - truth[:, :3]).max() < 2e-2 * weight
    assert np.abs(measured[:, 3:] - truth[:, 3:]).max() < 3e-2
    assert np.abs(measured[:, :3] - in_grasp[:, :3]).max() < 2e-2 * weight
    assert np.abs(reading[:, :3] - truth[:, :3]).max() > 0.9 * weight


def test_pad_wrenches_name_a_reading_of_the_wrong_shape(grasp_scene) -> None:
    """A state updated without F/T readings: refused with the shape it has."""
    state = State(grasp_scene.robot)
    state.update(grasp_scene.state.q, grasp_scene.state.v, 0.0)  # no pad_wrenches
    with pytest.raises(ConfigurationError, match=r"pad F/T readings have shape \(0, 6\)"):
        PadLoadCompensation(grasp_scene.robot).pads(state)


def test_detector_debounces_and_releases_with_hysteresis() -> None:
    detector = ContactDetector(2, threshold=2.0, release=0.5, cycles=3)
    readings = [(3.0, 0.0), (3.0, 0.0), (1.0, 0.0), (3.0, 0.0), (3.0, 0.0), (3.0, 0.0)]
    touching = [detector.update(np.array(f)).copy() for f in readings]
    # a dip below the threshold restarts the count: contact after three in a row
    assert [t[0] for t in touching] == [False, False, False, False, False, True]
    assert not any(t[1] for t in touching)
    for f in (1.0, 0.4, 0.4):  # between the thresholds it stays; below release for 2 cycles
        state = detector.update(np.array([f, 0.0])).copy()
    assert state[0]
    assert not detector.update(np.array([0.4, 0.0]))[0]  # the third: free


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(threshold=1.0, release=1.0), r"0 <= release < threshold, got release = 1.0 N"),
        (dict(cycles=0), r"cycles = 0 must be an integer >= 1"),
    ],
)
def test_detector_names_bad_settings(kwargs, message) -> None:
    with pytest.raises(ConfigurationError, match=message):
        ContactDetector(2, **kwargs)


@pytest.mark.parametrize("value", [-0.1, 1.5, float("nan")])
def test_support_outside_the_unit_interval_is_refused(value: float) -> None:
    with pytest.raises(ConfigurationError, match=r"support must be in \[0, 1\], got"):
        Formulation(support=value)
