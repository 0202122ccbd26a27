"""Fixtures shared by the campaign tests: one small mission and its one-worker campaign."""
from __future__ import annotations

import pytest

from tests.gcs.campaigns import MISSION, tune


@pytest.fixture(scope="session")
def mission(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "small8.yaml"
    path.write_text(MISSION)
    return path


@pytest.fixture(scope="session")
def reference(mission, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "one-worker"
    tune(mission, out, "--workers", "1")
    return out
