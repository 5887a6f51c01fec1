"""The user's pages against the code: every flag of every command on the
reference page and nothing there that no command has, no history outside
CHANGELOG.md, links (and their anchors) that resolve, and each picture with the command that made it."""

import glob
import os
import re

import pytest

from acme_classic.commands import options
from acme_classic.edit import parser as edit_parser
from acme_classic.commands.sweep import parser as sweep_parser

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FORMATS = os.path.join(ROOT, "docs", "FORMATS.md")
PAGES = [os.path.join(ROOT, "README.md"), os.path.join(ROOT, "WALKTHROUGH.md")] + sorted(
    glob.glob(os.path.join(ROOT, "docs", "*.md")))
PARSERS = {"acme-sim": options.sim_parser, "acme-animate": options.animate_parser,
           "acme-export": options.export_parser, "acme-sweep": sweep_parser, "acme-edit": edit_parser}
# Flags the reference names that belong to other programs (pip, pytest, the tools).
OTHERS = {"--update", "--markdown", "--quick"}


def _text(path):
    with open(path, encoding="utf-8") as handle:
        return handle.read()


def _flags(make, long_only=True):
    """Every option string the parser accepts (each spelling of each option: ``--colour-by``
    and ``--color-by``; with ``long_only`` false, ``-o`` too), but ``-h``/``--help``."""
    return {o for a in make()._actions for o in a.option_strings
            if o not in ("-h", "--help") and (o.startswith("--") or not long_only)}


@pytest.mark.parametrize("command", sorted(PARSERS))
def test_every_flag_of_every_command_is_on_the_reference_page(command):
    page = _text(FORMATS)
    section = page[page.index(f"### {command}\n"):]
    section = section[:section.find("\n### ", 1)] if "\n### " in section[1:] else section
    missing = sorted(f for f in _flags(PARSERS[command], long_only=False)
                     if not re.search(r"(?<![\w-])" + re.escape(f) + r"(?![\w-])", section))
    assert not missing, f"docs/FORMATS.md's {command} section does not name {missing}"


def test_every_flag_the_reference_names_exists():
    known = set().union(*(_flags(make) for make in PARSERS.values())) | OTHERS
    named = set(re.findall(r"(?<![\w-])--[a-z][a-z-]*", _text(FORMATS)))
    assert not named - known, f"docs/FORMATS.md names flags no command has: {sorted(named - known)}"


HISTORY = re.compile(r"this round|the round before|last round|\bissues? #?\d+\b|\bissue's\b", re.I)


@pytest.mark.parametrize("path", PAGES, ids=[os.path.relpath(p, ROOT) for p in PAGES])
def test_no_history_outside_the_changelog(path):
    hits = [f"{i}: {line.strip()}" for i, line in enumerate(_text(path).splitlines(), 1) if HISTORY.search(line)]
    assert not hits, f"{os.path.relpath(path, ROOT)} tells history (it belongs in CHANGELOG.md): {hits}"


def anchors(page):
    """The anchors of a page's headings, as GitHub makes them: lower case, punctuation
    but ``-`` and ``_`` dropped, spaces to ``-``."""
    return {re.sub(r"[^\w\- ]", "", line.lstrip("#").strip().lower()).replace(" ", "-")
            for line in _text(page).splitlines() if line.startswith("#")}


def test_anchors_are_githubs():
    assert {"axes-up-and-units", "what---classic-restores-and-what-it-does-not", "--precision-single"} <= (
        anchors(os.path.join(ROOT, "docs", "FORMATS.md")) | anchors(os.path.join(ROOT, "docs", "methods.md"))
        | anchors(os.path.join(ROOT, "docs", "performance.md")))


@pytest.mark.parametrize("path", PAGES, ids=[os.path.relpath(p, ROOT) for p in PAGES])
def test_links_resolve_and_pictures_name_their_command(path):
    text = _text(path)
    lines = text.splitlines()
    here = os.path.dirname(path)
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if re.match(r"[a-z]+:", target):
            continue
        assert os.path.exists(os.path.join(here, target)), f"{os.path.relpath(path, ROOT)} links {target}: missing"
    for target, anchor in re.findall(r"\]\(([^)#\s]*)#([^)\s]+)\)", text):
        page = os.path.join(here, target) if target else path
        if page.endswith(".md") and not re.match(r"[a-z]+:", target):
            assert anchor in anchors(page), f"{os.path.relpath(path, ROOT)} links {target}#{anchor}: no such section"
    for i, line in enumerate(lines):
        if line.lstrip().startswith("!["):
            near = "\n".join(lines[i:i + 4])
            assert re.search(r"python tools/\w+\.py|acme-\w+ ", near), (
                f"{os.path.relpath(path, ROOT)}:{i + 1}: a picture without the command that made it")


def test_the_readme_is_a_front_door():
    text = _text(os.path.join(ROOT, "README.md"))
    assert len(text.splitlines()) <= 150
    blocks = re.findall(r"```console\n(.*?)```", text, re.S)
    assert "acme-sim" in blocks[0] and "acme-animate" in blocks[0] and "pip install" in blocks[0]
    assert "pytest" in blocks[1] and "pip install" in blocks[1]
    scene = re.search(r"```\n(extents .*?)```", text, re.S).group(1)
    assert 10 <= len(scene.strip().splitlines()) <= 17
    with open(os.path.join(ROOT, "input", "first_scene.dat"), encoding="utf-8") as handle:
        assert handle.read().strip() == scene.strip()      # the scene shown is the one shipped


def test_license_and_citation():
    assert "MIT License" in _text(os.path.join(ROOT, "LICENSE"))
    cff = _text(os.path.join(ROOT, "CITATION.cff"))
    assert "cff-version" in cff and "Younkin" in cff and "Modeling the Deformation of Colliding Objects" in cff


def test_the_reference_says_how_far_the_compiled_frames_are_from_the_numpy_ones():
    """The compiled kernels add in another order: their frames differ from the numpy
    path's in the 10th digit (tests/test_engines.py holds both to 1e-9 of the linked
    engine) and are the same to the bit with any thread count (tests/test_determinism.py)."""
    page = _text(FORMATS)
    kernels = page[page.index("* `--kernels compiled|numpy`"):]
    kernels = " ".join(kernels[:kernels.index("\n* ")].split())
    assert "same frames either way" not in kernels.lower()
    assert re.search(r"within 1e-9 of the numpy path's", kernels), kernels
    assert re.search(r"the same to the bit with any `--threads N`", kernels), kernels
