"""The package's layers (docs/architecture.md): no module imports another
that imports it back, however far round, and each console script names its
command's ``main`` directly.

The graph is read from the source with ``ast``: every ``import`` and ``from
... import`` of the package, relative or absolute, at module level or inside
a function (a lazy import is still a dependency: ``cli`` importing ``sweep``
inside a function while ``sweep`` imported ``cli`` was a circle all the
same).  ``from . import laws`` is an edge to the module ``laws``; ``from
.engines import make_engine`` an edge to the package ``engines`` (its
``__init__``).  A package's ``__init__`` importing its own modules is an edge
like any other; a module is not taken to import its parent package (Python
runs the parent first, but the parent never waits on the child), so a
package that gathers its modules is not a circle.
"""

import ast
import configparser
import importlib
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "acme_classic"


def modules():
    """{dotted name: (path, is_package)} for every .py file of the package."""
    found = {}
    for folder, dirs, files in os.walk(os.path.join(ROOT, PACKAGE)):
        dirs[:] = sorted(d for d in dirs if not d.startswith((".", "__")))
        for fname in sorted(files):
            if fname.endswith(".py"):
                rel = os.path.relpath(os.path.join(folder, fname), ROOT)[:-3].split(os.sep)
                package = rel[-1] == "__init__"
                found[".".join(rel[:-1] if package else rel)] = (os.path.join(folder, fname), package)
    return found


def imports_of(name, path, package, known):
    """The package's modules that module ``name`` imports, anywhere in it."""
    with open(path, encoding="utf-8") as handle:
        tree = ast.parse(handle.read(), filename=path)
    here = name if package else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[:len(base) - (node.level - 1)]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:      # ``import acme_classic.x.y`` as written, or its package
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def graph():
    known = modules()
    return {name: imports_of(name, path, package, known) for name, (path, package) in known.items()}


def find_circle(edges):
    """One import circle as [a, b, ..., a], or None (a depth-first walk)."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(edges):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_walk_sees_relative_lazy_and_absolute_imports():
    edges = graph()
    assert "acme_classic.laws" in edges["acme_classic.contact"]                    # from . import laws
    assert "acme_classic.engines.linked" in edges["acme_classic.engines"]          # from .linked import ...
    assert "acme_classic.commands.sim" in edges["acme_classic.commands.sweep"]     # inside run_variant
    assert find_circle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_circle({"a": {"b"}, "b": set()}) is None


def test_no_import_circle():
    circle = find_circle(graph())
    assert circle is None, "import circle: " + " -> ".join(circle)


def test_the_root_does_not_reach_up_into_the_commands():
    """The thesis's modules and the engines are the commands' library; only
    the commands, the editor and the Python API (``api``, what ``import
    acme_classic`` gives) import the commands."""
    edges = graph()
    up = sorted(f"{a} -> {b}" for a, targets in edges.items() for b in targets
                if b.startswith("acme_classic.commands") and not a.startswith(("acme_classic.commands",
                                                                                "acme_classic.edit",
                                                                                "acme_classic.api")))
    assert not up, up


def test_the_engines_do_not_import_each_other():
    edges = graph()
    crossed = sorted(f"{a} -> {b}" for a, targets in edges.items() for b in targets
                     for mine, other in (("linked", "vector"), ("vector", "linked"))
                     if a.startswith(f"acme_classic.engines.{mine}") and b.startswith(f"acme_classic.engines.{other}"))
    assert not crossed, crossed


def console_scripts():
    config = configparser.ConfigParser()
    config.read(os.path.join(ROOT, "setup.cfg"))
    lines = config["options.entry_points"]["console_scripts"].strip().splitlines()
    return dict(tuple(part.strip() for part in line.split("=")) for line in lines)


COMMANDS = {"acme-sim": "acme_classic.commands.sim:main",
            "acme-animate": "acme_classic.commands.frame_tools:animate_main",
            "acme-export": "acme_classic.commands.frame_tools:export_main",
            "acme-sweep": "acme_classic.commands.sweep:main",
            "acme-edit": "acme_classic.edit:main"}


def command(script):
    module, _, function = console_scripts()[script].partition(":")
    return getattr(importlib.import_module(module), function)


def test_each_console_script_names_its_commands_main():
    """No door that imports the command from elsewhere (``cli.sweep_main``
    calling ``sweep.main`` was one end of the circle)."""
    assert console_scripts() == COMMANDS
    for script, target in COMMANDS.items():
        assert command(script).__module__ == target.partition(":")[0], script


@pytest.mark.parametrize("script", sorted(COMMANDS))
def test_every_command_speaks_one_parser_style(script, capsys):
    """One ``options.Parser`` for every command: --help is its own, and a
    misspelt option is one line naming the nearest one, exit 2, no usage dump."""
    main = command(script)
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: {script}")
    with pytest.raises(SystemExit) as done:
        main(["scene.dat", *([] if script == "acme-edit" else ["-o", "out"]), "--quiett"])
    assert done.value.code == 2
    said = capsys.readouterr().err
    assert said.count("\n") == 1 and "usage" not in said, said
    if script == "acme-edit":               # it has no --quiet: the nearest it has
        assert said.startswith("acme-edit: unknown option '--quiett'"), said
    else:
        assert said.startswith(f"{script}: unknown option '--quiett'; did you mean '--quiet'?"), said


def test_the_sweep_shows_the_one_progress_line(monkeypatch):
    """acme-sweep's progress is ``report.Progress``'s line: done/total, the
    failures, the run just finished (off a terminal), the rate, the time left."""
    import io
    from acme_classic.commands import sweep
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    update = sweep.progress_line(2)
    update(1, 0, 0, "left.cells=8", "exit 0")
    update(2, 1, 0, "left.cells=12", "exit 3")
    lines = err.getvalue().splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith("acme-sweep: run 1/2  0 failed, 0 lost; left.cells=8: exit 0  "), lines
    assert lines[1].startswith("acme-sweep: run 2/2  1 failed, 0 lost; left.cells=12: exit 3  "), lines
    assert all(" runs/s  " in line and line.endswith(" s left") for line in lines), lines
    err.truncate(0)
    sweep.progress_line(2, quiet=True)(1, 0, 0, "a", "exit 0")
    assert err.getvalue() == ""


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
