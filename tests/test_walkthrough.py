"""WALKTHROUGH.md can never go stale: every ``$ `` command of its console
blocks runs from the repository root and must print exactly what the page
shows (stderr merged into stdout, as on a terminal)."""

import importlib.util
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
spec = importlib.util.spec_from_file_location("walkthrough", os.path.join(ROOT, "tools", "walkthrough.py"))
walkthrough = importlib.util.module_from_spec(spec)
spec.loader.exec_module(walkthrough)

with open(walkthrough.PAGE, encoding="utf-8") as fh:
    PAGE = fh.read()
COMMANDS = [cmd for _, cmds in walkthrough.page_blocks(PAGE) for cmd in cmds]


def test_the_page_has_a_traced_run_for_every_chapter():
    for chapter in range(2, 7):
        section = PAGE.split(f"## Chapter {chapter}")[1].split("\n## ")[0]
        assert "$ acme-" in section, f"chapter {chapter} has no command"
    traced = " ".join(cmd for cmd, _ in COMMANDS)
    for kind in ("grid", "voxels", "collisions", "timestep", "forces", "chain"):
        assert kind in traced, kind


@pytest.mark.parametrize("command,expected", COMMANDS, ids=[c for c, _ in COMMANDS])
def test_command_prints_what_the_page_shows(command, expected):
    assert walkthrough.run(command) == expected
