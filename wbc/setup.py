"""A grasping setup assembled from the robot descriptions a user already has.

Each :class:`Arm` is a URDF or MJCF file (or a name of :mod:`wbc.robots`)
placed at a base pose; :func:`build_setup` assembles ONE ``mujoco.MjSpec``:

* the scene: floor, light, camera, an optional :class:`Table` and an
  optional free :class:`Box` (the object), MuJoCo options for stiff,
  non-creeping pad contacts (elliptic cones, ``noslip_iterations``, see
  DESIGN §7; the pad–box contacts become explicit pairs with sticking
  friction in :meth:`~wbc.model.RobotModel.from_spec`, :mod:`wbc.sim_contacts`);
* each arm's description, loaded by MuJoCo (URDF natively: ``<visual>``
  elements dropped, ``package://`` resolved, collision meshes MuJoCo cannot
  read dropped, static links kept as bodies so the flange frame exists),
  attached with ``MjSpec.attach`` at ``T_world_base`` under its name prefix;
* what hangs below the flange (fingers, a gripper) is removed and replaced
  by the arm's pads: per :class:`PadMount` a body welded to the flange with a
  box geom, the site ``NAME_pad_site`` on the pad surface (``z`` out of the
  pad) and a force/torque sensor pair (``NAME_pad_force``,
  ``NAME_pad_torque``) at the site ``NAME_pad_ft`` between flange and pad;
* one torque motor per arm joint that has none (``ctrlrange`` = the
  description's effort limit, gear 1), and the joints' velocity limits as the
  ``velocity_limit`` numeric.

Arm geoms do not collide (the controller plans no arm contact); joint
damping and friction of a description are removed and every arm joint gets
the arm's ``armature`` (the controller's model has no joint friction; a
geared motor's reflected inertia keeps the light wrist links stable at
1 kHz). The Pinocchio model is read from the compiled scene
(:meth:`wbc.model.RobotModel.from_spec`): one source of truth, checked to 1e-8.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError
from .model import RobotModel
from .robots import ROBOTS, robot_path

#: Mesh formats MuJoCo reads (others, e.g. COLLADA ``.dae``, are dropped).
_MESH_FORMATS = (".stl", ".obj", ".msh")


def _se3(pose: pin.SE3 | tuple[Sequence[float], Sequence[float]]) -> pin.SE3:
    """``pin.SE3`` of a pose given as one, or as ``(xyz [m], rpy [rad])``."""
    if isinstance(pose, pin.SE3):
        return pose.copy()
    try:
        xyz, rpy = (np.asarray(p, dtype=float) for p in pose)
    except (TypeError, ValueError) as exc:
        raise ConfigurationError(
            f"pose {pose!r} must be a pin.SE3 or (xyz, rpy) with 3 numbers each"
        ) from exc
    if xyz.shape != (3,) or rpy.shape != (3,) or not (np.all(np.isfinite(xyz + rpy))):
        raise ConfigurationError(f"pose {pose!r} must be (xyz, rpy) with 3 finite numbers each")
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


def _wxyz(R: np.ndarray) -> np.ndarray:
    """MuJoCo quaternion ``(w, x, y, z)`` of a rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R).ravel())
    return quat


@dataclass(frozen=True)
class PadMount:
    """A flat rectangular pad welded to an arm's flange.

    Attributes:
        name: Pad name (``"left"``): site ``NAME_pad_site``, geom ``NAME_pad``.
        position: Pad surface centre in the flange frame [m], ``(3,)``.
        rpy: Roll, pitch, yaw of the pad frame in the flange frame [rad]; the
            pad's ``z`` axis points out of the pad (into the grasped object).
        half_length: Half-size along the pad ``x`` axis [m].
        half_width: Half-size along the pad ``y`` axis [m].
        thickness: Pad thickness [m].
        mass: Pad mass [kg] (uniform box).
    """

    name: str
    position: tuple[float, float, float] = (0.0, 0.0, 0.05)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    half_length: float = 0.05
    half_width: float = 0.05
    thickness: float = 0.01
    mass: float = 0.1

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", self.name):
            raise ConfigurationError(f"pad name {self.name!r} must be an identifier")
        for what in ("half_length", "half_width", "thickness", "mass"):
            value = getattr(self, what)
            if not (np.isfinite(value) and 0.0 < value <= 1.0):
                raise ConfigurationError(f"pad {self.name!r}: {what}={value!r} must be in (0, 1]")


