"""The compiled kernels (wbc.jit) against their NumPy definitions."""

from __future__ import annotations

import numpy as np
import pytest

from wbc import controller, formulation, linalg, se3, tank, terms
from wbc.damping import damping_from_ratio
from wbc.qp import QuadraticProgram
from wbc.solvers import kkt_residuals
from wbc.solvers.base import bound_scale, kkt_residuals_kernel
from wbc.solvers.osqp_ import OUTSIDE, REFUSED, WRITTEN, sparse_values
from wbc.tasks import object_impedance, posture


def spd(rng: np.random.Generator, n: int, floor: float = 0.1) -> np.ndarray:
    X = rng.normal(size=(n, n))
    return X @ X.T + floor * np.eye(n)


def test_closed_chain_inertia_is_the_object_block_of_the_inverse() -> None:
    rng = np.random.default_rng(0)
    M = spd(rng, 20)
    J = rng.normal(size=(18, 20))
    expected = np.linalg.inv(J @ np.linalg.solve(M, J.T))[-6:, -6:]
    out = np.empty((6, 6))
    terms.closed_chain_inertia(M, J, out)
    np.testing.assert_allclose(out, expected, rtol=1e-9)


def test_closed_chain_inertia_rejects_an_indefinite_inertia() -> None:
    M = -np.eye(8)
    with pytest.raises(np.linalg.LinAlgError):
        terms.closed_chain_inertia(M, np.eye(8)[:6], np.empty((6, 6)))


def test_closed_chain_inertia_rejects_jacobians_that_lost_rank() -> None:
    rng = np.random.default_rng(0)
    J = rng.normal(size=(18, 20))
    J[3] = J[1]  # a contact row repeated: J M⁻¹ Jᵀ is singular up to round-off
    with pytest.raises(np.linalg.LinAlgError, match="rank loss"):
        terms.closed_chain_inertia(spd(rng, 20), J, np.empty((6, 6)))


