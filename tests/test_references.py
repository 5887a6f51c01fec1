"""Every reference resolves: the repository cites only documents it holds
(``docs/FORMATS.md, 'Section'`` names a heading of that page), every path it
names exists, and no module reads another's ``_private`` names.  Markdown
links and their anchors are ``tests/test_docs.py``'s."""

import ast
import functools
import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(ROOT, "acme_classic")
TEXT = (".py", ".md", ".cfg", ".toml", ".txt", ".dat", ".js", ".html", ".css", ".cff", ".yml", ".yaml", "")


def tracked():
    """The repository's tracked files (every file but caches and output, outside git)."""
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        return sorted(out.split())
    except (OSError, subprocess.CalledProcessError):
        found = []
        for folder, dirs, files in os.walk(ROOT):
            dirs[:] = [d for d in dirs if not d.startswith(".") and d not in ("__pycache__", "frames")
                       and not d.endswith(".egg-info")]
            found += [os.path.relpath(os.path.join(folder, f), ROOT) for f in files]
        return sorted(found)


def texts():
    """{path: text} of every tracked text file."""
    out = {}
    for path in tracked():
        if os.path.splitext(path)[1] not in TEXT:
            continue
        try:
            with open(os.path.join(ROOT, path), encoding="utf-8") as handle:
                out[path] = handle.read()
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue
    return out


def where(text, index):
    return text.count("\n", 0, index) + 1


# The project's contract is not in the repository; the pages that hold it now are
# docs/FORMATS.md and docs/methods.md.  (The word is spelt in two halves so that
# this file does not hold it.)
ABSENT = re.compile(r"\b" + "SP" + "EC" + r"\b")


def test_no_document_outside_the_repository_is_cited():
    hits = [f"{path}:{where(text, m.start())}" for path, text in texts().items() for m in ABSENT.finditer(text)]
    assert not hits, f"cites a document the repository does not hold (cite docs/FORMATS.md or docs/methods.md): {hits}"


CITATION = re.compile(r"docs/(\w+\.md), '([^']+)'")


def headings(page):
    with open(os.path.join(ROOT, "docs", page), encoding="utf-8") as handle:
        return {_plain(line.lstrip("#")) for line in handle if line.startswith("#")}


def _plain(words):
    return " ".join(words.replace("`", "").split())


def citations(text):
    """(page, heading, line) of each ``docs/PAGE.md, 'Heading'`` in ``text``, the
    heading read across line breaks (and a comment's ``#``)."""
    joined = re.sub(r"[ \t]*\n[ \t]*(?:#[ \t]*)?", " ", text)
    lines = [where(text, m.start()) for m in re.finditer(r"docs/\w+\.md, '", text)]
    return [(m.group(1), _plain(m.group(2)), line) for m, line in zip(CITATION.finditer(joined), lines)]


def test_citations_read_across_lines():
    text = "see (docs/methods.md, 'What `--classic`\n    # restores') and docs/FORMATS.md, 'stats.csv'."
    assert citations(text) == [("methods.md", "What --classic restores", 1), ("FORMATS.md", "stats.csv", 2)]


def test_each_cited_section_is_a_heading_of_its_page():
    pages = {}
    missing = []
    for path, text in texts().items():
        if path == "tests/test_references.py":             # its examples are examples
            continue
        for page, heading, line in citations(text):
            if not os.path.exists(os.path.join(ROOT, "docs", page)):
                missing.append(f"{path}:{line}: docs/{page} does not exist")
            elif heading not in pages.setdefault(page, headings(page)):
                missing.append(f"{path}:{line}: docs/{page} has no section '{heading}'")
    assert not missing, missing


# A path from the repository's root: a folder of its own, then a name.
ROOTED = re.compile(r"(?<![\w./-])((?:acme_classic|tests|tools|docs|input)/[\w./-]*[\w/])")


def test_every_path_named_exists():
    """In the package, the tools and the pages (the tests name paths that do not
    exist on purpose, and CHANGELOG.md names files as they were)."""
    missing = []
    for path, text in texts().items():
        if path.startswith("tests/") or path == "CHANGELOG.md":
            continue
        for m in ROOTED.finditer(text):
            named = m.group(1).rstrip("./")
            if not os.path.exists(os.path.join(ROOT, named)) and "__pycache__" not in named:
                missing.append(f"{path}:{where(text, m.start())}: {named}")
    assert not missing, f"paths that do not exist: {missing}"


