"""Mission files: the readable YAML description, QGroundControl .plan, and QGC WPL 110
.waypoints — loaded into standard MAVLink items, and written back out.

The YAML's path is compiled into NAV_TAKEOFF, DO_CHANGE_SPEED, dense NAV_WAYPOINTs and
NAV_LAND in MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, the frame every ground station speaks;
local points map to latitude/longitude through the home's local tangent plane.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from quadlib import mission as M
from quadlib.config import ConfigError, integer, load_yaml_mapping, number, read_text, reject_unknown, require

SHAPES = ("figure8",)
GLOBAL_REL_INT = M.FRAME_GLOBAL_REL_INT


@dataclass(frozen=True)
class Mission:
    """A loaded mission: its items, its home, and where the vehicle must start (x E, y N, m)."""

    items: list
    home: M.Home
    start_m: tuple
    source: str

    @property
    def start_ned(self) -> tuple:
        return (self.start_m[1], self.start_m[0], 0.0)


def load(path: str | Path) -> Mission:
    """Any supported mission file, by extension; ConfigError with file, key/line and problem."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return _load_yaml(path)
    if suffix == ".plan":
        return _load_plan(path)
    if suffix == ".waypoints":
        return _load_waypoints(path)
    raise ConfigError(f"{path}: unknown mission format {suffix!r} (use .yaml, .plan or .waypoints)")


def _section(src, data, key):
    value = require(src, data, key)
    if not isinstance(value, dict):
        raise ConfigError(f"{src}: {key}: expected a section of key: value")
    return value


def _load_yaml(path: Path) -> Mission:
    src = str(path)
    data = load_yaml_mapping(path)
    reject_unknown(src, data, ("home", "start_m", "takeoff_altitude_m", "path", "land"))
    h = _section(src, data, "home")
    reject_unknown(f"{src}: home", h, ("latitude_deg", "longitude_deg", "altitude_amsl_m"))
    lat = number(src, "home.latitude_deg", require(src, h, "latitude_deg"), signed=True)
    lon = number(src, "home.longitude_deg", require(src, h, "longitude_deg"), signed=True)
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ConfigError(f"{src}: home: latitude/longitude ({lat}, {lon}) out of range")
    home = M.Home(lat, lon, number(src, "home.altitude_amsl_m", require(src, h, "altitude_amsl_m"), signed=True))
    start = require(src, data, "start_m")
    if not isinstance(start, list) or len(start) != 2:
        raise ConfigError(f"{src}: start_m: expected [x_east, y_north] in metres, got {start!r}")
    start = tuple(number(src, f"start_m[{i}]", v, signed=True) for i, v in enumerate(start))
    takeoff = number(src, "takeoff_altitude_m", require(src, data, "takeoff_altitude_m"), positive=True)
    p = _section(src, data, "path")
    reject_unknown(f"{src}: path", p, ("shape", "x_amplitude_m", "y_amplitude_m", "altitude_m", "waypoints",
                                       "speed_m_s"))
    shape = require(src, p, "shape")
    if shape not in SHAPES:
        raise ConfigError(f"{src}: path.shape: {shape!r} is not supported (supported: {', '.join(SHAPES)})")
    ax = number(src, "path.x_amplitude_m", require(src, p, "x_amplitude_m"), positive=True)
    ay = number(src, "path.y_amplitude_m", require(src, p, "y_amplitude_m"), positive=True)
    alt = number(src, "path.altitude_m", require(src, p, "altitude_m"), positive=True)
    n = require(src, p, "waypoints")
    if not isinstance(n, int) or isinstance(n, bool) or not 8 <= n <= 1000:
        raise ConfigError(f"{src}: path.waypoints: expected an integer in [8, 1000], got {n!r}")
    speed = number(src, "path.speed_m_s", require(src, p, "speed_m_s"), positive=True)
    if speed > 20:
        raise ConfigError(f"{src}: path.speed_m_s: {speed} m/s is over the 20 m/s a mission may ask")
    land = data.get("land", "start")
    if land == "start":
        land_xy = start
    elif isinstance(land, list) and len(land) == 2:
        land_xy = tuple(number(src, f"land[{i}]", v, signed=True) for i, v in enumerate(land))
    else:
        raise ConfigError(f"{src}: land: expected 'start' or [x_east, y_north], got {land!r}")

    for key, (x, y) in (("start_m", start), ("land", land_xy), ("path", (abs(start[0]) + 2 * ax, abs(start[1]) + ay))):
        if math.hypot(x, y) > M.MAX_RANGE_M:
            raise ConfigError(f"{src}: {key}: reaches {math.hypot(x, y):.0f} m from home, over {M.MAX_RANGE_M:.0f} m")

    def at(x, y, z, command):
        lat_, lon_ = home.to_global(x, y)
        return M.Item(command, GLOBAL_REL_INT, x=int(round(lat_ * 1e7)), y=int(round(lon_ * 1e7)), z=z)

    items = [at(*start, takeoff, M.NAV_TAKEOFF), M.Item(M.DO_CHANGE_SPEED, M.FRAME_MISSION, 1.0, speed, -1.0)]
    cx, cy = start[0] - ax, start[1]    # the 8 is centred so that s = 0 is the start point
    for k in range(1, n + 1):
        s = 2 * math.pi * k / n
        items.append(at(cx + ax * math.cos(s), cy + ay * math.sin(2 * s), alt, M.NAV_WAYPOINT))
    items.append(at(*land_xy, 0.0, M.NAV_LAND))
    for i, it in enumerate(items):
        bad = M.validate_item(it, home)
        if bad is not None:
            raise ConfigError(f"{src}: item {i} ({it.name}): {bad[1]}")
    return Mission(items, home, start, src)


