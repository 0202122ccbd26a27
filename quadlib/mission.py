"""Mission items as the FC stores them, their validation and their positions.

One item is kept in the MISSION_ITEM_INT wire form: for global frames x, y are latitude
and longitude in 1e-7 degrees; for local frames metres (LOCAL_NED: x North, y East,
z Down; LOCAL_ENU: x East, y North, z Up). Positions are resolved into the paper's
z-up local frame (x East, y North, z Up, origin at home) through a local tangent plane.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# MAVLink numbers used here (common.xml)
NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF, DO_CHANGE_SPEED = 16, 19, 21, 22, 178
SUPPORTED_COMMANDS = {NAV_WAYPOINT: "NAV_WAYPOINT", NAV_LOITER_TIME: "NAV_LOITER_TIME", NAV_LAND: "NAV_LAND",
                      NAV_TAKEOFF: "NAV_TAKEOFF", DO_CHANGE_SPEED: "DO_CHANGE_SPEED"}
NAV_COMMANDS = {NAV_WAYPOINT, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF}
FRAME_GLOBAL, FRAME_LOCAL_NED, FRAME_MISSION, FRAME_GLOBAL_REL, FRAME_LOCAL_ENU = 0, 1, 2, 3, 4
FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_INT = 5, 6
GLOBAL_FRAMES = {FRAME_GLOBAL, FRAME_GLOBAL_REL, FRAME_GLOBAL_INT, FRAME_GLOBAL_REL_INT}
LOCAL_FRAMES = {FRAME_LOCAL_NED, FRAME_LOCAL_ENU}
# MAV_MISSION_RESULT
ACCEPTED, ERROR, UNSUPPORTED_FRAME, UNSUPPORTED, NO_SPACE, INVALID = 0, 1, 2, 3, 4, 5
INVALID_PARAM1, INVALID_PARAM2, INVALID_PARAM5_X, INVALID_PARAM6_Y, INVALID_PARAM7 = 6, 7, 10, 11, 12
INVALID_SEQUENCE, DENIED, OPERATION_CANCELLED = 13, 14, 15

EARTH_RADIUS_M = 6378137.0
MAX_ITEMS = 2000
MAX_RANGE_M = 10_000.0
ALT_RANGE_M = (-10.0, 1000.0)
LOCAL_SCALE = 1e4  # MISSION_ITEM_INT x, y in local frames: metres × 1e4


@dataclass(frozen=True)
class Home:
    """Origin of the local frame: latitude, longitude (deg) and altitude AMSL (m)."""

    lat_deg: float = 43.5867   # Ancona, where the paper was written
    lon_deg: float = 13.5150
    alt_m: float = 100.0

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(x East, y North) in metres of a point, by the local tangent plane."""
        north = math.radians(lat_deg - self.lat_deg) * EARTH_RADIUS_M
        east = math.radians(lon_deg - self.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))
        return east, north

    def to_global(self, x_east_m: float, y_north_m: float) -> tuple[float, float]:
        lat = self.lat_deg + math.degrees(y_north_m / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(x_east_m / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))))
        return lat, lon


@dataclass(frozen=True)
class Item:
    """One mission item, wire form of MISSION_ITEM_INT (see module docstring)."""

    command: int
    frame: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    autocontinue: int = 1

    @classmethod
    def from_message(cls, msg) -> "Item":
        """From MISSION_ITEM_INT or the legacy float MISSION_ITEM."""
        x, y = msg.x, msg.y
        if msg.get_type() == "MISSION_ITEM":
            if msg.frame in GLOBAL_FRAMES:
                x, y = _e7(x), _e7(y)
        elif msg.frame in LOCAL_FRAMES:
            x, y = x / LOCAL_SCALE, y / LOCAL_SCALE
        return cls(msg.command, msg.frame, msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z,
                   msg.autocontinue)

    def wire_int(self) -> tuple[int, int]:
        """x, y as MISSION_ITEM_INT carries them."""
        if self.frame in LOCAL_FRAMES:
            return int(round(self.x * LOCAL_SCALE)), int(round(self.y * LOCAL_SCALE))
        return int(self.x), int(self.y)

    def wire_float(self) -> tuple[float, float]:
        """x, y as the legacy MISSION_ITEM carries them (degrees for global frames)."""
        if self.frame in GLOBAL_FRAMES:
            return self.x / 1e7, self.y / 1e7
        return self.x, self.y

    @property
    def name(self) -> str:
        return SUPPORTED_COMMANDS.get(self.command, f"command {self.command}")

    def has_position(self) -> bool:
        """Takeoff and land with (0, 0) (or NaN) mean 'where the vehicle is'."""
        if self.command in (NAV_TAKEOFF, NAV_LAND) and (self.x == 0 and self.y == 0 or math.isnan(self.x)):
            return False
        return self.command in NAV_COMMANDS

    def local_enu(self, home: Home) -> tuple[float, float, float]:
        """(x East, y North, z Up) m of the item's target; z relative to home."""
        if self.frame in LOCAL_FRAMES:
            if self.frame == FRAME_LOCAL_NED:
                return self.y, self.x, -self.z
            return self.x, self.y, self.z
        east, north = home.to_local(self.x / 1e7, self.y / 1e7)
        up = self.z if self.frame in (FRAME_GLOBAL_REL, FRAME_GLOBAL_REL_INT) else self.z - home.alt_m
        return east, north, up

    def altitude_up(self, home: Home) -> float:
        if self.frame == FRAME_LOCAL_NED:
            return -self.z
        if self.frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT):
            return self.z - home.alt_m
        return self.z


