"""The start checks: ``model.build_world`` stops at the first that fails, the
editor lists every one, from the same code (``model.start_problems``), so
the first the editor lists is what ``acme-sim`` stops with."""

import inspect

import pytest

from acme_classic import model
from acme_classic.edit import start_checks
from acme_classic.edit.geometry import GridCache
from acme_classic.errors import SceneError
from acme_classic.scene import parse_scene_text

from helpers import circle, scene_text

# A sliver no grid node of cells 4 (l = 5) lies inside.
SLIVER = {"name": "sliver", "type": "polygon", "mass": 1, "youngs": 300, "restitution": 0.8, "cells": 4,
          "vertex": ["60 20", "80 38", "80 38.1"]}
FAILING = {
    "outside": [circle("out", (3, 20), 6)],
    "empty": [SLIVER],
    "overlap": [circle("a", (30, 20), 3), circle("b", (34, 20), 3)],
    "contact": [circle("c", (50, 10), 3), circle("d", (55.8, 10), 3)],
}
EXTENTS = (0, 0, 90, 40)


def editor_and_run(text):
    """(the editor's problems, the SceneError build_world raises) for ``text``."""
    scene = parse_scene_text(text, "scene.dat")
    problems = start_checks.start_checks(scene, GridCache())
    with pytest.raises(SceneError) as exc:
        model.build_world(scene, scene.methods())
    return problems, str(exc.value)


@pytest.mark.parametrize("kind", sorted(FAILING) + ["voxels"])
def test_the_editors_first_problem_is_what_acme_sim_stops_with(kind):
    if kind == "voxels":
        text = scene_text(FAILING["overlap"][:1], extents=EXTENTS, voxels=1000000)
    else:
        text = scene_text(FAILING[kind], extents=EXTENTS)
    problems, error = editor_and_run(text)
    assert problems and problems[0]["kind"] == kind, problems
    assert problems[0]["message"] == error
    assert error.startswith("scene.dat:") and "\n" not in error


def test_the_editor_lists_every_failure_in_build_worlds_order():
    text = scene_text([o for kind in ("outside", "overlap", "empty", "contact") for o in FAILING[kind]],
                      extents=EXTENTS)
    problems, error = editor_and_run(text)
    assert [p["kind"] for p in problems] == ["outside", "empty", "overlap", "contact"], problems
    assert problems[0]["message"] == error and "'out' lies outside the extents" in error
    assert [p["objects"] for p in problems] == [["out"], ["sliver"], ["a", "b"], ["c", "d"]]
    contact = problems[-1]
    assert len(contact["points"]) == 2                    # the closest pair, drawn joined
    assert contact["points"][0][0] < contact["points"][1][0]


def test_the_messages_have_one_source():
    """The editor's module words no start check of its own."""
    source = inspect.getsource(start_checks)
    for words in ("lies outside the extents", "overlap at the start", "has no particles", "(the largest particle spacing)"):
        assert words not in source, words
