"""The README's command table and its claims about flags agree with ``biped --help``."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from compare.cli import build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def _commands() -> dict[str, set[str]]:
    """Each ``biped`` command and its option strings, as the parser defines them."""
    parser = build_parser()
    (subparsers,) = [action for action in parser._actions
                     if isinstance(action, argparse._SubParsersAction)]
    return {name: {flag for action in sub._actions for flag in action.option_strings}
            for name, sub in subparsers.choices.items()}


def _table() -> dict[str, set[str]]:
    """The README's command table: each row's command and the flags it claims."""
    rows = re.findall(r"^\| `biped (\w+)([^`]*)` \|", README, flags=re.MULTILINE)
    return {name: set(re.findall(r"--[a-z][a-z-]*", usage)) for name, usage in rows}


def test_every_command_is_in_the_table():
    assert set(_table()) == set(_commands())


def test_no_flag_is_claimed_that_a_command_lacks():
    commands = _commands()
    for name, flags in _table().items():
        assert flags <= commands[name], (name, flags - commands[name])


def test_the_shared_flags_are_where_the_readme_says():
    commands = _commands()
    claim = re.search(r"^((?:`\w+`, )+`\w+`) also take (.*?) to change", README,
                      flags=re.MULTILINE | re.DOTALL)
    assert claim, "the README's sentence on the shared flags"
    names = re.findall(r"`(\w+)`", claim.group(1))
    flags = set(re.findall(r"--[a-z][a-z-]*", claim.group(2)))
    assert len(names) >= 2 and len(flags) >= 3
    for name in names:
        assert flags <= commands[name], (name, flags - commands[name])
    for name in set(commands) - set(names):
        assert not flags & commands[name], (name, "takes a flag the README does not say")
    consistent = re.search(r"these and `(\w+)` take `--consistent`", README)
    assert consistent
    for name in [*names, consistent.group(1)]:
        assert "--consistent" in commands[name], name


def test_the_readme_opens_with_the_two_commands_ci_runs():
    lines = README.splitlines()
    assert len(lines) <= 200
    assert lines[2:6] == ["```bash",
                          "pip install . && biped reproduce --out results.h5 --figures figures",
                          "pip install '.[test]' && pytest",
                          "```"]
    ci = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text(encoding="utf-8")
    assert lines[4] in ci.splitlines()
