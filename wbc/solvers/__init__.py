r"""QP solver backends with one contract: ``Solver.solve(qp) -> SolverResult``.

Every backend solves the :class:`~wbc.qp.QuadraticProgram`

.. math::

    \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.}\quad A x = b,\quad l \le C x \le u

and reports its multipliers in one sign convention,

.. math::

    H x + g + A^T y + C^T z = 0, \qquad z_i > 0 \text{ when } C_i x = u_i,
    \quad z_i < 0 \text{ when } C_i x = l_i,

so that :func:`kkt_residuals` judges every backend alike.

Backends, one module each (as in ``qpsolvers``):

- ``"proxsuite"``: :class:`ProxSuiteSolver` (:mod:`wbc.solvers.proxsuite_`),
  ProxSuite dense ProxQP, one persistent ``QP`` object, ``init`` once then
  ``update`` + warm start from the previous result.
- ``"osqp"``: :class:`OSQPSolver` (:mod:`wbc.solvers.osqp_`), OSQP 1.x on
  the sparsity pattern of the upper triangle of ``H`` and of ``[A; C]``,
  updated in place each cycle.
- ``"daqp"`` (when the ``daqp`` package is installed): :class:`DaqpSolver`
  (:mod:`wbc.solvers.daqp_`), DAQP's dual active-set method through one
  persistent ``daqp.Model``, updated each cycle.
- any other name in ``qpsolvers.available_solvers``:
  :class:`QpsolversSolver` (:mod:`wbc.solvers.qpsolvers_`), a cold solve
  through ``qpsolvers.solve_problem`` (for comparisons, not for the hot path).

The rest of the package:

- :mod:`wbc.solvers.base`: the :class:`Solver` interface,
  :class:`SolverResult`, :data:`SOLVED` and :func:`kkt_residuals`;
- :mod:`wbc.solvers.shortcut`: :class:`ActiveSetShortcut` and
  :func:`active_rows`;
- :mod:`wbc.solvers.factory`: :func:`make_solver`, :func:`available_solvers`
  and :func:`check_solver`.

The compiled kernels that only the solvers use sit in the module that calls
them (``base``, ``shortcut``, ``osqp_``), with the conventions of
:mod:`wbc.jit`; each registers its warm-up, which runs when a solver is made.

:func:`make_solver` puts the backend behind :class:`ActiveSetShortcut`
unless ``shortcut=False``: each solve first tries the previous solution's
active set and keeps the result only if it is a KKT point of the whole
problem, else the backend solves. In the control loop the guess serves nearly
every cycle; the backend is the solver of record whenever the active set
changes.

``solve`` never raises on a numerical failure: it returns a result with
``success=False`` and a descriptive ``status``.
"""

from __future__ import annotations

from .base import SOLVED, Solver, SolverResult, kkt_residuals
from .daqp_ import DaqpSolver
from .factory import available_solvers, check_solver, make_solver
from .osqp_ import OSQPSolver
from .proxsuite_ import ProxSuiteSolver
from .qpsolvers_ import QpsolversSolver
from .shortcut import ActiveSetShortcut, active_rows

__all__ = [
    "SOLVED",
    "ActiveSetShortcut",
    "DaqpSolver",
    "OSQPSolver",
    "ProxSuiteSolver",
    "QpsolversSolver",
    "Solver",
    "SolverResult",
    "active_rows",
    "available_solvers",
    "check_solver",
    "kkt_residuals",
    "make_solver",
]
