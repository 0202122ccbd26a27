"""Small missions the tests fly, as the FC holds them (no processes here: in-process tests
import them without starting anything)."""
from __future__ import annotations

import math

from quadlib import mission as M


def figure8_items(points: int = 64, speed: float = 1.0) -> list[M.Item]:
    """Takeoff at (3, 0), the 8 x = 3 cos s, y = 1.5 sin 2s at 2 m, land at the start (LOCAL_ENU)."""
    items = [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=2.0), M.Item(M.DO_CHANGE_SPEED, M.FRAME_MISSION, param2=speed)]
    for k in range(1, points + 1):
        s = 2 * math.pi * k / points
        items.append(M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=round(3 * math.cos(s), 4),
                            y=round(1.5 * math.sin(2 * s), 4), z=2.0))
    items.append(M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=3.0, y=0.0, z=0.0))
    return items


def hop_items() -> list[M.Item]:
    """A short mission: up to 1 m, one metre East, land. About 8 s of flight."""
    return [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),
            M.Item(M.NAV_WAYPOINT, M.FRAME_LOCAL_ENU, x=4.0, y=0.0, z=1.0),
            M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=4.0, y=0.0, z=0.0)]