@dataclass(frozen=True)
class Arm:
    """One arm of a setup: a robot description placed in the world.

    Attributes:
        description: A URDF (``.urdf``) or MJCF (``.xml``) file, or the name
            of a robot of :mod:`wbc.robots` (``"ur5"``).
        prefix: Prefix of every name of this arm in the scene (``"left_"``).
        base: ``T_world_base``: a ``pin.SE3`` or ``(xyz [m], rpy [rad])``.
        flange: Body (URDF link) the pads are welded to; default: the named
            robot's flange.
        pads: The pads; default: one named after the prefix (``"left"``) at
            the named robot's pad offset along the flange ``z``.
        armature: Reflected rotor inertia added to every joint [kg·m²].
        package_dirs: Folders searched for ``package://NAME/...`` (a folder
            holding ``NAME``), after the URDF's own ancestors.
    """

    description: str | os.PathLike[str]
    prefix: str
    base: pin.SE3 | tuple[Sequence[float], Sequence[float]] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    flange: str | None = None
    pads: Sequence[PadMount] | None = None
    armature: float = 0.1
    package_dirs: Sequence[str | os.PathLike[str]] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z0-9_]*", self.prefix):
            raise ConfigurationError(f"arm prefix {self.prefix!r} must be letters, digits or _")
        if not (np.isfinite(self.armature) and self.armature >= 0.0):
            raise ConfigurationError(f"armature={self.armature!r} kg·m² must be >= 0")
        _se3(self.base)  # checks it

    @property
    def base_pose(self) -> pin.SE3:
        """``T_world_base`` as a ``pin.SE3``."""
        return _se3(self.base)


@dataclass(frozen=True)
class Table:
    """A fixed box the object rests on (body and geom ``table``).

    Attributes:
        position: Centre of the table box in the world [m], ``(3,)``.
        half_size: Half-sizes [m], ``(3,)``.
    """

    position: tuple[float, float, float] = (0.5, 0.0, 0.125)
    half_size: tuple[float, float, float] = (0.2, 0.3, 0.125)

    def __post_init__(self) -> None:
        _check_box("table", self.position, self.half_size)

    @property
    def top(self) -> float:
        """Height of the table top [m]."""
        return float(self.position[2] + self.half_size[2])


@dataclass(frozen=True)
class Box:
    """The free object (body, free joint and geom ``box``).

    Attributes:
        position: Initial centre in the world [m], ``(3,)``.
        half_size: Half-sizes [m], ``(3,)`` (``y`` is between the pads).
        mass: Mass [kg].
        friction: Sliding friction coefficient (pads and table).
    """

    position: tuple[float, float, float] = (0.5, 0.0, 0.325)
    half_size: tuple[float, float, float] = (0.075, 0.1, 0.075)
    mass: float = 1.0
    friction: float = 0.8

    def __post_init__(self) -> None:
        _check_box("box", self.position, self.half_size)
        if not (np.isfinite(self.mass) and self.mass > 0.0):
            raise ConfigurationError(f"box mass={self.mass!r} kg must be > 0")
        if not (np.isfinite(self.friction) and self.friction > 0.0):
            raise ConfigurationError(f"box friction={self.friction!r} must be > 0")


