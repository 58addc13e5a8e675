"""Tests of wbc.contact_sensing: pad contact wrenches from F/T, and contact detection."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.contact_sensing import ContactDetector, PadWrenches
from wbc.exceptions import ConfigurationError
from wbc.formulation import Formulation


def test_pad_wrenches_match_mujocos_contact_wrenches_once_the_weight_is_out(
    new_grasp_scene,
) -> None:
    """Holding the box at 30 N: the F/T readings with the pads' weight taken out equal
    the wrench MuJoCo's contacts apply (the contact frames are the pad sites at the
    grasp, the pads barely move); without the compensation they are a pad weight off."""
    scene = new_grasp_scene()
    scene.run(300)
    sensing = PadWrenches(scene.robot)
    assert np.allclose(sensing.masses, 0.1)  # the pads of dual_panda.xml
    reading = scene.world.read().wrenches
    R = scene.state.pad_arrays[0][:, :3, :3]
    measured = sensing(reading, R)
    truth = scene.world.contact_wrenches(scene.state)
    weight = 0.1 * 9.81  # [N]
    # the pads' inertia at their slow motion is below 1e-2 N; MuJoCo's contact wrench is
    # taken about the contact frame, which moved by the slip (< 1 mm: 3e-2 N·m at 30 N)
    assert np.abs(measured[:, :3] - truth[:, :3]).max() < 2e-2 * weight
    assert np.abs(measured[:, 3:] - truth[:, 3:]).max() < 3e-2
    assert np.abs(reading[:, :3] - truth[:, :3]).max() > 0.9 * weight


def test_pad_wrenches_name_a_reading_of_the_wrong_shape(robot) -> None:
    with pytest.raises(ConfigurationError, match=r"F/T readings have shape \(3, 6\), expected"):
        PadWrenches(robot)(np.zeros((3, 6)), np.tile(np.eye(3), (2, 1, 1)))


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
