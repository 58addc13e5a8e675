r"""Pad contact from the pads' force/torque sensors: the wrench on what a pad touches.

A six-axis F/T sensor between the flange and a pad (``NAME_pad_force``,
``NAME_pad_torque`` in the MJCF, read in :attr:`wbc.sensing.Measurement.wrenches`
in the pad site's frame about its origin) carries the pad's own weight as
well as the wrench ``w = (f, m)`` that the pad applies to what it touches.
For a pad of mass ``m_p`` whose centre of mass sits at ``c`` in the site
frame, at rest or moving slowly (its inertia is neglected: ``m_p |a|`` is
0.01 N at 0.1 m/s² for the 0.1 kg pads),

.. math::

    w = w_{ft} + \begin{pmatrix} f_g \\ c \times f_g \end{pmatrix},
    \qquad f_g = m_p R^T g,

with ``R`` the pad site's orientation (from the measured joints' forward
kinematics, :attr:`wbc.state.State.T_world_pad`) and ``g`` the gravity
vector of the world [m/s²]. The sensor reading is the force on the pad from
the flange as MuJoCo signs it, which is the pad's action ``f`` less its
weight ``f_g`` (the flange holds the pad up): hence the ``+``. ``w`` is
what the controller would call the pad's contact wrench, in the frame of
the QP's ``λ`` at the moment of a grasp (the contact frame is put on the
pad site). Its ``z`` force is the
pad's normal push (the site's ``z`` axis faces the object).

:class:`ContactDetector` declares a pad in contact when that normal force
stays above a threshold for a few consecutive cycles (a debounce against
sensor noise), and out of contact when it stays below a lower one
(hysteresis). No simulator contact list is read.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .exceptions import ConfigurationError
from .model import RobotModel


class PadWrenches:
    """Pad contact wrenches from F/T readings, the pads' weight taken out.

    The pads' masses and centres of mass are read once from the MuJoCo model
    (the sensor's body: the robot's calibration), in each pad site's frame.

    Args:
        robot: The setup; its pads must carry F/T sensors.

    Raises:
        ConfigurationError: If a pad has no ``NAME_pad_force`` sensor.
    """

    def __init__(self, robot: RobotModel) -> None:
        m = robot.mj_model
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)  # subtree centres of mass at qpos0
        self.robot = robot
        self.gravity = np.array(m.opt.gravity, dtype=float)  # [m/s²], world
        masses, centres = [], []
        for pad in robot.pads:
            sensor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, f"{pad.name}_pad_force")
            if sensor < 0:
                raise ConfigurationError(
                    f"pad {pad.name!r} has no force sensor {pad.name}_pad_force: "
                    "its contact cannot be measured"
                )
            body = int(m.site_bodyid[m.sensor_objid[sensor]])
            site = m.site(pad.site).id
            R_site = d.site_xmat[site].reshape(3, 3)
            masses.append(float(m.body_subtreemass[body]))
            # centre of mass of the sensed subtree, in the pad site's frame
            centres.append(R_site.T @ (d.subtree_com[body] - d.site_xpos[site]))
        self.masses = np.array(masses)  # [kg] ``(P,)``
        self.centres = np.array(centres).reshape(-1, 3)  # [m] ``(P, 3)``

    def __call__(self, reading: np.ndarray, R_world_pad: np.ndarray) -> np.ndarray:
        """Contact wrenches ``(P, 6)`` [N, N·m] in the pad site frames.

        Args:
            reading: F/T readings ``(P, 6)`` (:attr:`wbc.sensing.Measurement.wrenches`).
            R_world_pad: Orientations of the pad sites ``(P, 3, 3)``.

        Raises:
            ConfigurationError: If ``reading`` is not ``(P, 6)``.
        """
        P = self.masses.shape[0]
        reading = np.asarray(reading, dtype=float)
        if reading.shape != (P, 6):
            raise ConfigurationError(
                f"F/T readings have shape {reading.shape}, expected ({P}, 6) (one row per pad)"
            )
        # f_g = m_p Rᵀ g per pad, and its moment about the site, c × f_g
        f_g = self.masses[:, None] * np.einsum("kji,j->ki", R_world_pad, self.gravity)
        out = reading.copy()
        out[:, :3] += f_g
        out[:, 3:] += np.cross(self.centres, f_g)
        return out


class ContactDetector:
    """Contact of each pad from its measured normal force, with debounce and hysteresis.

    Args:
        n_pads: Number of pads ``P``.

    Keyword Args:
        threshold: Normal force [N] above which a pad counts as touching.
        release: Normal force [N] below which a touching pad counts as free
            (``< threshold``).
        cycles: Consecutive cycles the force must stay past a threshold
            before the state changes (≥ 1).

    Raises:
        ConfigurationError: If ``0 <= release < threshold`` or ``cycles >= 1``
            does not hold.
    """

    def __init__(
        self, n_pads: int, *, threshold: float = 2.0, release: float = 0.5, cycles: int = 3
    ) -> None:
        if not (np.isfinite(threshold) and np.isfinite(release) and 0 <= release < threshold):
            raise ConfigurationError(
                f"contact thresholds need 0 <= release < threshold, got release = {release!r} N, "
                f"threshold = {threshold!r} N"
            )
        if int(cycles) != cycles or cycles < 1:
            raise ConfigurationError(f"cycles = {cycles!r} must be an integer >= 1")
        self.threshold = float(threshold)
        self.release = float(release)
        self.cycles = int(cycles)
        self.touching = np.zeros(int(n_pads), dtype=bool)
        self._count = np.zeros(int(n_pads), dtype=np.int64)

    def reset(self) -> None:
        """Every pad free."""
        self.touching[:] = False
        self._count[:] = 0

    def update(self, normal_force: np.ndarray) -> np.ndarray:
        """Feed one cycle's normal forces ``(P,)`` [N]; the pads in contact ``(P,)`` (a view)."""
        f = np.asarray(normal_force, dtype=float)
        if f.shape != self.touching.shape:
            raise ConfigurationError(
                f"normal forces have shape {f.shape}, expected {self.touching.shape}"
            )
        # a pad's count runs while its force is past the threshold of the other state
        past = np.where(self.touching, f < self.release, f > self.threshold)
        self._count = np.where(past, self._count + 1, 0)
        flip = self._count >= self.cycles
        self.touching ^= flip
        self._count[flip] = 0
        return self.touching