@pytest.mark.parametrize("zeta", [0.0, 0.3, 1.0])
def test_impedance_terms_match_the_damping_design(zeta: float) -> None:
    rng = np.random.default_rng(1)
    K = np.diag([1000.0, 800.0, 1200.0, 30.0, 25.0, 40.0])
    Lambda = spd(rng, 6, 1.0)
    e, e_dot = rng.normal(size=6), rng.normal(size=6)
    basis = np.eye(6)
    D, acc = object_impedance.impedance_terms(K, Lambda, zeta, e, e_dot, basis)
    D_ref = damping_from_ratio(K, Lambda, zeta)
    np.testing.assert_allclose(D, D_ref, rtol=0, atol=1e-9 * np.abs(K).max())
    np.testing.assert_allclose(acc, np.linalg.solve(Lambda, K @ e + D_ref @ e_dot), rtol=1e-8)
    # the next tick starts from these eigenvectors: same design, to round-off
    Lambda_next = Lambda + 1e-3 * spd(rng, 6, 1.0)
    D_warm, acc_warm = object_impedance.impedance_terms(K, Lambda_next, zeta, e, e_dot, basis)
    D_cold, acc_cold = object_impedance.impedance_terms(K, Lambda_next, zeta, e, e_dot, np.eye(6))
    np.testing.assert_allclose(D_warm, D_cold, rtol=0, atol=1e-12 * np.abs(K).max())
    np.testing.assert_allclose(acc_warm, acc_cold, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(D_warm, damping_from_ratio(K, Lambda_next, zeta), atol=1e-9 * 1e3)


def test_null_space_projector() -> None:
    rng = np.random.default_rng(2)
    J = rng.normal(size=(12, 20))
    N = linalg.null_space_projector(J)
    np.testing.assert_allclose(N, np.eye(20) - np.linalg.pinv(J) @ J, atol=1e-12)
    np.testing.assert_allclose(J @ N, 0.0, atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        linalg.null_space_projector(np.vstack([J, J[:1]]))  # rank deficient


def test_kkt_residuals_kernel_matches_the_formula() -> None:
    """Random primal-dual point, with infinite bounds and multipliers of both signs."""
    rng = np.random.default_rng(3)
    n, m_eq, m_in = 12, 4, 9
    qp = QuadraticProgram(
        spd(rng, n),
        rng.normal(size=n),
        rng.normal(size=(m_eq, n)),
        rng.normal(size=m_eq),
        rng.normal(size=(m_in, n)),
        np.r_[-np.inf, -np.inf, -rng.random(m_in - 2)],
        np.r_[np.inf, rng.random(m_in - 1)],
    )
    x, y, z = rng.normal(size=n), rng.normal(size=m_eq), rng.normal(size=m_in)
    z[0], z[1] = 0.0, -1.0  # l = -inf under a negative multiplier adds nothing
    Cx = qp.C @ x
    z_up, z_low = np.maximum(z, 0), np.minimum(z, 0)
    fu, fl = np.isfinite(qp.u), np.isfinite(qp.l)
    expected = (
        max(np.abs(qp.A @ x - qp.b).max(), (Cx - qp.u).max(), (qp.l - Cx).max(), 0.0),
        np.abs(qp.H @ x + qp.g + qp.A.T @ y + qp.C.T @ z).max(),
        abs(x @ qp.H @ x + qp.g @ x + qp.b @ y + qp.u[fu] @ z_up[fu] + qp.l[fl] @ z_low[fl]),
    )
    got = kkt_residuals_kernel(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u, x, y, z)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    np.testing.assert_allclose(kkt_residuals(qp, x, y, z), expected, rtol=1e-12)
    x[3] = np.nan
    assert np.isnan(kkt_residuals_kernel(qp.H, qp.g, qp.A, qp.b, qp.C, qp.l, qp.u, x, y, z)).all()


def test_contact_terms_match_pinocchio_algebra() -> None:
    import pinocchio as pin

    rng = np.random.default_rng(4)
    M_rel, T_oc = pin.SE3.Random(), pin.SE3.Random()
    Ad_inv, Ad_co = M_rel.toActionMatrixInverse(), T_oc.toActionMatrixInverse()
    J_contact, J_pad = rng.normal(size=(6, 20)), rng.normal(size=(6, 20))
    v_pad, a_pad, v_obj = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
    J, velocity, drift = np.empty((6, 20)), np.empty(6), np.empty(6)
    terms.contact_terms(Ad_inv, Ad_co, J_contact, J_pad, v_pad, a_pad, v_obj, J, velocity, drift)
    v_p = Ad_inv @ v_pad
    nu = Ad_co @ v_obj - v_p
    np.testing.assert_allclose(J, J_contact - Ad_inv @ J_pad, rtol=1e-14)
    np.testing.assert_allclose(velocity, nu, rtol=1e-14)
    expected = pin.Motion(nu).cross(pin.Motion(v_p)).vector - Ad_inv @ a_pad
    np.testing.assert_allclose(drift, expected, rtol=1e-12, atol=1e-12)


def test_bound_scale() -> None:
    b, l, u = np.array([1.0, -3.0]), np.array([-np.inf, -7.0]), np.array([np.inf, 2.0])
    assert bound_scale(b, l, u) == 7.0
    assert bound_scale(np.zeros(0), np.full(2, -np.inf), np.full(2, np.inf)) == 0.0


def test_all_finite() -> None:
    q, v = np.zeros(7), np.ones(6)
    assert linalg.all_finite(q, v)
    for bad in (np.nan, np.inf, -np.inf):
        v[2] = bad
        assert not linalg.all_finite(q, v) and not linalg.all_finite(v, q)


def test_dynamics_rows() -> None:
    rng = np.random.default_rng(6)
    M, h, J = rng.normal(size=(20, 20)), rng.normal(size=20), rng.normal(size=(12, 20))
    rows = np.array([3, 0, 19])
    out, offset = np.full((4, 32), 7.0), np.full(4, 7.0)
    formulation.dynamics_rows(M, h, J, rows, -1.0, out, offset)
    np.testing.assert_array_equal(out[:3, :20], M[rows])
    np.testing.assert_array_equal(out[:3, 20:], -J[:, rows].T)
    np.testing.assert_array_equal(offset[:3], -h[rows])
    np.testing.assert_array_equal(out[3], 7.0)  # rows past len(rows) untouched


WARM_UP_PROBE = """
import json, sys
import wbc.jit
from wbc.loop import simulate
from wbc.scenario import load_scenario

scenario = load_scenario(sys.argv[1])()  # imports the modules of its tasks and constraints
wbc.jit.warm_up()
# every kernel of every wbc module loaded by now
names = [(m, n) for key, m in list(sys.modules.items()) if key.startswith("wbc") and m
         for n in dir(m) if hasattr(getattr(m, n), "signatures")]
def signatures():
    return {f"{m.__name__}.{n}": [str(s) for s in getattr(m, n).signatures] for m, n in names}
def new(before, after):
    return {n: after[n] for n in after if after[n] != before[n]}
warmed, registered = signatures(), list(wbc.jit._warm_ups)
world, state, controller = scenario.setup(solver="proxsuite", seed=0)
monitor = scenario.monitor(world, state, controller)  # fed by the pads' F/T, as in a run
built = signatures()
simulate(world, state, controller, duration=0.05, on_tick=scenario.on_tick,
         record=scenario.record, object_state=scenario.object_state, monitor=monitor)
# the modules whose warm-ups the setup's objects registered (wbc.jit.used)
joined = sorted({f.__module__ for f in wbc.jit._warm_ups if f not in registered})
print(json.dumps({"setup": new(warmed, built), "cycles": new(built, signatures()),
                  "joined": joined}))
"""


@pytest.mark.parametrize("scenario", ["lift", "reach", "pick_place"])
def test_warm_up_covers_every_argument_type_of_the_control_cycle(scenario: str) -> None:
    """After construction no cycle loads or compiles a kernel (tens of ms each), the
    grasp monitor's included; nor does building a two-pad setup (lift,
    pick-and-place): the warm-ups give its argument types (so the first run on a
    machine compiles them on both cores, :func:`wbc.jit.warm_up`), but for the
    kernels of objects that only some stacks have (pick-and-place's frame pose
    tasks), which their constructors load (:func:`wbc.jit.used`). A one-pad
    robot's State compiles its terms when it is built (reach).

    In a fresh interpreter (in this one, earlier tests have loaded them all), run
    twice: on an empty cache the first run compiles what the setup loads, and
    with it the kernels those call, which then show new signatures too.
    """
    import json
    import subprocess
    import sys

    for _ in range(2):
        out = subprocess.run(
            [sys.executable, "-c", WARM_UP_PROBE, scenario],
            capture_output=True,
            text=True,
            check=True,
        )
    compiled = json.loads(out.stdout.strip().splitlines()[-1])
    assert compiled["cycles"] == {}
    loaded = {name.rsplit(".", 1)[0] for name in compiled["setup"]}
    if scenario == "reach":  # one pad: its State compiles the terms for one (documented)
        kernels = {name.rsplit(".", 1)[1] for name in compiled["setup"]}
        assert kernels - {"state_terms", "frame_poses", "pad_pose"} == set()
        assert loaded <= {"wbc.state", "wbc.terms", *compiled["joined"]}
    elif scenario == "lift":
        assert compiled == {"setup": {}, "cycles": {}, "joined": []}
    else:
        assert compiled["joined"] == ["wbc.tasks.frame_pose"]
        assert loaded <= set(compiled["joined"])


def test_the_osqp_kernel_is_warmed_up_by_an_osqp_solver_alone() -> None:
    """``sparse_values`` is not compiled or loaded by a warm-up of a stack without
    OSQP; an :class:`~wbc.solvers.OSQPSolver` built after that warm-up loads it at
    once (:func:`wbc.jit.used`), before its first solve. In a fresh interpreter."""
    from fresh_process import output_of

    out = output_of(
        "import wbc.jit, wbc.solvers.osqp_ as o; wbc.jit.warm_up(); "
        "before = len(o.sparse_values.signatures); o.OSQPSolver(); "
        "print(before, len(o.sparse_values.signatures))"
    )
    assert out.splitlines()[-1] == "0 1"


def test_clip_torques() -> None:
    limit = np.array([1.0, 2.0, 3.0])
    out = np.empty(3)
    finite, excess = controller.clip_torques(np.array([0.5, -2.5, 3.0]), limit, out)
    assert finite and excess == pytest.approx(0.5)
    np.testing.assert_array_equal(out, [0.5, -2.0, 3.0])
    finite, excess = controller.clip_torques(np.array([0.1, 0.2, 0.3]), limit, out)
    assert finite and excess == pytest.approx(-0.9)
    finite, _ = controller.clip_torques(np.array([0.0, np.nan, 0.0]), limit, out)
    assert not finite


@pytest.mark.parametrize(
    "angle", [0.0, 1e-9, 1e-6, 5e-4, 1e-3, 2e-3, 0.3, 1.5, 3.0, 3.1, np.pi - 1e-6, np.pi]
)
def test_log3_matches_pinocchio(angle: float) -> None:
    """Small angles (Taylor branch), generic ones and the near-π branch."""
    import pinocchio as pin

    rng = np.random.default_rng(int(angle * 1e6) % 2**32)
    for _ in range(20):
        axis = rng.normal(size=3)
        R = pin.exp3(angle * axis / np.linalg.norm(axis))
        out = np.empty(3)
        se3.log3(R, out)
        np.testing.assert_allclose(pin.exp3(out), R, rtol=0, atol=1e-14)
        assert np.linalg.norm(out) <= np.pi + 1e-12
        if angle < np.pi - 1e-3:  # at π, ω and −ω are the same rotation
            # the log's conditioning: dω/dR grows like θ / sin θ toward π
            tol = 1e-14 * (1.0 + angle / max(np.sin(angle), 1e-3))
            np.testing.assert_allclose(out, pin.log3(R), rtol=0, atol=tol)


def test_pose_error_kernel_matches_the_definition() -> None:
    import pinocchio as pin

    rng = np.random.default_rng(8)
    for _ in range(10):
        T, T_d = (pin.exp6(pin.Motion(rng.normal(size=6))) for _ in range(2))
        out = np.empty(6)
        se3.pose_error(T.homogeneous, T_d.homogeneous, out)
        np.testing.assert_allclose(out[:3], T.translation - T_d.translation, atol=1e-15)
        np.testing.assert_allclose(out[3:], pin.log3(T.rotation @ T_d.rotation.T), atol=1e-13)


@pytest.mark.parametrize("angle", [0.0, 1e-4, 0.3, 2.5])
def test_pose_error_pullback_is_the_transpose_of_the_error_rate(angle: float) -> None:
    """``outᵀ ν = yᵀ ė`` with ``ė`` from central differences of :func:`se3.pose_error`
    along ``ṗ`` and a left rotation ``ω`` (world frame), the reference fixed."""
    import pinocchio as pin

    rng = np.random.default_rng(int(angle * 1e4) + 5)
    h = 1e-6
    for _ in range(10):
        axis = rng.normal(size=3)
        R_d = pin.exp3(rng.normal(size=3))
        T = np.eye(4)
        T[:3, :3] = pin.exp3(angle * axis / np.linalg.norm(axis)) @ R_d
        T[:3, 3] = rng.normal(size=3)
        T_d = np.eye(4)
        T_d[:3, :3], T_d[:3, 3] = R_d, rng.normal(size=3)
        nu, y = rng.normal(size=6), rng.normal(size=6)
        errors = []
        for sign in (1.0, -1.0):
            moved = T.copy()
            moved[:3, :3] = pin.exp3(sign * h * nu[3:]) @ T[:3, :3]
            moved[:3, 3] += sign * h * nu[:3]
            out = np.empty(6)
            se3.pose_error(moved, T_d, out)
            errors.append(out)
        e_dot = (errors[0] - errors[1]) / (2 * h)
        e, pulled = np.empty(6), np.empty(6)
        se3.pose_error(T, T_d, e)
        se3.pose_error_pullback(e, y, pulled)
        # central differences: O(h²) truncation, O(ε/h) round-off of the errors
        assert pulled @ nu == pytest.approx(y @ e_dot, rel=0, abs=1e-8 * np.abs(y).sum())
        np.testing.assert_array_equal(pulled[:3], y[:3])


def exp_series(xi: np.ndarray) -> np.ndarray:
    """``exp`` of the 4×4 twist matrix by its power series in extended precision."""
    X = np.zeros((4, 4), dtype=np.longdouble)
    w = xi[3:]
    X[0, 1], X[0, 2], X[1, 2] = -w[2], w[1], -w[0]
    X[1, 0], X[2, 0], X[2, 1] = w[2], -w[1], w[0]
    X[:3, 3] = xi[:3]
    E, term = np.eye(4, dtype=np.longdouble), np.eye(4, dtype=np.longdouble)
    for k in range(1, 40):
        term = term @ X / k
        E = E + term
    return E.astype(float)


@pytest.mark.parametrize("angle", [0.0, 1e-7, 5e-4, 2e-3, 0.3, 2.0, 3.0])
def test_se3_log_exp_and_interpolation_match_pinocchio(angle: float) -> None:
    import pinocchio as pin

    rng = np.random.default_rng(int(angle * 1e7) % 2**32)
    for _ in range(10):
        axis = rng.normal(size=3)
        w = angle * axis / np.linalg.norm(axis)
        xi = np.concatenate([rng.normal(size=3), w])
        T = np.empty((4, 4))
        se3.se3_exp(xi, T)
        np.testing.assert_allclose(T, exp_series(xi), rtol=0, atol=2e-14)
        # Pinocchio's closed forms lose ~1e-13 to cancellation near 1e-3 rad
        np.testing.assert_allclose(T, pin.exp6(pin.Motion(xi)).homogeneous, rtol=0, atol=1e-12)
        out = np.empty(6)
        se3.se3_log(T, out)
        np.testing.assert_allclose(out, pin.log6(pin.SE3(T)).vector, rtol=0, atol=1e-10)
        np.testing.assert_allclose(out, xi, rtol=0, atol=1e-12)
        T0 = pin.exp6(pin.Motion(rng.normal(size=6)))
        T1 = T0 * pin.SE3(T)
        for f in (0.0, 0.25, 1.0):
            mid = np.empty((4, 4))
            se3.se3_interpolate(T0.homogeneous, T1.homogeneous, f, mid)
            expected = T0 * pin.exp6(f * pin.log6(T0.actInv(T1)))
            np.testing.assert_allclose(mid, expected.homogeneous, rtol=0, atol=1e-12)


def test_se3_is_approx_matches_pinocchio() -> None:
    import pinocchio as pin

    T = pin.exp6(pin.Motion(np.array([0.3, -0.2, 0.5, 0.1, 0.2, -0.3])))
    origin = pin.SE3.Identity()
    for other, prec in [
        (T, 1e-12),
        (T * pin.exp6(pin.Motion(np.full(6, 1e-13))), 1e-12),
        (T * pin.exp6(pin.Motion(np.full(6, 1e-9))), 1e-12),
        (T * pin.exp6(pin.Motion(np.full(6, 1e-9))), 1e-6),
        (origin, 1e-12),
    ]:
        assert se3.se3_is_approx(T.homogeneous, other.homogeneous, prec) == T.isApprox(other, prec)
    assert se3.se3_is_approx(origin.homogeneous, origin.homogeneous, 1e-12)


def test_gate_energy_grants_what_the_tank_holds_above_its_floor() -> None:
    books = tank.new_books(level=1.0, floor=0.1, margin=0.01)
    assert tank.gate_energy(books, -1.0) == 1.0 and tank.gate_energy(books, 0.0) == 1.0
    assert tank.gate_energy(books, 0.5) == 1.0
    assert books[0]["granted"] == 0.5
    # 1.0 − 0.5 − 0.1 − 2·0.01 = 0.38 left
    assert tank.gate_energy(books, 0.76) == pytest.approx(0.5)
    assert books[0]["granted"] == pytest.approx(0.88)
    assert tank.gate_energy(books, 1.0) == 0.0


def test_posture_kernel_adds_the_projected_objective() -> None:
    rng = np.random.default_rng(9)
    nv, na = 20, 14
    J = rng.normal(size=(12, nv))
    q, v = rng.normal(size=nv + 1), rng.normal(size=nv)
    q_index = np.arange(1, na + 1, dtype=np.int64)
    v_index = np.arange(na, dtype=np.int64)
    target, stiffness = rng.normal(size=na), rng.uniform(1.0, 50.0, size=na)
    zeta, w = 0.7, 0.3
    H, g = spd(rng, nv), rng.normal(size=nv)
    H0, g0 = H.copy(), g.copy()
    posture.posture(J, q, v, q_index, v_index, target, stiffness, zeta, w, H, g)
    N = np.eye(nv) - np.linalg.pinv(J) @ J
    qdd = np.zeros(nv)
    qdd[v_index] = -stiffness * (q[q_index] - target) - 2 * zeta * np.sqrt(stiffness) * v[v_index]
    # ½ w ‖N q̈ − N q̈_des‖²: H += w NᵀN, g −= w NᵀN q̈_des
    np.testing.assert_allclose(H, H0 + w * N.T @ N, atol=1e-12)
    np.testing.assert_allclose(g, g0 - w * N.T @ N @ qdd, atol=1e-10)


@pytest.mark.parametrize("seed", range(5))
def test_symmetric_eigen_matches_lapack(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    for n, scale in [(6, 1.0), (6, 1e4), (3, 1e-3), (1, 2.0)]:
        X = rng.normal(size=(n, n)) * scale
        A = X + X.T
        w, V = linalg.symmetric_eigen(A)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(A), rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(V.T @ V, np.eye(n), rtol=0, atol=1e-14)
        np.testing.assert_allclose(V @ np.diag(w) @ V.T, A, rtol=0, atol=1e-13 * scale)
    # repeated eigenvalues (an isotropic stiffness in an isotropic inertia)
    w, V = linalg.symmetric_eigen(np.diag([5.0, 5.0, 5.0, 1.0, 1.0, 1.0]))
    np.testing.assert_array_equal(np.sort(w), [1.0, 1.0, 1.0, 5.0, 5.0, 5.0])


@pytest.mark.parametrize("seed", range(3))
def test_symmetric_eigen_from_a_guess(seed: int) -> None:
    """From the eigenvectors of a nearby matrix, a rough guess, or a guess that
    lost orthonormality: the same decomposition as from scratch."""
    rng = np.random.default_rng(200 + seed)
    X = rng.normal(size=(6, 6))
    A = X + X.T
    _, V_near = linalg.symmetric_eigen(A + 1e-4 * (X @ X.T))
    Q, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    for guess in (V_near, Q, V_near + 1e-6 * rng.normal(size=(6, 6))):
        V = guess.copy()
        w = linalg.symmetric_eigen_from(A, V)
        np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(A), rtol=0, atol=1e-13)
        np.testing.assert_allclose(V.T @ V, np.eye(6), rtol=0, atol=1e-14)
        np.testing.assert_allclose(V @ np.diag(w) @ V.T, A, rtol=0, atol=1e-13)


def test_sparse_values_gather_in_csc_order_and_flag_entries_outside_the_pattern() -> None:
    rng = np.random.default_rng(7)
    n, m_eq, m_in = 6, 2, 4
    H = spd(rng, n)
    A, C = rng.normal(size=(m_eq, n)), rng.normal(size=(m_in, n))
    A[0, 1] = C[2, 3] = 0.0
    b, lo, up = rng.normal(size=m_eq), -rng.random(m_in), rng.random(m_in)
    P_mask = np.triu(np.ones((n, n), dtype=bool))
    AC_mask = np.vstack([A, C]) != 0.0
    Px, Ax = np.empty(P_mask.sum()), np.empty(AC_mask.sum())
    l, u = np.empty(m_eq + m_in), np.empty(m_eq + m_in)

    def gather() -> int:
        return sparse_values(H, A, C, b, lo, up, P_mask, AC_mask, Px, Ax, l, u, 1e30)

    assert gather() == WRITTEN
    # CSC: column by column, rows ascending (what scipy stores for the same pattern)
    np.testing.assert_array_equal(Px, np.triu(H).T[P_mask.T])
    np.testing.assert_array_equal(Ax, np.vstack([A, C]).T[AC_mask.T])
    np.testing.assert_array_equal(l, np.concatenate([b, lo]))
    np.testing.assert_array_equal(u, np.concatenate([b, up]))
    lo[0], up[1], up[2] = -np.inf, np.inf, np.nan  # clipped to ±1e30; NaN stays
    assert gather() == WRITTEN
    assert l[m_eq] == -1e30 and u[m_eq + 1] == 1e30 and np.isnan(u[m_eq + 2])
    lo[0] = up[0] + 1e-12  # l > u: OSQP would refuse it
    assert gather() == REFUSED
    lo[0] = -np.inf
    for M, k in ((H, (2, 4)), (A, (1, 0)), (C, (3, 5))):  # a stored entry not finite
        for value in (np.nan, np.inf):
            saved, M[k] = M[k], value
            assert gather() == REFUSED
            M[k] = saved
    assert gather() == WRITTEN
    C[2, 3] = 1e-12  # any nonzero outside the pattern
    assert gather() == OUTSIDE
    C[2, 3] = 0.0
    H[0, 5] = H[5, 0] = 0.5
    P_mask[0, 5] = False
    assert gather() == OUTSIDE


def test_largest_ratio() -> None:
    tau, limit = np.array([3.0, -12.0, 0.5]), np.array([10.0, 20.0, 1.0])
    assert linalg.largest_ratio(tau, limit) == pytest.approx(np.max(np.abs(tau) / limit))
    assert linalg.largest_ratio(np.zeros(0), np.zeros(0)) == -np.inf


def test_the_first_warm_up_splits_the_compile_work_about_evenly() -> None:
    """On a fresh cache a second process compiles about half of the kernels:
    the shares differ by at most the largest single module's cost."""
    from wbc import jit

    def warm_up_of(module: str):
        def function() -> None:
            pass

        function.__module__ = module
        return function

    pending = [warm_up_of(m) for m in [*jit.COMPILE_COST, "wbc.tank", "wbc.se3", "wbc.formulation"]]
    here, there = jit._split(pending)
    assert sorted(map(id, here + there)) == sorted(map(id, pending))  # each once
    cost = lambda share: sum(jit.COMPILE_COST.get(f.__module__, 0.3) for f in share)  # noqa: E731
    assert abs(cost(here) - cost(there)) <= max(jit.COMPILE_COST.values())
    assert here and there
