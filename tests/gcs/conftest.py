"""Fixtures shared by the campaign tests: one small mission and its one-worker campaign."""
from __future__ import annotations

import pytest

from tests.gcs.campaigns import MISSION, robust_args, tune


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


@pytest.fixture(scope="session")
def heavy(tmp_path_factory):
    """The default vehicle file with a true mass 25 % above the FC's model of it."""
    from quadlib.vehicle import DEFAULT_VEHICLE

    path = tmp_path_factory.mktemp("vehicles") / "heavy.yaml"
    path.write_text(DEFAULT_VEHICLE.read_text() + "\ndisturbances:\n  true_mass_scale: 1.25\n")
    return path


@pytest.fixture(scope="session")
def robust(mission, heavy, tmp_path_factory):
    """A one-worker robust campaign (tests.gcs.campaigns.robust_args)."""
    out = tmp_path_factory.mktemp("robust") / "c"
    tune(mission, out, *robust_args(heavy), "--workers", "1")
    return out
