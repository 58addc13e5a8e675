"""The state of one control tick and every rigid-body term computed from it.

Tasks and constraints read a :class:`State`; they never call Pinocchio again
for a quantity that is here. Frames: ``T_world_pad`` is the pose of a pad site
in the world; ``LOCAL`` quantities are expressed in the frame they belong to.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .exceptions import ConfigurationError, StateError
from .grasp import adjoint_dual, grasp_matrix
from .jit import warm_up
from .linalg import all_finite, cho_factor, cho_solve, cross
from .model import Pad, RobotModel
from .terms import closed_chain_inertia, frame_poses, state_terms

# the fixed arguments of wbc.terms.state_terms read off Pinocchio (State._views_of_data)
_A = np.ndarray
_DataViews = tuple[_A, _A, _A, _A, tuple, tuple, tuple, _A, _A, _A, _A]
#: :attr:`State.pad_wrenches` of a tick without F/T readings (read-only)
_NO_PAD_WRENCHES = np.zeros((0, 6))
_NO_PAD_WRENCHES.setflags(write=False)


@dataclass(frozen=True)
class GraspContact:
    """A pad holding the object, fixed to the object since the grasp.

    Attributes:
        pad: The pad.
        T_object_contact: Pose of the contact frame ``C`` in the object frame.
            At grasp time ``C`` coincides with the pad site frame, so its ``z``
            axis is the inward normal of the object face.
    """

    pad: Pad
    T_object_contact: pin.SE3


@dataclass
class ContactTerms:
    """Per-tick terms of one grasp contact (all in the contact frame ``C``).

    Attributes:
        J: Relative Jacobian ``J_c = J_C − Ad(M⁻¹) J_pad``, shape ``(6, nv)``:
            relative twist of the object's contact frame w.r.t. the pad.
        drift: Relative acceleration at zero ``q̈`` (``J̇_c v``), shape ``(6,)``.
        velocity: Relative twist ``J_c v``, shape ``(6,)``.
        error: Pose drift since grasp ``log6(T_pad⁻¹ T_C)``, shape ``(6,)``.
        T_world_contact: Current pose of the object's contact frame.
    """

    J: np.ndarray
    drift: np.ndarray
    velocity: np.ndarray
    error: np.ndarray
    T_world_contact: pin.SE3


@dataclass(frozen=True)
class PadKinematics:
    """World-aligned kinematics of a pad site (``LOCAL_WORLD_ALIGNED``).

    With ``(v, ω)`` the LOCAL twist of the site, ``R`` its orientation and
    ``(a_v, a_ω)`` its LOCAL spatial acceleration at ``q̈ = 0``,
    ``J = diag(R, R) J_local`` and ``J̇v = (R (a_v + ω × v), R a_ω)``, because
    ``p̈ = d/dt (R v) = R (v̇ + ω × v)`` (the spatial acceleration's linear part
    is not the classical one) and ``d/dt (R ω) = R ω̇``.

    Attributes:
        T_world_pad: Pose of the site.
        J: Jacobian of ``(ṗ, ω)`` in world coordinates, ``(6, nv)``.
        velocity: ``(ṗ, ω)`` ``(6,)`` [m/s, rad/s].
        drift: ``J̇v`` ``(6,)`` [m/s², rad/s²].
    """

    T_world_pad: pin.SE3
    J: np.ndarray
    velocity: np.ndarray
    drift: np.ndarray


class State:
    """Robot state of one control tick and the rigid-body terms derived from it.

    Call :meth:`update` once per tick; then read the attributes. The arrays
    of the rigid-body terms (``M``, ``h``, ``g``, the pad, object and contact
    terms) are, like Pinocchio's ``Data``, overwritten in place by the next
    :meth:`update` (no allocation per tick); copy what must outlive its tick.
    ``q`` and ``v`` are each tick's own copies.

    Attributes:
        robot: The setup.
        q: Pinocchio configuration ``(nq,)`` (read-only view).
        v: Pinocchio velocity ``(nv,)`` (read-only view).
        t: Time [s].
        M: Joint-space inertia, symmetric, ``(nv, nv)``.
        h: Nonlinear effects (Coriolis, centrifugal, gravity), ``(nv,)``.
        g: Generalized gravity ``∂U/∂q``, ``(nv,)``.
        potential_energy: Gravitational potential energy ``U`` [J].
        T_world_pad: Pose of each pad site.
        J_pad: LOCAL Jacobian of each pad site, ``(6, nv)``.
        v_pad: LOCAL twist of each pad site, ``(6,)``.
        a_pad_drift: LOCAL spatial acceleration of each pad at ``q̈ = 0``, ``(6,)``.
        T_world_object: Pose of the object (``None`` without object).
        v_object: Object twist, linear velocity of its origin and angular
            velocity, both in the world frame, ``(6,)``.
        J_object: Jacobian of :attr:`v_object`, ``(6, nv)``.
        contacts: Grasp contact terms (empty when nothing is grasped).
        contact_velocity: Relative twists of all contacts, stacked ``(6 k,)``.
        contact_drift: Their ``J̇_c v``, stacked ``(6 k,)``.
        contact_error: Their pose drifts since grasp, stacked ``(6 k,)``.
        tick: Counter of :meth:`update` (and :meth:`update_poses`) calls (keys
            per-tick caches).
        poses_only: True after :meth:`update_poses` (only the poses are this
            tick's), False after :meth:`update`.
        pad_wrenches: The pads' force–torque readings of the tick as the
            sensors give them (:attr:`wbc.sensing.Measurement.wrenches`: per
            pad of ``robot.pads``, sensor frame, raw), ``(P, 6)`` [N, N·m];
            ``(0, 6)`` where none are fitted or none were passed to :meth:`update`.
    """

    def __init__(self, robot: RobotModel) -> None:
        warm_up()  # no control cycle loads a compiled kernel
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self._q_shape, self._v_shape = (self.model.nq,), (self.model.nv,)  # read once
        self.grasp: tuple[GraspContact, ...] = ()
        self.t = 0.0
        self.q = pin.neutral(self.model)
        self.v = np.zeros(self.model.nv)
        self._grasp_cache: tuple = (None, ())  # (grasp, _contact_constants())
        # the outputs of state_terms, reused while the grasp keeps its number of contacts
        self._outputs: tuple[np.ndarray, ...] = ()
        self._outputs_contacts = -1
        # (grasp, the arguments of state_terms but v, kept while the grasp lasts)
        self._arguments: tuple = (None, ())
        self.J_object = np.zeros((6, self.model.nv))
        self.v_object = np.zeros(6)
        self._J_contacts_object = self.J_object
        self._J_contacts = self.J_object[:0]
        self._T_world_contact = np.zeros((0, 4, 4))
        # per pad: T_world_pad (4, 4), J_pad, v_pad, a_pad_drift; none before update()
        self._pads = (np.zeros((0, 4, 4)), np.zeros((0, 6, self.model.nv)), *np.zeros((2, 0, 6)))
        self._T_object = np.eye(4)
        self._object_inertia = np.empty((6, 6))  # Λ_c, written when first read in a tick
        self._data_views = self._views_of_data()
        self._load_kernel()
        self.contact_velocity = self.contact_drift = self.contact_error = np.zeros(0)
        self._cache: dict[str, np.ndarray] = {}
        self.tick = 0  # incremented by every update(), for per-tick caches of tasks
        self.poses_only = False
        self.pad_wrenches = _NO_PAD_WRENCHES

    # ----------------------------------------------------------------- grasp

    def set_grasp(self, pads: Sequence[str] | None = None) -> None:
        """Fix each pad to the object where it is now (call after :meth:`update`).

        Args:
            pads: Pad names; all pads when ``None``. An empty sequence releases.
        """
        if not self.robot.has_object:
            raise ConfigurationError("cannot grasp: the model has no object")
        names = [p.name for p in self.robot.pads] if pads is None else list(pads)
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ConfigurationError(f"pads listed more than once in the grasp: {duplicates}")
        T_world_object = self.T_world_object
        assert T_world_object is not None
        grasp = []
        for name in names:
            pad = self.robot.pad(name)
            T_world_pad = self.data.oMf[pad.frame_id]
            grasp.append(GraspContact(pad, T_world_object.actInv(T_world_pad)))
        self.grasp = tuple(grasp)
        self._read_terms()  # the contact terms of the new grasp (Pinocchio's data is unchanged)
        self._cache = {}
        self.tick += 1

    # ---------------------------------------------------------------- update

    def update(
        self,
        q: np.ndarray,
        v: np.ndarray,
        t: float = 0.0,
        *,
        pad_wrenches: np.ndarray | None = None,
    ) -> None:
        """Compute every rigid-body term at ``(q, v)``.

        Args:
            q: Configuration ``(nq,)``.
            v: Velocity ``(nv,)``.
            t: Time [s].
            pad_wrenches: The tick's raw pad F/T readings ``(P, 6)`` [N, N·m]
                (kept as :attr:`pad_wrenches`, not copied); ``None``: none.

        Raises:
            StateError: If ``q`` or ``v`` has the wrong shape or is not finite.
        """
        q, v = self._take(q, v, t)
        self.pad_wrenches = _NO_PAD_WRENCHES if pad_wrenches is None else pad_wrenches
        model, data = self.model, self.data
        # one pass: M (upper triangle), nle, g, both energies, the joint
        # Jacobians, and the spatial accelerations at q̈ = 0 (the drift terms)
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        self.potential_energy = float(data.potential_energy)
        self._read_terms()
        self.poses_only = False
        self._cache = {}
        self.tick += 1

    def update_poses(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> None:
        """Only the poses at ``(q, v)``: a few µs, against :meth:`update`'s tens.

        After it, ``q``, ``v``, ``t``, :attr:`T_world_object` and
        :attr:`T_world_pad` are this tick's (forward kinematics); every other
        term (``M``, ``h``, ``g``, the Jacobians, twists and contact terms) is
        still the last :meth:`update`'s, and :attr:`poses_only` is True. It
        serves what is a function of the configuration alone, such as a
        spring's :meth:`~wbc.constraints.Spring.potential_energy` evaluated by
        a judge (:mod:`scenarios._grasp`); a controller refuses to step on such
        a state (:class:`wbc.controller.Controller`).

        Raises:
            StateError: As :meth:`update`.
        """
        q, _ = self._take(q, v, t)
        pin.framesForwardKinematics(self.model, self.data, q)
        self._frame_poses(self._T_object, self._pads[0])
        self.poses_only = True
        self._cache = {}
        self.tick += 1

    def _take(self, q: np.ndarray, v: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Check ``q``, ``v``, keep read-only copies of them and ``t``; the arrays as given."""
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        if q.shape != self._q_shape:
            raise StateError(f"q has shape {q.shape}, expected {self._q_shape}")
        if v.shape != self._v_shape:
            raise StateError(f"v has shape {v.shape}, expected {self._v_shape}")
        if not all_finite(q, v):
            bad = "q" if not np.all(np.isfinite(q)) else "v"
            raise StateError(f"{bad} contains NaN or inf: {q if bad == 'q' else v}")
        self.q = q.copy()
        self.q.setflags(write=False)
        self.v = v.copy()
        self.v.setflags(write=False)
        self.t = float(t)
        return q, v

    def invalidate(self, t: float) -> None:
        """Mark the state unmeasured at ``t`` [s]: ``q`` and ``v`` become NaN (the
        terms stay those of the last update). A controller stepped on it falls
        back (:class:`wbc.controller.Controller`); the next :meth:`update` makes
        it valid again."""
        self.q = np.full(self._q_shape, np.nan)
        self.q.setflags(write=False)
        self.v = np.full(self._v_shape, np.nan)
        self.v.setflags(write=False)
        self.t = float(t)

    def _read_terms(self) -> None:
        """Everything else in one kernel call on views of Pinocchio's data
        (:func:`wbc.terms.state_terms`), into the arrays of the last tick
        (new ones when a new grasp has another number of contacts)."""
        grasp, arguments = self._arguments
        if grasp is not self.grasp:  # every argument but v, kept while the grasp lasts
            if self._outputs_contacts != len(self.grasp):
                self._adopt_outputs(self._new_outputs())
            arguments = (*self._data_views, *self._contact_constants(), *self._outputs)
            self._arguments = (self.grasp, arguments)
        state_terms(self.v, *arguments)

    def _adopt_outputs(self, outputs: tuple[np.ndarray, ...]) -> None:
        """Make the outputs of :func:`~wbc.terms.state_terms` the state's terms."""
        self._outputs, self._outputs_contacts = outputs, len(self.grasp)
        (self.M, self.h, self.g, self._T_object, *pads, J_co, stacked, T_wc, v_object) = outputs
        self._pads = tuple(pads)  # T_world_pad, J_pad, v_pad, a_pad_drift
        k = 6 * len(self.grasp)
        self._J_contacts_object, self._J_contacts, self.J_object = J_co, J_co[:k], J_co[k:]
        self.contact_velocity, self.contact_drift, self.contact_error = stacked
        self._T_world_contact, self.v_object = T_wc, v_object

    def _views_of_data(self) -> _DataViews:
        """The arguments of :func:`wbc.terms.state_terms` that stay fixed:
        views of :attr:`data` (Pinocchio writes them in place), the pads'
        placements in their parent joints and their supporting columns."""
        model, data = self.model, self.data
        pads = self.robot.pads
        X = np.empty((len(pads), 6, 6))
        support = np.zeros((len(pads), model.nv), dtype=np.bool_)
        for k, pad in enumerate(pads):
            frame = model.frames[pad.frame_id]
            X[k] = frame.placement.toActionMatrixInverse()
            for j in model.supports[frame.parentJoint]:
                joint = model.joints[j]
                if joint.nv > 0:  # the universe has none
                    support[k, joint.idx_v : joint.idx_v + joint.nv] = True
        # without an object, the pose read is the universe's (and ignored)
        object_frame = data.oMf[self.robot.object_frame_id if self.robot.has_object else 0]
        frames = [p.frame_id for p in pads] or [0]  # the kernel reads none of a stand-in
        nv = model.nv  # reshaped: Eigen's (6, 1) and (1, 1) arrive as vectors
        M, J = data.M.reshape(nv, nv), data.J.reshape(6, nv)
        assert np.shares_memory(M, data.M) and np.shares_memory(J, data.J)
        return (
            M,
            data.nle,
            data.g,
            J,
            tuple(data.oMf[f].rotation for f in frames),
            tuple(data.oMf[f].translation for f in frames),
            tuple(data.a[model.frames[f].parentJoint].vector for f in frames),
            X,
            support,
            object_frame.rotation,
            object_frame.translation,
        )

    def _load_kernel(self) -> None:
        """Load :func:`~wbc.terms.state_terms` (and :func:`~wbc.terms.frame_poses`,
        of :meth:`update_poses`) for this robot's number of pads
        (a tuple length is part of a kernel's type), on scratch outputs: no
        update pays it."""
        v = np.zeros(self.model.nv)
        v.setflags(write=False)  # as update() passes it
        arguments = (*self._data_views, *self._contact_constants(), *self._new_outputs())
        state_terms(v, *arguments)
        outputs = self._new_outputs()
        self._frame_poses(outputs[3], outputs[4])

    def _frame_poses(self, T_object: np.ndarray, T_pads: np.ndarray) -> None:
        """:func:`~wbc.terms.frame_poses` on the object's and the pads' ``data.oMf``
        views (items 4, 5, 9 and 10 of :meth:`_views_of_data`) into ``T_object``
        ``(4, 4)`` and ``T_pads`` ``(P, 4, 4)``."""
        views = self._data_views
        frame_poses(views[4], views[5], views[9], views[10], T_object, T_pads)

    def _new_outputs(self) -> tuple[np.ndarray, ...]:
        """Fresh outputs of :func:`~wbc.terms.state_terms`: ``M``, ``h``, ``g``,
        the object pose; per pad, pose, Jacobian, twist and drift; the stacked
        contact and object Jacobians, the contacts' velocity, drift and error,
        their poses and the object twist."""
        P, k, nv = len(self.robot.pads), len(self.grasp), self.model.nv
        return (
            np.empty((nv, nv)), np.empty(nv), np.empty(nv), np.empty((4, 4)),
            np.empty((P, 4, 4)), np.empty((P, 6, nv)), np.empty((P, 6)), np.empty((P, 6)),
            np.empty((6 * k + 6, nv)), np.empty((3, 6 * k)), np.empty((k, 4, 4)), np.empty(6),
        )  # fmt: skip

    @property
    def T_world_object(self) -> pin.SE3 | None:
        """Pose of the object (``None`` without object or before :meth:`update`;
        a copy, built once per tick)."""
        if not self.robot.has_object or self.tick == 0:
            return None
        if "T_world_object" not in self._cache:
            self._cache["T_world_object"] = pin.SE3(self._T_object)
        return self._cache["T_world_object"]

    @property
    def T_world_object_homogeneous(self) -> np.ndarray:
        """:attr:`T_world_object` as a ``(4, 4)`` array (identity without object)."""
        return self._T_object

    # ------------------------------------------------------ derived (cached)

    @property
    def M_cholesky(self) -> np.ndarray:
        """Lower Cholesky factor of :attr:`M` ``(nv, nv)``, computed once per tick."""
        if "M_chol" not in self._cache:
            self._cache["M_chol"] = cho_factor(self.M)
        return self._cache["M_chol"]

    @property
    def M_inv(self) -> np.ndarray:
        """Inverse joint-space inertia ``(nv, nv)``, computed once per tick."""
        if "M_inv" not in self._cache:
            self._cache["M_inv"] = cho_solve(self.M_cholesky, np.eye(self.model.nv))
        return self._cache["M_inv"]

    @property
    def J_contacts(self) -> np.ndarray:
        """Stacked contact Jacobians ``(6 k, nv)`` (the ``J`` of :attr:`contacts` are views)."""
        return self._J_contacts

    @property
    def object_inertia(self) -> np.ndarray:
        """Closed-chain apparent inertia ``Λ_c = (J_o P J_oᵀ)⁻¹`` of the object, ``(6, 6)``.

        The inertia the object shows to an external wrench at its origin
        (world-aligned) when the hands hold it and the torques are fixed: the
        object's own inertia plus what the arms add through the grasp.
        ``P = M⁻¹ − M⁻¹J_cᵀ(J_c M⁻¹ J_cᵀ)⁻¹J_c M⁻¹`` is the response ``q̈ = P f``
        of the grasped system to a generalized force ``f``. Computed once per
        tick, into the same array every tick (like the other terms).
        """
        if "Lambda_c" not in self._cache:
            # (J_o P J_oᵀ)⁻¹ is the object block of (J M⁻¹ Jᵀ)⁻¹ with J = [J_c; J_o]
            # (inverse of a Schur complement): one solve with M, one 18×18 factor.
            closed_chain_inertia(self.M, self.J_contacts_object, self._object_inertia)
            self._cache["Lambda_c"] = self._object_inertia
        return self._cache["Lambda_c"]

    @property
    def J_contacts_object(self) -> np.ndarray:
        """Contact Jacobians stacked over the object Jacobian ``(6 k + 6, nv)``."""
        return self._J_contacts_object

    @property
    def G(self) -> np.ndarray:
        """Grasp map ``w_object = G λ`` (world-aligned object frame), ``(6, 6 k)``."""
        if "G" not in self._cache:
            if not self.grasp:
                self._cache["G"] = np.zeros((6, 0))
            else:
                assert self.T_world_object is not None
                R_wo = self.T_world_object.rotation
                self._cache["G"] = grasp_matrix(
                    [
                        (R_wo @ c.T_object_contact.rotation, R_wo @ c.T_object_contact.translation)
                        for c in self.grasp
                    ]
                )
        return self._cache["G"]

    @property
    def T_world_pad(self) -> list[pin.SE3]:
        """Pose of each pad site (built on first access in a tick)."""
        if "T_world_pad" not in self._cache:
            self._cache["T_world_pad"] = [pin.SE3(T) for T in self._pads[0]]  # type: ignore[assignment]
        return self._cache["T_world_pad"]  # type: ignore[return-value]

    @property
    def J_pad(self) -> list[np.ndarray]:
        """LOCAL Jacobian of each pad site, ``(6, nv)`` (views of one stacked array)."""
        return list(self._pads[1])

    @property
    def v_pad(self) -> list[np.ndarray]:
        """LOCAL twist of each pad site, ``(6,)`` (views of one stacked array)."""
        return list(self._pads[2])

    @property
    def a_pad_drift(self) -> list[np.ndarray]:
        """LOCAL spatial acceleration of each pad at ``q̈ = 0``, ``(6,)`` (views)."""
        return list(self._pads[3])

    @property
    def pad_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pad, stacked: pose ``(P, 4, 4)``, LOCAL Jacobian ``(P, 6, nv)``,
        twist ``(P, 6)`` and drift ``(P, 6)``; the state's own arrays, written
        in place each tick while the grasp keeps its number of contacts (for
        kernels)."""
        return self._pads

    def pad_kinematics(self, k: int) -> PadKinematics:
        """World-aligned Jacobian, twist and drift of pad ``k`` (computed once per tick)."""
        key = f"pad{k}"
        if key not in self._cache:
            R = self.T_world_pad[k].rotation
            J, v, a = self.J_pad[k], self.v_pad[k], self.a_pad_drift[k]
            self._cache[key] = PadKinematics(  # type: ignore[assignment]
                self.T_world_pad[k],
                np.vstack([R @ J[:3], R @ J[3:]]),
                np.concatenate([R @ v[:3], R @ v[3:]]),
                np.concatenate([R @ (a[:3] + cross(v[3:], v[:3])), R @ a[3:]]),
            )
        return self._cache[key]  # type: ignore[return-value]

    @property
    def a_object_drift(self) -> np.ndarray:
        """``J̇_o v`` of :attr:`v_object`: ``(ω × ṗ, 0)``, shape ``(6,)``."""
        vx, vy, vz, wx, wy, wz = self.v_object.tolist()
        return np.array([wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx, 0.0, 0.0, 0.0])

    def _contact_constants(self) -> tuple:
        """The arguments of :func:`~wbc.terms.state_terms` fixed while the grasp
        lasts: whether there is an object, its free-flyer's index in ``v``, and
        per grasp contact the pad index ``(k,)``, ``T_object_contact``
        ``(k, 4, 4)``, ``Ad(T_object_contact⁻¹)`` ``(k, 6, 6)`` and the contact
        frame's own Jacobian ``(k, 6, nv)``."""
        grasp, constants = self._grasp_cache
        if grasp is not self.grasp:
            k, nv = len(self.grasp), self.model.nv
            has_object = self.robot.has_object
            i = self.robot.coordinates.object_v_pin if has_object else 0
            pad_index = np.array([self.robot.pads.index(c.pad) for c in self.grasp], dtype=np.int64)
            T_oc, Ad_co = np.empty((k, 4, 4)), np.empty((k, 6, 6))
            J_contact = np.zeros((k, 6, nv))
            for j, c in enumerate(self.grasp):
                T_oc[j] = c.T_object_contact.homogeneous
                # the contact frame is rigidly attached to the object free-flyer
                Ad_co[j] = c.T_object_contact.toActionMatrixInverse()
                J_contact[j, :, i : i + 6] = Ad_co[j]
            constants = (has_object, int(i), pad_index, T_oc, Ad_co, J_contact)
            self._grasp_cache = (self.grasp, constants)
        return constants

    @property
    def T_world_contacts(self) -> np.ndarray:
        """World poses of the grasp contact frames, stacked ``(k, 4, 4)`` (the state's
        own array, written in place each tick; for kernels)."""
        return self._T_world_contact

    @property
    def contacts(self) -> list[ContactTerms]:
        """Grasp contact terms, views into the stacked arrays (empty when nothing is grasped)."""
        if "contacts" not in self._cache:
            J_co = self._J_contacts_object
            contacts = []
            for j in range(len(self.grasp)):
                rows = slice(6 * j, 6 * j + 6)
                contacts.append(
                    ContactTerms(
                        J=J_co[rows],
                        drift=self.contact_drift[rows],
                        velocity=self.contact_velocity[rows],
                        error=self.contact_error[rows],
                        T_world_contact=pin.SE3(self._T_world_contact[j]),
                    )
                )
            self._cache["contacts"] = contacts  # type: ignore[assignment]
        return self._cache["contacts"]  # type: ignore[return-value]

    # --------------------------------------------------------------- helpers

    def contact_wrench_to_object(self, k: int) -> np.ndarray:
        """Dual adjoint ``(6, 6)``: contact ``k``'s wrench to the world-aligned object frame."""
        c = self.grasp[k]
        assert self.T_world_object is not None
        R_wo = self.T_world_object.rotation
        return adjoint_dual(
            R_wo @ c.T_object_contact.rotation, R_wo @ c.T_object_contact.translation
        )

    @property
    def q_actuated(self) -> np.ndarray:
        """Actuated joint positions ``(na,)`` in actuator order."""
        return self.q[self.robot.actuated_q]

    @property
    def v_actuated(self) -> np.ndarray:
        """Actuated joint velocities ``(na,)`` in actuator order."""
        return self.v[self.robot.actuated_v]
