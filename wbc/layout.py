"""Named blocks of the QP decision vector.

The decision vector is ``x = (q̈, λ_1, …, λ_k)``: joint accelerations of the
whole model (robot and object, Pinocchio order) and, for each grasp contact,
the wrench that the pad applies to the object in the contact frame,
``λ_i = (f_x, f_y, f_z, τ_x, τ_y, τ_z)``. The joint torques are eliminated:
the actuated rows of the dynamics give them as an affine function of ``x``
(:class:`Context.tau_matrix`, :class:`Context.tau_offset`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .exceptions import ConfigurationError
from .linalg import affine
from .state import State


class Layout:
    """Slices of the decision vector.

    Attributes:
        nv: Joint acceleration block size.
        qdd: Slice of ``q̈`` in ``x``.
        contact_names: Pad name of each wrench block, in order.
        n: Size of ``x``.
    """

    def __init__(self, nv: int, contact_names: Sequence[str] = ()) -> None:
        self.nv = int(nv)
        self.qdd = slice(0, self.nv)
        self.contact_names = tuple(contact_names)
        self._wrench = {
            name: slice(self.nv + 6 * k, self.nv + 6 * (k + 1))
            for k, name in enumerate(self.contact_names)
        }
        self.n = self.nv + 6 * len(self.contact_names)

    @property
    def n_contacts(self) -> int:
        """Number of wrench blocks."""
        return len(self.contact_names)

    @property
    def wrenches(self) -> slice:
        """Slice of all wrench blocks ``(λ_1, …, λ_k)``."""
        return slice(self.nv, self.n)

    def wrench(self, contact: str | int) -> slice:
        """Slice of the wrench block of ``contact`` (pad name or index)."""
        if isinstance(contact, int):
            if not 0 <= contact < self.n_contacts:
                raise ConfigurationError(f"contact index {contact} out of range")
            contact = self.contact_names[contact]
        try:
            return self._wrench[contact]
        except KeyError:
            raise ConfigurationError(
                f"no wrench block for contact {contact!r}; blocks are {list(self.contact_names)}"
            ) from None

    def __getattr__(self, name: str) -> slice:
        # layout.wrench_left, layout.wrench_right, ...
        if name.startswith("wrench_") and name[7:] in self.__dict__.get("_wrench", {}):
            return self._wrench[name[7:]]
        raise AttributeError(name)


@dataclass(slots=True)
class Context:
    """Everything a task or constraint reads in one tick.

    Attributes:
        state: Rigid-body terms of the tick.
        layout: Decision-vector blocks.
        tau_matrix: ``τ = tau_matrix @ x + tau_offset``, shape ``(na, n)``.
        tau_offset: Shape ``(na,)``.
        dt: Control period [s].
    """

    state: State
    layout: Layout
    tau_matrix: np.ndarray
    tau_offset: np.ndarray
    dt: float

    def torques(self, x: np.ndarray) -> np.ndarray:
        """Joint torques ``(na,)`` of a decision vector ``x`` ``(n,)`` (one compiled call).

        Raises:
            ConfigurationError: If ``x`` does not have shape ``(n,)``.
        """
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (self.tau_matrix.shape[1],):
            raise ConfigurationError(
                f"x has shape {x.shape}, expected ({self.tau_matrix.shape[1]},)"
            )
        tau = np.empty(self.tau_matrix.shape[0])
        affine(self.tau_matrix, x, self.tau_offset, tau)
        return tau
