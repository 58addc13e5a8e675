"""Run a peer controller (TSID, PlaCo) in its own virtual environment; alternate with wbc.

Pure standard library, so wbc (``wbc bench --peer tsid|placo``) can import it
without the peers' packages::

    from benchmarks.peers.run import run_peer, alternate   # or by path
    report = run_peer("tsid", duration=2.5)                 # the peer's JSON, parsed
    rounds = alternate("placo", wbc_round, rounds=3, duration=2.5)

``run_peer`` starts ``VENV/bin/python PEER_grasp.py --json TMP ...`` with
:func:`subprocess.run` and returns the parsed JSON (keys: ``cycle_us`` with
``median``/``p90``/``p99``/``max``/``mean``/``first`` in µs over the warm
cycles, ``cycle_times_us`` every cycle, ``compute_all_terms_us``, ``qp``
``{n, n_eq, n_in}``, ``physics`` ``{box_height_change_m, in_hands, ...}``,
``contact``, versions, ``machine``). The venvs are those that ``setup.sh``
builds, in ``benchmarks/peers/.venvs`` unless ``venvs=`` (or the environment
variable ``WBC_PEER_VENVS``) says otherwise.

Command line::

    python benchmarks/peers/run.py tsid [--duration S | --cycles N] [--contact MODE]
        [--venvs DIR] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
DEFAULT_VENVS = HERE / ".venvs"
SETUP = "benchmarks/peers/setup.sh"

#: peer name -> (display name, script, contact models, first is the default)
PEERS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "tsid": ("TSID", "tsid_grasp.py", ("6d", "two-frame")),
    "placo": ("PlaCo", "placo_grasp.py", ("planar", "relative")),
}


def output_path(text: str) -> Path:
    """``--json``'s path, checked before any run: its folder exists and it is not one.

    Raises:
        argparse.ArgumentTypeError: Naming the path and what is wrong with it.
    """
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, expected a file path")
    if not path.parent.is_dir():
        raise argparse.ArgumentTypeError(
            f"{text!r}: the folder {str(path.parent)!r} does not exist"
        )
    return path


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """``data`` as JSON into ``path``, whole or not at all: a temporary file beside it,
    then :func:`os.replace`, with the mode of the file it replaces or ``0o666 &
    ~umask`` (as :func:`wbc.io.atomic_write`, which the peers' venvs do not have)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as file:
            json.dump(data, file, indent=1)
        try:
            mode = os.stat(path).st_mode & 0o7777
        except FileNotFoundError:
            mask = os.umask(0)
            os.umask(mask)
            mode = 0o666 & ~mask
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


class PeerError(RuntimeError):
    """A peer could not be run (not built, failed, or gave no result)."""


class PeerNotBuilt(PeerError):
    """The peer's virtual environment is missing."""


def _check_name(name: str) -> tuple[str, str, tuple[str, ...]]:
    try:
        return PEERS[name]
    except KeyError:
        raise PeerError(f"unknown peer {name!r}; peers are {sorted(PEERS)}") from None


def venvs_dir(venvs: str | os.PathLike[str] | None = None) -> Path:
    """The folder of the peers' venvs: ``venvs``, else ``$WBC_PEER_VENVS``, else the default."""
    if venvs is None:
        venvs = os.environ.get("WBC_PEER_VENVS") or DEFAULT_VENVS
    return Path(venvs)


def venv_python(name: str, venvs: str | os.PathLike[str] | None = None) -> Path:
    """The Python of peer ``name``'s venv.

    Raises:
        PeerNotBuilt: If the venv is not there.
    """
    display, _, _ = _check_name(name)
    folder = venvs_dir(venvs) / name
    python = folder / "bin" / "python"
    if not python.exists():
        hint = (
            "" if venvs is None and "WBC_PEER_VENVS" not in os.environ else f" {venvs_dir(venvs)}"
        )
        raise PeerNotBuilt(
            f"{display} peer not built: run {SETUP}{hint} (no virtual environment at {folder})"
        )
    return python


def run_peer(
    name: str,
    *,
    duration: float | None = None,
    cycles: int | None = None,
    venvs: str | os.PathLike[str] | None = None,
    contact: str | None = None,
    lift_height: float | None = None,
    extra_args: Sequence[str] = (),
    timeout: float | None = 1800.0,
    env: dict[str, str] | None = None,
) -> dict[str, Any]:
    """Run peer ``name`` closed loop in its venv and return its JSON report.

    Args:
        name: ``"tsid"`` or ``"placo"``.
        duration: Simulated time [s] (the peer's default, 2.5 s, when neither
            this nor ``cycles`` is given).
        cycles: Number of 1 kHz control cycles instead of ``duration``.
        venvs: Folder of the peers' venvs (see :func:`venvs_dir`).
        contact: The peer's contact model (see ``PEERS``; its default when ``None``).
        lift_height: Lift of the box [m] (the peer's default, 0.05 m).
        extra_args: More command-line arguments for the peer script.
        timeout: Seconds before the run is abandoned.
        env: Environment of the subprocess (default: this one's).

    Raises:
        PeerNotBuilt: If the venv is missing.
        PeerError: If the run fails or writes no valid JSON.
    """
    display, script, contacts = _check_name(name)
    if duration is not None and cycles is not None:
        raise PeerError("give duration or cycles, not both")
    if contact is not None and contact not in contacts:
        raise PeerError(f"{display} contact model must be one of {contacts}, got {contact!r}")
    python = venv_python(name, venvs)
    with tempfile.TemporaryDirectory(prefix=f"wbc-peer-{name}-") as tmp:
        out = Path(tmp) / "result.json"
        cmd = [str(python), str(HERE / script), "--json", str(out)]
        if duration is not None:
            cmd += ["--duration", repr(float(duration))]
        if cycles is not None:
            cmd += ["--cycles", str(int(cycles))]
        if contact is not None:
            cmd += ["--contact", contact]
        if lift_height is not None:
            cmd += ["--lift-height", repr(float(lift_height))]
        cmd += list(extra_args)
        try:
            proc = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, env=env, cwd=str(HERE)
            )
        except subprocess.TimeoutExpired as exc:
            raise PeerError(f"{display} peer did not finish within {timeout} s") from exc
        if proc.returncode != 0:
            tail = "\n".join(proc.stderr.strip().splitlines()[-15:])
            raise PeerError(f"{display} peer failed (exit {proc.returncode}):\n{tail}")
        try:
            report = json.loads(out.read_text())
        except (OSError, ValueError) as exc:
            raise PeerError(f"{display} peer wrote no valid JSON ({exc})") from exc
    report["command"] = [c if c != str(out) else "RESULT.json" for c in cmd]
    return report


