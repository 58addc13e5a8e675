"""wbc against a peer controller (TSID, PlaCo) on the same lift, rounds alternating.

The peers run in virtual environments of their own, built from PyPI by
``benchmarks/peers/setup.sh`` in a checkout (TSID has no binary wheel, PlaCo
pins another Pinocchio); ``benchmarks/peers/run.py`` starts them. So this
works from a checkout only, and says so otherwise.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..exceptions import ConfigurationError
from ..loop import simulate
from ..scenario import load_scenario
from .timing import (
    DEFAULT_SOLVER,
    Progress,
    make_bench_solver,
    make_target,
    qp_dims,
    time_compute_all_terms,
    time_stats,
)

TARGET_PEER_MEDIAN = 0.5

TARGET_PEER_P99 = 0.7

#: Rounds of a peer comparison (``wbc bench --peer``), alternating peer and wbc.
PEER_ROUNDS = 3


def _peer_module() -> Any:
    """``benchmarks/peers/run.py`` of the checkout (it is not installed with wbc)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "peers" / "run.py"
    if not path.is_file():
        raise ConfigurationError(
            f"wbc bench --peer needs a checkout of wbc: {path} is missing "
            "(the peer scripts are not installed with the package)"
        )
    spec = importlib.util.spec_from_file_location("wbc_peers_run", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def check_peer(name: str) -> Any:
    """The peers' runner module, once ``name`` is known and built.

    Raises:
        ConfigurationError: Naming the peer and how to build it.
    """
    peers = _peer_module()
    if name not in peers.PEERS:
        raise ConfigurationError(f"unknown peer {name!r}; peers are {sorted(peers.PEERS)}")
    try:
        peers.venv_python(name)
    except peers.PeerError as exc:
        raise ConfigurationError(str(exc)) from None
    return peers


def bench_peer(
    name: str,
    *,
    duration: float,
    rounds: int = PEER_ROUNDS,
    seed: int = 0,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """wbc's ``lift`` cycle against a peer's (``"tsid"`` or ``"placo"``), rounds alternating.

    The peer runs its closed-loop lift in its own virtual environment
    (``benchmarks/peers/``; ``setup.sh`` builds it); wbc runs ``lift`` with
    the default solver in this process. The per-cycle times of every round
    are pooled on each side; the ratios are wbc's over the peer's, each side
    with its own ``computeAllTerms`` of the same run.

    Raises:
        ConfigurationError: If the peer is unknown or not built.
    """
    peers = check_peer(name)
    wbc_cycles: list[np.ndarray] = []
    wbc_cat: list[float] = []
    wbc_qp: dict[str, int] | None = None

    def wbc_round() -> dict[str, Any]:
        nonlocal wbc_qp
        scenario = load_scenario("lift")()
        world, state, controller = scenario.setup(
            solver=make_bench_solver(DEFAULT_SOLVER), seed=seed
        )
        log = simulate(
            world, state, controller, duration=duration, on_tick=scenario.on_tick,
            record=scenario.record,
        )  # fmt: skip
        cycle = log["t_model"] + log["t_after"] + log["t_step"]
        wbc_cycles.append(1e6 * cycle[1:])
        wbc_cat.append(time_compute_all_terms(state.robot.model, state.q, state.v))
        wbc_qp = qp_dims(controller)
        return {}

    say = progress or (lambda line: None)
    rounds_report = peers.alternate(name, wbc_round, rounds=rounds, progress=say, duration=duration)
    peer_runs = [r["peer"] for r in rounds_report["rounds"]]
    peer_cycles = np.concatenate([np.asarray(r["cycle_times_us"][1:]) for r in peer_runs])
    mine = np.concatenate(wbc_cycles)
    stats = {
        "wbc": time_stats(1e-6 * mine),
        "peer": time_stats(1e-6 * peer_cycles),
    }
    return {
        "name": name,
        "contact": peer_runs[0].get("contact"),
        "rounds": rounds,
        "duration": duration,
        "cycle_us": stats,
        "compute_all_terms_us": {
            "wbc": float(np.median(wbc_cat)),
            "peer": float(np.median([r["compute_all_terms_us"] for r in peer_runs])),
        },
        "qp": {"wbc": wbc_qp, "peer": peer_runs[0].get("qp")},
        "peer_physics": peer_runs[-1].get("physics"),
        "ratio_median": stats["wbc"]["median"] / stats["peer"]["median"],
        "ratio_p99": stats["wbc"]["p99"] / stats["peer"]["p99"],
    }


def peer_targets(peer: dict[str, Any]) -> list[dict[str, Any]]:
    """wbc's cycle over the peer's, median and p99."""
    label = peer["name"]
    return [
        make_target(f"wbc / {label}: median", peer["ratio_median"], TARGET_PEER_MEDIAN, "<=", "x"),
        make_target(f"wbc / {label}: p99", peer["ratio_p99"], TARGET_PEER_P99, "<=", "x"),
    ]
