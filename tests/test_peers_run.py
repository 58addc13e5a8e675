"""benchmarks/peers/run.py: the stdlib runner of the peer controllers (no peer venv needed)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

RUN = Path(__file__).resolve().parents[1] / "benchmarks" / "peers" / "run.py"


@pytest.fixture(scope="module")
def run():
    spec = importlib.util.spec_from_file_location("peers_run", RUN)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules["peers_run"] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(("name", "display"), [("tsid", "TSID"), ("placo", "PlaCo")])
def test_missing_venv_says_how_to_build(run, tmp_path, name, display):
    with pytest.raises(
        run.PeerNotBuilt, match=rf"^{display} peer not built: run benchmarks/peers/setup.sh"
    ):
        run.run_peer(name, duration=0.1, venvs=tmp_path)


def test_unknown_peer_and_contact(run, tmp_path):
    with pytest.raises(run.PeerError, match="unknown peer"):
        run.run_peer("drake", venvs=tmp_path)
    with pytest.raises(run.PeerError, match="contact model"):
        run.run_peer("tsid", contact="glue", venvs=tmp_path)


def _fake_venv(tmp_path: Path, name: str, body: str) -> Path:
    """A 'venv' whose python is a script standing in for the peer."""
    bin_dir = tmp_path / name / "bin"
    bin_dir.mkdir(parents=True)
    python = bin_dir / "python"
    python.write_text(f"#!{sys.executable}\nimport sys, json\n{body}\n")
    python.chmod(0o755)
    return tmp_path


def test_runs_the_script_and_parses_its_json(run, tmp_path):
    report = {"peer": "tsid", "cycle_us": {"median": 1.0, "p99": 2.0}}
    venvs = _fake_venv(
        tmp_path,
        "tsid",
        "args = sys.argv[1:]\n"
        "assert args[0].endswith('tsid_grasp.py'), args\n"
        "out = args[args.index('--json') + 1]\n"
        f"r = {report!r}; r['argv'] = args[3:]\n"
        "open(out, 'w').write(json.dumps(r))",
    )
    got = run.run_peer("tsid", duration=0.5, venvs=venvs)
    assert got["cycle_us"] == report["cycle_us"]
    assert got["argv"] == ["--duration", "0.5"]

    calls = []
    rounds = run.alternate(
        "tsid", lambda: calls.append(1) or {"side": "wbc"}, rounds=2, venvs=venvs, cycles=5
    )
    assert len(calls) == 2
    assert [r["wbc"]["side"] for r in rounds["rounds"]] == ["wbc", "wbc"]
    assert rounds["peer_cycle_median_us"] == [1.0, 1.0]


def test_a_failing_peer_reports_its_stderr(run, tmp_path):
    venvs = _fake_venv(tmp_path, "placo", "print('no placo here', file=sys.stderr); sys.exit(3)")
    with pytest.raises(run.PeerError, match=r"(?s)PlaCo peer failed \(exit 3\).*no placo here"):
        run.run_peer("placo", venvs=venvs)


def test_json_path_is_checked_before_a_run_and_written_whole(run, tmp_path, capsys):
    """``--json`` names a file in an existing folder (checked when the arguments are
    parsed, before the peer runs), and the report is written whole or not at all."""
    for bad, why in ((tmp_path / "no" / "r.json", "does not exist"), (tmp_path, "is a folder")):
        with pytest.raises(SystemExit) as exit_info:
            run.main(["tsid", "--venvs", str(tmp_path), "--json", str(bad)])
        assert exit_info.value.code == 2
        assert why in capsys.readouterr().err
    target = tmp_path / "r.json"
    run.write_json(target, {"cycle_us": [1.0, 2.0]})
    assert target.read_text() == '{\n "cycle_us": [\n  1.0,\n  2.0\n ]\n}'
    plain = tmp_path / "plain"
    plain.write_text("")  # the mode a new file gets here
    assert target.stat().st_mode & 0o7777 == plain.stat().st_mode & 0o7777
    plain.unlink()
    with pytest.raises(TypeError):
        run.write_json(target, {"bad": object()})  # not JSON: the old file stays
    assert '"cycle_us"' in target.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left
