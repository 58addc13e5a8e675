"""The README stays a short page for users; ``benchmarks/write_docs.py`` writes the
benchmark page and the README's table."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from benchmark_scripts import load_script

ROOT = Path(__file__).resolve().parents[1]


#: The README table's markers (``benchmarks/markdown_page.py``).
md = load_script("markdown_page")


def test_table_is_replaced_between_the_markers_only() -> None:
    text = f"intro\n{md.START}\nold table\n{md.END}\nafter\n"
    assert md.replace_between_markers(text, "new") == f"intro\n{md.START}\nnew\n{md.END}\nafter\n"
    with pytest.raises(ValueError, match="expected one"):
        md.replace_between_markers("no markers", "new")
    with pytest.raises(ValueError, match="comes before"):
        md.replace_between_markers(f"{md.END}\n{md.START}\n", "new")


def test_write_atomic_leaves_no_temporary_file(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "page.md"
    md.write_atomic(target, "one\n")
    md.write_atomic(target, "two\n")
    assert target.read_text() == "two\n"
    assert [p.name for p in target.parent.iterdir()] == ["page.md"]


def test_write_docs_writes_the_page_and_the_readme_table(tmp_path: Path) -> None:
    """A tiny run (0.05 s per run, lift only) writes every table; timings are not judged."""
    readme = tmp_path / "README.md"
    readme.write_text(f"# wbc\n\n{md.START}\nstale table\n{md.END}\n\n## Limitations\n")
    out = subprocess.run(
        [
            sys.executable,
            "benchmarks/write_docs.py",
            "--duration",
            "0.05",
            "--real-time-duration",
            "0",
            "--compare-duration",
            "0.05",
            "--scenarios",
            "lift",
            "--solvers",
            "default",
            "osqp",
            "--out-dir",
            str(tmp_path / "docs"),
            "--readme",
            str(readme),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    head = "| controller | problem | cycle median | cycle p99 | computeAllTerms |"
    assert head in out
    assert "| wbc (default) | lift, QP 32/18/" in out and "| wbc, OSQP alone | lift, " in out

    text = readme.read_text()
    assert "stale table" not in text
    assert head in text and "docs/benchmarks.md" in text
    assert text.startswith(f"# wbc\n\n{md.START}\n")
    assert text.endswith(f"{md.END}\n\n## Limitations\n")

    page = (tmp_path / "docs" / "benchmarks.md").read_text()
    for heading in (
        "# Benchmarks",
        "* Machine: ",
        "* Versions: ",
        "## Where the cycle goes (medians)",
        "## Cycle time distribution",
        "## Real-time factor",
        "## Scaling",
        "## Cliffs (default solver)",
        "## Targets (informational)",
        "## Controllers side by side (`wbc compare`)",
        "### lift",
    ):
        assert heading in page, heading
    for row in (
        "| lift | default |",
        "| lift | osqp |",
        "| qp |",
        "| constrained_osc |",
        "| lift + one task in NumPy | ",
    ):
        assert row in page, row
    assert [p.name for p in (tmp_path / "docs").iterdir()] == ["benchmarks.md"]


def _fault_rows(ok: list[bool]) -> list:
    from wbc.tools.faults import FAULTS, FaultRow

    return [
        FaultRow(
            fault=fault.name,
            description="",
            finite=True,
            within_limits=True,
            slip_max=0.1 * i,
            height_error_max=0.2 * i,
            recovered=good,
            reported=good,
            ok=good,
            events=[],
            step_max=1.0 + i,
            step_cpu_max=0.5 + i,
        )
        for i, (fault, good) in enumerate(zip(FAULTS, ok, strict=True))
    ]


def test_write_faults_tables_have_a_row_per_fault_and_mark_the_failures() -> None:
    from wbc.tools.faults import FAULTS

    wf = load_script("write_faults")
    ok = [True] * len(FAULTS)
    ok[1] = False
    results = {"lift": _fault_rows(ok), "push": _fault_rows([True] * len(FAULTS))}
    table = wf.readme_table(results).splitlines()
    rows = [line for line in table[2:] if line.startswith("| ")]
    assert [row.split(" | ")[0][2:] for row in rows] == [f.name for f in FAULTS]
    assert rows[1].count("**no**") == 1 and "**no**" not in rows[0]
    assert (
        f"Rows ok: lift {len(FAULTS) - 1}/{len(FAULTS)}, push {len(FAULTS)}/{len(FAULTS)}"
        in (table[-1])
    )
    page = wf.page(results)
    worst = len(FAULTS) - 1  # the rows' longest steps: 1 + i and 0.5 + i ms
    assert f"{0.5 + worst:.2f} ms of CPU time, {1.0 + worst:.2f} ms of wall time" in page
    assert "\n## lift\n" in page and "\n## push\n" in page


def _run_page_writer(script: str, readme: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, f"benchmarks/{script}.py", "--readme", str(readme)],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )


@pytest.mark.parametrize(
    ("script", "marker"), [("write_docs", "bench:start"), ("write_faults", "faults:start")]
)
def test_page_writers_refuse_a_readme_without_markers(
    tmp_path: Path, script: str, marker: str
) -> None:
    """Checked before minutes of runs: a one-line error, exit status 2, the README as it was."""
    readme = tmp_path / "README.md"
    readme.write_text("# no markers\n")
    run = _run_page_writer(script, readme)
    assert run.returncode == 2
    assert run.stderr.startswith(f"{script}: {readme}: expected one <!-- {marker} -->")
    assert "Traceback" not in run.stderr
    assert readme.read_text() == "# no markers\n"


@pytest.mark.parametrize("script", ["write_docs", "write_faults"])
def test_page_writers_refuse_a_missing_readme_in_one_line(tmp_path: Path, script: str) -> None:
    missing = tmp_path / "README.md"
    run = _run_page_writer(script, missing)
    assert run.returncode == 2
    assert run.stderr.startswith(f"{script}: {missing}: ") and "No such file" in run.stderr
    assert "Traceback" not in run.stderr and not missing.exists()


# ------------------------------------------------------------------ the README

README_MAX_BYTES = 12_000


def _readme() -> str:
    return (ROOT / "README.md").read_text(encoding="utf-8")


def _steps(command: str) -> list[str]:
    """The shell steps of a ``a && b && c`` command line."""
    return [step.strip() for step in command.split("&&")]


def _ci_steps() -> list[str]:
    """What ``.ci/run`` runs after its set-up lines, step by step."""
    steps = []
    for line in (ROOT / ".ci" / "run").read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#") or line.split()[0] in ("set", "cd", "rm"):
            continue
        steps += _steps(line)
    return steps


def _fresh_machine_commands() -> dict[str, str]:
    section = re.search(r"^## Two commands for a fresh machine\n(.*?)^## ", _readme(), re.S | re.M)
    assert section is not None
    blocks = re.findall(r"^(.*?):\n\n```\n(.*?)\n```", section.group(1), re.S | re.M)
    return {intro.strip(): command for intro, command in blocks}


def test_readme_is_at_most_12_kb() -> None:
    size = len((ROOT / "README.md").read_bytes())
    assert size <= README_MAX_BYTES, f"README.md is {size} bytes (at most {README_MAX_BYTES})"


def test_readme_has_exactly_two_fresh_machine_commands() -> None:
    commands = _fresh_machine_commands()
    assert len(commands) == 2, commands
    assert all("\n" not in c for c in commands.values()), commands


def test_readme_test_command_is_what_ci_runs() -> None:
    """The README's test command is ``.ci/run`` without its constraints file."""
    (command,) = [c for intro, c in _fresh_machine_commands().items() if "tests" in intro]
    ci = [step.replace(" -c .ci/constraints.txt", "") for step in _ci_steps()]
    assert _steps(command) == ci
    assert any(step.startswith("pip install") for step in ci)
    assert ci[-1] == "python -m pytest -q"