def _check_box(what: str, position: Sequence[float], half_size: Sequence[float]) -> None:
    p, h = np.asarray(position, dtype=float), np.asarray(half_size, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ConfigurationError(
            f"{what} position={tuple(position)!r} must be 3 finite numbers [m]"
        )
    if h.shape != (3,) or not np.all((h > 0.0) & np.isfinite(h)):
        raise ConfigurationError(f"{what} half_size={tuple(half_size)!r} must be 3 numbers > 0 [m]")


# ---------------------------------------------------------------- descriptions


def _resolve_package(uri: str, urdf: Path, package_dirs: Sequence[Path]) -> Path | None:
    """File of a ``package://NAME/rest`` URI: ``D/NAME/rest`` for ``D`` an
    ancestor of the URDF's folder or one of ``package_dirs``; ``None`` if absent."""
    name, _, rest = uri[len("package://") :].partition("/")
    for folder in [*urdf.resolve().parents, *package_dirs]:
        if folder.name == name and (folder / rest).is_file():
            return folder / rest
        if (folder / name / rest).is_file():
            return folder / name / rest
    return None


def _urdf_text(path: Path, package_dirs: Sequence[Path]) -> str:
    """The URDF as MuJoCo should read it: no ``<visual>`` (COLLADA meshes
    would stop it), meshes as absolute paths, unreadable meshes dropped."""
    text = re.sub(r"<visual\b.*?</visual>", "", path.read_text(), flags=re.S)

    def collision(match: re.Match[str]) -> str:
        block = match.group(0)
        mesh = re.search(r'filename\s*=\s*"([^"]+)"', block)
        if mesh is None:
            return block
        uri = mesh.group(1)
        if uri.startswith("package://"):
            file = _resolve_package(uri, path, package_dirs)
        else:
            file = (path.parent / uri.removeprefix("file://")).resolve()
        if file is None or not file.is_file() or file.suffix.lower() not in _MESH_FORMATS:
            return ""
        return block.replace(uri, str(file))

    return re.sub(r"<collision\b.*?</collision>", collision, text, flags=re.S)


def _urdf_velocity_limits(path: Path) -> dict[str, float]:
    """Velocity limit [rad/s or m/s] of each URDF joint that gives one."""
    limits = {}
    for joint in ET.parse(path).getroot().iter("joint"):
        limit = joint.find("limit")
        if limit is not None and limit.get("velocity") is not None:
            limits[joint.get("name", "")] = float(limit.get("velocity", "inf"))
    return limits


def _mjcf_velocity_limits(spec: mujoco.MjSpec) -> dict[str, float]:
    """The MJCF's ``velocity_limit`` numeric (joint order, as wbc's MJCFs have it)
    by joint name; empty without one."""
    numeric = spec.numeric("velocity_limit")
    if numeric is None:
        return {}
    joints = [
        j.name
        for j in spec.worldbody.find_all(mujoco.mjtObj.mjOBJ_JOINT)
        if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
    ]
    data = list(numeric.data)
    if len(data) != len(joints):
        raise ConfigurationError(
            f"numeric 'velocity_limit' has {len(data)} entries for {len(joints)} joints"
        )
    return dict(zip(joints, data, strict=True))


def _load_description(path: Path, package_dirs: Sequence[Path]) -> tuple[mujoco.MjSpec, dict]:
    """MjSpec of a URDF or MJCF file and its joints' velocity limits."""
    if not path.is_file():
        raise ConfigurationError(f"robot description not found: {str(path)!r}")
    suffix = path.suffix.lower()
    try:
        if suffix == ".urdf":
            spec = mujoco.MjSpec.from_string(_urdf_text(path, package_dirs))
            velocity = _urdf_velocity_limits(path)
            # a link without <inertial> weighs nothing (as in Pinocchio's URDF
            # parser), not what its collision meshes would
            for body in spec.bodies:
                if body.name != "world" and not body.explicitinertial:
                    body.explicitinertial = True
                    body.mass = 0.0
                    body.inertia = np.zeros(3)
        elif suffix in (".xml", ".mjcf"):
            spec = mujoco.MjSpec.from_file(str(path))
            velocity = _mjcf_velocity_limits(spec)
        else:
            raise ConfigurationError(
                f"robot description {str(path)!r} must be a .urdf or an MJCF .xml file"
            )
    except ValueError as exc:
        raise ConfigurationError(f"MuJoCo could not read {str(path)!r}: {exc}") from exc
    return spec, velocity


def _root_of(spec: mujoco.MjSpec, flange: mujoco.MjsBody) -> mujoco.MjsBody:
    """Top-level body of the tree that holds ``flange``."""
    body = flange
    while body.parent.name != "world":  # MuJoCo's world body (a URDF "world" link too)
        body = body.parent
    return body


def _strip_below(spec: mujoco.MjSpec, flange: mujoco.MjsBody) -> None:
    """Delete everything attached below the flange (fingers, grippers)."""
    for child in list(flange.bodies):
        spec.delete(child)


# ---------------------------------------------------------------- the scene


def _scene(table: Table | None, box: Box | None) -> mujoco.MjSpec:
    """The world of ``scenarios/assets/dual_panda.xml`` without its arms: 1 ms
    step, implicit-fast integrator, elliptic cones with 10 no-slip iterations
    (a held box does not creep, DESIGN §7), floor, light, the ``front``
    camera, the table and the box (condim 4, 5 ms contact time constant)."""
    spec = mujoco.MjSpec()
    spec.modelname = "wbc_setup"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.noslip_iterations = 10
    spec.memory = 8 << 20
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    grid = spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.25, 0.3, 0.35],
        rgb2=[0.3, 0.35, 0.4],
        width=256,
        height=256,
    )
    material = spec.add_material(name="grid", texrepeat=[6, 6])
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = grid.name
    world = spec.worldbody
    world.add_light(pos=[0.5, 0, 2], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[2, 2, 0.1],
        material="grid",
        contype=4,
        conaffinity=1,
    )
    world.add_camera(name="front", pos=[1.6, 0, 1.05], xyaxes=[0, 1, 0, -0.5, 0, 0.87])
    if table is not None:
        body = world.add_body(name="table", pos=list(table.position))
        body.add_geom(
            name="table",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(table.half_size),
            contype=4,
            conaffinity=1,
            rgba=[0.55, 0.4, 0.3, 1],
        )
    if box is not None:
        body = world.add_body(name="box", pos=list(box.position))
        body.add_freejoint(name="box")
        body.add_geom(
            name="box",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(box.half_size),
            mass=box.mass,
            condim=4,
            priority=1,
            solref=[0.005, 1],
            contype=1,
            conaffinity=1,
            friction=[box.friction, 0.02, 0.0001],
            rgba=[0.2, 0.5, 0.8, 1],
        )
    return spec