def _home(src: str, key: str, lat, lon, alt) -> M.Home:
    lat = number(src, f"{key}[0]", lat, signed=True)
    lon = number(src, f"{key}[1]", lon, signed=True)
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ConfigError(f"{src}: {key}: latitude/longitude ({lat}, {lon}) out of range")
    return M.Home(lat, lon, number(src, f"{key}[2]", alt, signed=True))


def _item(src: str, key: str, frame, command, p, autocontinue) -> M.Item:
    """One item from a file's float form (degrees in global frames), every field checked:
    integers where MAVLink has integers, finite numbers, latitude and longitude in range."""
    frame = integer(src, f"{key}.frame", frame, 0, 255)
    command = integer(src, f"{key}.command", command, 0, 65535)
    # params 1-4 may be NaN (MAVLink's "unset", e.g. yaw); x, y, z must be finite
    p = [v if isinstance(v, float) and math.isnan(v) and n < 4 else number(src, f"{key}.param{n + 1}", v, signed=True)
         for n, v in enumerate(p)]
    x, y = p[4], p[5]
    if frame in M.GLOBAL_FRAMES:
        if not (-90 <= x <= 90 and -180 <= y <= 180):
            raise ConfigError(f"{src}: {key}: latitude/longitude ({x}, {y}) out of range")
        x, y = int(round(x * 1e7)), int(round(y * 1e7))
        frame = {M.FRAME_GLOBAL: M.FRAME_GLOBAL_INT, M.FRAME_GLOBAL_REL: GLOBAL_REL_INT}.get(frame, frame)
    return M.Item(command, frame, *p[:4], x, y, p[6], autocontinue)


def _load_plan(path: Path) -> Mission:
    src = str(path)
    try:
        plan = json.loads(read_text(path))
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(f"{src}: not JSON ({exc})") from None
    if not isinstance(plan, dict) or not isinstance(plan.get("mission"), dict):
        raise ConfigError(f"{src}: mission: missing (not a QGroundControl plan)")
    mission = plan["mission"]
    home = mission.get("plannedHomePosition")
    if not isinstance(home, list) or len(home) != 3:
        raise ConfigError(f"{src}: mission.plannedHomePosition: expected [latitude, longitude, altitude], got {home!r}")
    home = _home(src, "mission.plannedHomePosition", *home)
    raw = mission.get("items")
    if not isinstance(raw, list):
        raise ConfigError(f"{src}: mission.items: expected a list of items, got {raw!r}")
    items = []
    for i, it in enumerate(raw):
        key = f"mission.items[{i}]"
        if not isinstance(it, dict):
            raise ConfigError(f"{src}: {key}: expected an item, got {it!r}")
        if it.get("type") != "SimpleItem":
            raise ConfigError(f"{src}: {key}: only SimpleItem is supported, got {it.get('type')!r}")
        params = it.get("params")
        if not isinstance(params, list) or len(params) != 7:
            raise ConfigError(f"{src}: {key}.params: expected a list of 7 numbers, got {params!r}")
        auto = it.get("autoContinue", True)
        if not isinstance(auto, bool):
            raise ConfigError(f"{src}: {key}.autoContinue: expected true or false, got {auto!r}")
        # QGroundControl writes null for an unset (NaN) parameter: 0 here, as before
        p = [0.0 if v is None else v for v in params]
        items.append(_item(src, key, it.get("frame"), it.get("command"), p, int(auto)))
    return Mission(items, home, _start_of(items, home), src)