def alternate(
    name: str,
    wbc: Callable[[], dict[str, Any]],
    *,
    rounds: int = 3,
    progress: Callable[[str], None] | None = None,
    **peer_kwargs: Any,
) -> dict[str, Any]:
    """Alternate runs ``peer, wbc, peer, wbc, ...`` (``rounds`` of each).

    Alternating spreads the machine's load over both sides. ``wbc`` is called
    with no argument and returns its own report (whatever wbc bench makes of a
    round); ``peer_kwargs`` go to :func:`run_peer`.

    Returns:
        ``{"peer": name, "rounds": [{"peer": report, "wbc": report}, ...],
        "peer_cycle_median_us": [...], "peer_cycle_p99_us": [...]}``; the
        last two list the peer's median and p99 per round (wbc's numbers are
        in its own reports).
    """
    if rounds < 1:
        raise PeerError(f"rounds must be at least 1, got {rounds}")
    out: list[dict[str, Any]] = []
    for k in range(rounds):
        if progress:
            progress(f"round {k + 1}/{rounds}: {name}")
        peer = run_peer(name, **peer_kwargs)
        if progress:
            progress(f"round {k + 1}/{rounds}: wbc")
        out.append({"peer": peer, "wbc": wbc()})
    med = [r["peer"]["cycle_us"]["median"] for r in out]
    p99 = [r["peer"]["cycle_us"]["p99"] for r in out]
    return {
        "peer": name,
        "rounds": out,
        "peer_cycle_median_us": med,
        "peer_cycle_p99_us": p99,
        "peer_cycle_median_of_medians_us": statistics.median(med),
    }


def summary_line(report: dict[str, Any]) -> str:
    """One line of a peer's report."""
    display = PEERS.get(report.get("peer", ""), (report.get("peer", "?"),))[0]
    t, qp, ph = report["cycle_us"], report["qp"], report["physics"]
    return (
        f"{display} [{report['contact']}]: cycle median {t['median']:.1f} µs, "
        f"p99 {t['p99']:.1f} µs "
        f"({report['cycles']} cycles); computeAllTerms {report['compute_all_terms_us']:.1f} µs; "
        f"QP n={qp['n']} n_eq={qp['n_eq']} n_in={qp['n_in']}; box dz "
        f"{1e3 * ph['box_height_change_m']:.1f} mm of {1e3 * ph['box_height_target_m']:.1f}, "
        f"in hands: {ph['in_hands']}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="run a peer controller in its venv")
    p.add_argument("peer", choices=sorted(PEERS))
    g = p.add_mutually_exclusive_group()
    g.add_argument("--duration", type=float)
    g.add_argument("--cycles", type=int)
    p.add_argument("--contact")
    p.add_argument("--venvs", help=f"folder of the venvs (default {DEFAULT_VENVS})")
    p.add_argument("--rounds", type=int, default=1, help="runs of the peer (default 1)")
    p.add_argument("--json", type=output_path, help="write the report(s) here")
    args = p.parse_args(argv)
    reports = []
    try:
        for _ in range(args.rounds):
            r = run_peer(
                args.peer,
                duration=args.duration,
                cycles=args.cycles,
                venvs=args.venvs,
                contact=args.contact,
            )
            print(summary_line(r))
            reports.append(r)
    except PeerError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        write_json(args.json, reports[0] if len(reports) == 1 else reports)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