def _e7(deg: float) -> int:
    return int(round(deg * 1e7)) if math.isfinite(deg) else 0


def validate_item(item: Item, home: Home) -> tuple[int, str] | None:
    """None if the FC can fly ``item``, else (MAV_MISSION_RESULT, reason)."""
    if item.command not in SUPPORTED_COMMANDS:
        return UNSUPPORTED, f"command {item.command} is not supported (supported: {', '.join(SUPPORTED_COMMANDS.values())})"
    p = (item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z)
    if item.command == DO_CHANGE_SPEED:
        if not (math.isfinite(item.param2) and (item.param2 == -1 or 0 < item.param2 <= 20)):
            return INVALID_PARAM2, f"DO_CHANGE_SPEED speed {item.param2!r} m/s is outside (0, 20]"
        return None
    if item.frame not in GLOBAL_FRAMES | LOCAL_FRAMES:
        return UNSUPPORTED_FRAME, f"frame {item.frame} is not supported for {item.name}"
    if not (math.isfinite(p[0]) and 0 <= p[0] <= 3600):
        return INVALID_PARAM1, f"{item.name} hold/loiter time {p[0]!r} s is outside [0, 3600]"
    if not math.isfinite(item.z) or not ALT_RANGE_M[0] <= item.altitude_up(home) <= ALT_RANGE_M[1]:
        return INVALID_PARAM7, f"{item.name} altitude {item.z!r} m is outside {ALT_RANGE_M} relative to home"
    if item.frame in GLOBAL_FRAMES and item.has_position():
        if not -90e7 <= item.x <= 90e7:
            return INVALID_PARAM5_X, f"latitude {item.x / 1e7!r} is outside [-90, 90]"
        if not -180e7 <= item.y <= 180e7:
            return INVALID_PARAM6_Y, f"longitude {item.y / 1e7!r} is outside [-180, 180]"
    if item.has_position():
        e, n, _ = item.local_enu(home)
        if not (math.isfinite(e) and math.isfinite(n)):
            return INVALID_PARAM5_X, f"{item.name} position is not finite"
        if math.hypot(e, n) > MAX_RANGE_M:
            return INVALID_PARAM5_X, f"{item.name} is {math.hypot(e, n):.0f} m from home, over {MAX_RANGE_M:.0f} m"
    return None


HOME_ITEM_TOLERANCE_M = 0.5   # a file's home line is the vehicle's home within this, across and up


def _home_item_shape(items: list[Item]) -> bool:
    """Item 0 has the form of ArduPilot's home item: NAV_WAYPOINT in an absolute global
    frame, the mission's first NAV_TAKEOFF right after it among the nav items."""
    nav = [i for i in items[1:] if i.command in NAV_COMMANDS]
    return (len(items) > 1 and items[0].command == NAV_WAYPOINT and items[0].frame in (FRAME_GLOBAL, FRAME_GLOBAL_INT)
            and bool(nav) and nav[0].command == NAV_TAKEOFF)


def _home_item_offset_m(item: Item, home: Home) -> float:
    e, n, up = item.local_enu(home)
    return max(math.hypot(e, n), abs(up))


def home_item(items: list[Item], home: Home) -> bool:
    """True if item 0 is the home position as ArduPilot keeps it, the first line of a
    QGC WPL 110 file that MAVProxy's ``wp load`` uploads as item 0: NAV_WAYPOINT, absolute
    global frame, at ``home`` (within HOME_ITEM_TOLERANCE_M), a NAV_TAKEOFF next. Such an
    item is stored and downloaded as sent, but not flown: the mission starts after it."""
    return _home_item_shape(items) and _home_item_offset_m(items[0], home) <= HOME_ITEM_TOLERANCE_M


def validate_mission(items: list[Item], home: Home | None = None) -> str | None:
    """None if the whole mission can be flown from the ground, else why not. With ``home``,
    a home item 0 (``home_item``) is passed over, and one planned for another home named."""
    if home is not None and _home_item_shape(items):
        off = _home_item_offset_m(items[0], home)
        if off > HOME_ITEM_TOLERANCE_M:
            return (f"item 0 is a home position (a .waypoints file's first line) {off:.1f} m from this "
                    f"vehicle's home: the mission was planned for another home")
        items = items[1:]
    nav = [i for i in items if i.command in NAV_COMMANDS]
    if not nav:
        return "no mission: upload one with a NAV_TAKEOFF first and a NAV_LAND last"
    if nav[0].command != NAV_TAKEOFF:
        return f"the mission must start with NAV_TAKEOFF, not {nav[0].name}"
    if nav[-1].command != NAV_LAND:
        return f"the mission must end with NAV_LAND, not {nav[-1].name}"
    return None