PAGES = ["README.md", "WALKTHROUGH.md"] + sorted(f"docs/{name}" for name in os.listdir(os.path.join(ROOT, "docs"))
                                                 if name.endswith(".md"))
# In a page, a backquoted module or test file: ``sleep.py``, ``engines/base.py``,
# ``tests/test_methods.py::test_name``.
MODULE = re.compile(r"`(?:python )?((?:[\w.]+/)*\w+\.py)(?:::(\w+))?`")


@pytest.mark.parametrize("page", PAGES)
def test_the_modules_a_page_names_exist(page):
    """``forces.py`` or ``engines/linked/forces.py`` is some file of the repository
    (the pages name modules from the package's root, or by their own name), and
    ``tests/test_x.py::name`` a test that file holds."""
    files = tracked()
    with open(os.path.join(ROOT, page), encoding="utf-8") as handle:
        text = handle.read()
    missing = []
    for m in MODULE.finditer(text):
        named, test = m.groups()
        found = [f for f in files if f == named or f.endswith("/" + named)]
        if not found:
            missing.append(f"{page}:{where(text, m.start())}: {named}")
        elif test:
            with open(os.path.join(ROOT, found[0]), encoding="utf-8") as handle:
                if not re.search(rf"^\s*def {test}\(", handle.read(), re.M):
                    missing.append(f"{page}:{where(text, m.start())}: {named} has no {test}")
    assert not missing, missing


# -- private names -------------------------------------------------------------------

def private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def own(node):
    """``self``, ``cls`` or ``super()``: an object's own names."""
    return (isinstance(node, ast.Name) and node.id in ("self", "cls")) or (
        isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "super")


def private_reads(source):
    """(line, what) of each place ``source`` reaches another module's or object's
    ``_private`` name: ``from .model import _fmt_bytes``, ``eng.measure_motion()``,
    ``shape._cache = ...``, ``getattr(shape, "_cache")``.  An object's own
    (``self._x``, ``cls._x``, ``super()._x``) and a module's own are not."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom):
            found += [(node.lineno, f"from {'.' * node.level}{node.module or ''} import {a.name}")
                      for a in node.names if private(a.name)]
        elif isinstance(node, ast.Attribute) and private(node.attr) and not own(node.value):
            found.append((node.lineno, ast.unparse(node)))
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id in ("getattr", "setattr", "hasattr", "delattr") and len(node.args) >= 2
              and isinstance(node.args[1], ast.Constant) and isinstance(node.args[1].value, str)
              and private(node.args[1].value) and not own(node.args[0])):
            found.append((node.lineno, ast.unparse(node)))
    return found


def test_the_walk_finds_private_reads():
    source = """
from .model import _fmt_bytes, check_memory
from . import _helpers
class A:
    def f(self, eng, shape):
        self._mine(); cls_ok = super()._up(); self.__class__
        eng._measure_motion()
        shape._edges = 1
        getattr(shape, "_cache", None)
        getattr(self, "_own", None)
        self.engine._state
"""
    assert sorted(what for _, what in private_reads(source)) == sorted([
        "from .model import _fmt_bytes", "from . import _helpers", "eng._measure_motion", "shape._edges",
        "getattr(shape, '_cache', None)", "self.engine._state"])


# Found in files others are changing (the numpy engine): each to be made public there.
# Until then the strict xfail below holds them; when they are gone it fails: drop them.
PENDING = set()          # (none left)


@functools.lru_cache(maxsize=None)
def package_private_reads():
    out = set()
    for folder, dirs, files in os.walk(PACKAGE):
        dirs[:] = [d for d in dirs if not d.startswith((".", "__"))]
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                with open(path, encoding="utf-8") as handle:
                    out |= {(os.path.relpath(path, ROOT), what) for _, what in private_reads(handle.read())}
    return frozenset(out)


def test_no_module_reads_anothers_private_names():
    found = package_private_reads() - PENDING
    assert not found, f"private names read from outside (make them public): {sorted(found)}"