def _add_pad(spec: mujoco.MjSpec, flange: mujoco.MjsBody, pad: PadMount) -> None:
    """Pad body, geom, sites and F/T sensors of ``pad`` on ``flange``.

    The pad body's centre is half a thickness behind the surface site; its
    inertia is a uniform box's, ``m/12 · (b² + c²)`` per axis.
    """
    R = pin.rpy.rpyToMatrix(np.asarray(pad.rpy, dtype=float))
    surface = np.asarray(pad.position, dtype=float)
    half = np.array([pad.half_length, pad.half_width, 0.5 * pad.thickness])
    full = 2.0 * half
    body = flange.add_body(
        name=f"{pad.name}_pad_body",
        pos=surface - R[:, 2] * half[2],
        quat=_wxyz(R),
        mass=pad.mass,
        inertia=pad.mass
        / 12.0
        * np.array(
            [full[1] ** 2 + full[2] ** 2, full[0] ** 2 + full[2] ** 2, full[0] ** 2 + full[1] ** 2]
        ),
        explicitinertial=True,
    )
    body.add_geom(  # the pad class of dual_panda.xml
        name=f"{pad.name}_pad",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=half,
        contype=2,
        conaffinity=1,
        condim=4,
        friction=[0.8, 0.02, 0.0001],
        solref=[0.005, 1],
        rgba=[0.2, 0.2, 0.2, 1],
        mass=0.0,
    )
    body.add_site(name=f"{pad.name}_pad_ft", pos=[0, 0, half[2]], size=[0.004, 0, 0])
    body.add_site(name=f"{pad.name}_pad_site", pos=[0, 0, half[2]], size=[0.005, 0, 0])
    for kind, sensor in (
        ("force", mujoco.mjtSensor.mjSENS_FORCE),
        ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
    ):
        spec.add_sensor(
            name=f"{pad.name}_pad_{kind}",
            type=sensor,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"{pad.name}_pad_ft",
        )


def _resolve_arm(arm: Arm) -> tuple[Path, str, tuple[PadMount, ...]]:
    """File, flange and pads of ``arm``: the registry's for a name, the arm's own else.

    Raises:
        ConfigurationError: If the description is neither a registered name
            nor a file, or a file comes without its flange.
    """
    text = str(arm.description)
    registered = ROBOTS.get(text)
    if registered is not None:
        path, offset = robot_path(text), registered.pad_offset
        flange = arm.flange or registered.flange
    else:
        path, offset = Path(text), 0.05
        if not path.is_file():
            raise ConfigurationError(
                f"robot {text!r} is neither a file nor a registered robot {sorted(ROBOTS)}"
            )
        if arm.flange is None:
            raise ConfigurationError(f"arm {text!r}: give the flange body (Arm(flange=...))")
        flange = arm.flange
    if arm.pads is not None:
        pads = tuple(arm.pads)
    else:
        pads = (PadMount(arm.prefix.rstrip("_") or "pad", position=(0.0, 0.0, offset)),)
    return path, flange, pads