def test_readme_main_job_command_sets_up_and_runs_lift() -> None:
    (command,) = [c for intro, c in _fresh_machine_commands().items() if "main job" in intro]
    steps, ci = _steps(command), _ci_steps()
    assert steps[:2] == ci[:2]  # the same virtual environment
    assert steps[2] == "pip install -e ."
    assert steps[3:] == ["wbc run lift"]


def test_readme_has_the_benchmark_markers_once() -> None:
    text = _readme()
    assert text.count(md.START) == 1 and text.count(md.END) == 1
    assert text.index(md.START) < text.index(md.END)


def _scenario_bullets() -> dict[str, str]:
    """The README's scenario list: ``* **NAME**: text`` up to the next bullet."""
    bullets = re.findall(r"^\* \*\*(\w+)\*\*: (.*?)(?=^\S|^\* |\Z)", _readme(), re.M | re.S)
    return {name: text for name, text in bullets}


def test_every_setting_a_scenario_bullet_suggests_is_accepted() -> None:
    """A ``--set K=V`` the README offers beside a scenario builds that scenario
    (its parameters parsed, its pre-run checks passed)."""
    from wbc.scenario import load_scenario

    bullets = _scenario_bullets()
    assert {"lift", "push", "pick_place", "reach"} <= set(bullets), sorted(bullets)
    suggested = [
        (name, key, value)
        for name, text in bullets.items()
        for key, value in re.findall(r"--set (\w+)=(\S+?)`", text)
    ]
    assert suggested  # the list does suggest settings
    for name, key, value in suggested:
        load_scenario(name)(**{key: value})
