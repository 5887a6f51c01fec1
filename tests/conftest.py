"""Shared fixtures: the engines under test, and tiny hand-built worlds.

Physics tests are written once and run against every engine: a test that
takes the ``engine`` fixture runs once per entry of ``ENGINE_NAMES``.
"""

import os
import sys

import pytest

from acme_classic.engines import ENGINES

ENGINE_NAMES = sorted(ENGINES)
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(REPO, "tests"))


@pytest.fixture(params=ENGINE_NAMES)
def engine(request):
    return request.param
