"""The README stays in sync with the command and the Makefile."""

from __future__ import annotations

import re
from pathlib import Path

from exo_pin.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
MAKEFILE = (ROOT / "Makefile").read_text()


def test_every_subcommand_is_in_the_readme():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    missing = [
        name
        for name in sub.choices
        if f"exo-pin {name}" not in README and f"make {name}" not in README
    ]
    assert not missing, f"README.md does not mention: {missing}"


def test_every_make_target_the_readme_names_exists():
    targets = set(re.findall(r"^([a-z]+):", MAKEFILE, flags=re.M))
    named = set(re.findall(r"`make ([a-z]+)", README))
    assert named, "README.md names no make target"
    assert named <= targets, f"README.md names missing make targets: {sorted(named - targets)}"


def test_the_two_commands_come_first():
    first_block = README.split("```")[1]
    assert "make test" in first_block and "make torques" in first_block


def test_ci_runs_the_readme_test_command():
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_ci_checks_the_wheel():
    run = (ROOT / ".ci" / "run").read_text()
    wheel = (ROOT / ".ci" / "wheel").read_text()
    assert ".ci/wheel" in run
    assert "check_wheel.py" in wheel and 'exo-pin" torques' in wheel and 'exo-pin" gait' in wheel