def _load_waypoints(path: Path) -> Mission:
    src = str(path)
    lines = read_text(path).splitlines()
    if not lines or not lines[0].startswith("QGC WPL 110"):
        raise ConfigError(f"{src}: line 1: expected the header 'QGC WPL 110'")
    rows = []
    for n, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) != 12:
            raise ConfigError(f"{src}: line {n}: expected 12 fields, got {len(f)}")
        try:
            values = [float(v) for v in f]
        except ValueError as exc:
            raise ConfigError(f"{src}: line {n}: {exc}") from None
        rows.append((n, values))
    if not rows:
        raise ConfigError(f"{src}: no items after the header")
    n, h = rows[0]  # QGC and ArduPilot convention: line 2 is the home position
    home = _home(src, f"line {n}", h[8], h[9], h[10])
    items = [_item(src, f"line {n}", v[2], v[3], v[4:11], integer(src, f"line {n}.autocontinue", v[11], 0, 1))
             for n, v in rows[1:]]
    return Mission(items, home, _start_of(items, home), src)


def _start_of(items, home) -> tuple:
    """Where the vehicle must stand: the takeoff's point if it has one, else home."""
    for it in items:
        if it.command == M.NAV_TAKEOFF and it.has_position():
            e, n, _ = it.local_enu(home)
            return (e, n)
    return (0.0, 0.0)


def _degrees(it: M.Item) -> tuple:
    """(frame, x, y) as .plan/.waypoints write them: float frames, degrees."""
    frame = {M.FRAME_GLOBAL_INT: M.FRAME_GLOBAL, GLOBAL_REL_INT: M.FRAME_GLOBAL_REL}.get(it.frame, it.frame)
    x, y = it.wire_float()
    return frame, x, y


def export_plan(m: Mission, path: Path) -> None:
    items = []
    for i, it in enumerate(m.items):
        frame, x, y = _degrees(it)
        items.append({"type": "SimpleItem", "autoContinue": bool(it.autocontinue), "command": it.command,
                      "doJumpId": i + 1, "frame": frame,
                      "params": [it.param1, it.param2, it.param3, it.param4, x, y, it.z],
                      "AMSLAltAboveTerrain": None, "Altitude": it.z, "AltitudeMode": 1})
    plan = {"fileType": "Plan", "version": 1, "groundStation": "quadtune",
            "geoFence": {"circles": [], "polygons": [], "version": 2},
            "rallyPoints": {"points": [], "version": 2},
            "mission": {"version": 2, "firmwareType": 12, "vehicleType": 2, "cruiseSpeed": 1.0, "hoverSpeed": 1.0,
                        "globalPlanAltitudeMode": 1,
                        "plannedHomePosition": [m.home.lat_deg, m.home.lon_deg, m.home.alt_m], "items": items}}
    Path(path).write_text(json.dumps(plan, indent=2) + "\n")


def _wpl_degrees(e7: int) -> str:
    """A latitude or longitude in 1e-7 degrees as .waypoints degrees that give it back
    whether the reader rounds (QGC, ours) or truncates (MAVProxy's int(deg * 1e7)): a
    quarter unit further from zero, 9 decimals."""
    return f"{(e7 + math.copysign(0.25, e7)) / 1e7:.9f}" if e7 else "0.000000000"


def export_waypoints(m: Mission, path: Path) -> None:
    h = m.home
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{h.lat_deg:.8f}\t{h.lon_deg:.8f}\t{h.alt_m:.6f}\t1"]
    for i, it in enumerate(m.items, start=1):
        frame, x, y = _degrees(it)
        if it.frame in M.GLOBAL_FRAMES:
            x, y = _wpl_degrees(int(it.x)), _wpl_degrees(int(it.y))
        else:
            x, y = f"{x:.7f}", f"{y:.7f}"
        lines.append("\t".join([str(i), "0", str(frame), str(it.command)]
                               + [repr(float(v)) for v in (it.param1, it.param2, it.param3, it.param4)]
                               + [x, y, repr(float(it.z)), str(it.autocontinue)]))
    Path(path).write_text("\n".join(lines) + "\n")


def load_named(path) -> Mission:
    """The mission file at ``path``; a relative path that does not exist from here but names
    a mission shipped with the package (``missions/figure8.yaml``) is read from there, keeping
    the name it was given (campaigns record it, and --resume compares it)."""
    import dataclasses

    p = Path(path)
    shipped = Path(__file__).resolve().parent / p
    if not p.is_absolute() and not p.exists() and shipped.is_file():
        return dataclasses.replace(load(shipped), source=str(path))
    return load(p)

