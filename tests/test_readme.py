"""The README keeps its promises: the two commands, the CI test command, and the parameter table
of docs/parameters.md is current."""

import io
import re
from contextlib import redirect_stdout
from pathlib import Path

from pa_drake.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
PARAMETERS = (ROOT / "docs" / "parameters.md").read_text()


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line for line in ci.splitlines() if line.startswith("python3.12 -m venv"))
    assert command in README


def test_ci_lints_formats_and_type_checks_before_the_tests():
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line for line in ci.splitlines() if line.startswith("python3.12 -m venv"))
    steps = [s.strip() for s in command.split("&&")]
    checks = [
        ".venv/bin/ruff check .",
        ".venv/bin/ruff format --check .",
        ".venv/bin/mypy pa_drake",
    ]
    assert all(c in steps for c in checks)
    tests = steps.index(".venv/bin/python -m pytest -q")
    assert all(steps.index(c) < tests for c in checks)
    assert "set -euo pipefail" in ci  # a failed step fails CI


def test_parameter_table_matches_the_code():
    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["params", "--markdown"]) == 0
    rows = [line for line in out.getvalue().splitlines() if line.startswith("| `")]
    assert len(rows) > 40
    missing = [r for r in rows if r not in PARAMETERS]
    assert not missing, (
        "docs/parameters.md is stale; paste `pa-drake params --markdown`:\n"
        + "\n".join(missing[:5])
    )


def test_readme_starts_with_the_two_commands():
    first_block = re.search(r"```bash\n(.*?)```", README, re.S).group(1)
    commands = [line for line in first_block.splitlines() if line and not line.startswith("#")]
    assert len(commands) == 2
    assert "pa-drake run sims/free_space.yaml" in commands[0]
    assert "pytest" in commands[1]


def test_readme_is_short_and_its_links_resolve():
    assert len(README.splitlines()) <= 200
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target


def test_docs_links_resolve():
    for page in sorted((ROOT / "docs").glob("*.md")):
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if not target.startswith("http"):
                assert (page.parent / target).exists(), f"{page.name}: {target}"
