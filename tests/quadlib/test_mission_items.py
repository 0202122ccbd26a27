"""GIVEN mission items in each frame the README lists THEN they resolve to the paper's z-up
local frame as the frames define: LOCAL_NED (x North, y East, z Down), LOCAL_ENU, and the
global frames through the tangent plane at home, whose East is scaled by cos(latitude)."""
from __future__ import annotations

import math

import pytest

from quadlib import mission as M

HOME = M.Home()


def test_a_local_ned_item_is_north_east_down():
    it = M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_NED, x=1.0, y=2.0, z=-3.0)
    assert it.local_enu(HOME) == (2.0, 1.0, 3.0)
    assert it.altitude_up(HOME) == 3.0


def test_a_local_enu_item_is_east_north_up():
    assert M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=1.0, y=2.0, z=3.0).local_enu(HOME) == (1.0, 2.0, 3.0)


@pytest.mark.parametrize("frame, up", [(M.FRAME_GLOBAL_REL_INT, 2.0), (M.FRAME_GLOBAL_INT, 2.0 - HOME.alt_m)])
def test_a_global_item_lies_on_the_tangent_plane_at_home(frame, up):
    # 1e-4 degrees North and East of home, 2 m in the item's altitude reference
    it = M.Item(M.NAV_WAYPOINT, frame, x=int(round((HOME.lat_deg + 1e-4) * 1e7)),
                y=int(round((HOME.lon_deg + 1e-4) * 1e7)), z=2.0)
    e, n, u = it.local_enu(HOME)
    R = M.EARTH_RADIUS_M
    assert n == pytest.approx(math.radians(1e-4) * R, rel=1e-6)
    assert e == pytest.approx(math.radians(1e-4) * R * math.cos(math.radians(HOME.lat_deg)), rel=1e-6)
    assert u == pytest.approx(up, abs=1e-12)