def _add_arm(spec: mujoco.MjSpec, arm: Arm) -> tuple[list[str], dict[str, float]]:
    """Attach ``arm`` to the scene; its pad names and joints' velocity limits."""
    path, flange_name, pads = _resolve_arm(arm)
    child, velocity = _load_description(path, [Path(d) for d in arm.package_dirs])
    flange = child.body(flange_name)
    if flange is None:
        bodies = [b.name for b in child.bodies if b.name and b is not child.worldbody]
        raise ConfigurationError(
            f"flange {flange_name!r} is not a body (URDF link) of {str(path)!r}; bodies: {bodies}"
        )
    _strip_below(child, flange)
    root = _root_of(child, flange)
    for joint in root.find_all(mujoco.mjtObj.mjOBJ_JOINT):
        joint.damping = np.zeros_like(np.asarray(joint.damping))
        joint.frictionloss = 0.0
        joint.armature = arm.armature
    for geom in root.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        geom.contype = 0
        geom.conaffinity = 0
        geom.group = 1
    driven = {a.target for a in child.actuators}
    motors = []  # (joint, effort limit) of each joint without a motor
    for joint in root.find_all(mujoco.mjtObj.mjOBJ_JOINT):
        if joint.name in driven:
            continue
        if not joint.actfrclimited or joint.actfrcrange[1] <= 0:
            raise ConfigurationError(
                f"joint {joint.name!r} of {str(path)!r} has no effort limit "
                "(URDF <limit effort>, MJCF actuatorfrcrange) and no motor"
            )
        motors.append((joint.name, float(min(-joint.actfrcrange[0], joint.actfrcrange[1]))))
    T = arm.base_pose
    frame = spec.worldbody.add_frame(pos=T.translation, quat=_wxyz(T.rotation))
    frame.attach_body(root, arm.prefix, "")
    for joint, effort in motors:
        spec.add_actuator(
            name=arm.prefix + joint,
            target=arm.prefix + joint,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrlrange=[-effort, effort],
            ctrllimited=True,
        )
    flange_in_scene = spec.body(arm.prefix + flange_name)
    for pad in pads:
        _add_pad(spec, flange_in_scene, pad)
    return [p.name for p in pads], {arm.prefix + k: v for k, v in velocity.items()}


def build_setup(
    arms: Sequence[Arm],
    *,
    box: Box | None = Box(),
    table: Table | None = Table(),
    edit: Callable[[mujoco.MjSpec], None] | None = None,
) -> RobotModel:
    """Assemble the scene of ``arms``, ``table`` and ``box`` and build both engines.

    Args:
        arms: The arms (distinct prefixes).

    Keyword Args:
        box: The free object, or ``None``.
        table: The table, or ``None``.
        edit: Optional function that edits the assembled ``mujoco.MjSpec``
            before compilation; both engines see the edit.

    Returns:
        The :class:`~wbc.model.RobotModel`: pads in arm order, object ``"box"``.

    Raises:
        ConfigurationError: If a description, flange, pad or name is missing
            or clashes, or the engines disagree.
    """
    if not arms:
        raise ConfigurationError("build_setup needs at least one arm")
    prefixes = [a.prefix for a in arms]
    if len(set(prefixes)) != len(prefixes):
        raise ConfigurationError(f"arm prefixes {prefixes} must be distinct")
    spec = _scene(table, box)
    pad_names: list[str] = []
    velocity: dict[str, float] = {}
    for arm in arms:
        names, limits = _add_arm(spec, arm)
        clash = set(names) & set(pad_names)
        if clash:
            raise ConfigurationError(f"pad names {sorted(clash)} are used by two arms")
        pad_names += names
        velocity.update(limits)
    joints = [
        j.name
        for j in spec.worldbody.find_all(mujoco.mjtObj.mjOBJ_JOINT)
        if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
    ]
    spec.add_numeric(name="velocity_limit", data=[velocity.get(name, np.inf) for name in joints])
    if edit is not None:
        edit(spec)
    robot = RobotModel.from_spec(
        spec, pads=pad_names, object_body="box" if box is not None else None
    )
    compiled = [robot.mj_model.joint(j).name for j in range(robot.mj_model.njnt)]
    if [n for n in compiled if n in set(joints)] != joints:  # pragma: no cover - MuJoCo order
        raise ConfigurationError("MuJoCo compiled the joints in an unexpected order")
    return robot
