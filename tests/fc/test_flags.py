"""GIVEN ``python -m fc`` started with the flags the README lists — --controller, --gains,
--vehicle, --control-hz, --sysid, --out, --home, --log-dir — beside a simulator at the
same control rate WHEN a ground station flies one hover mission on it THEN each flag has
its documented effect: HEARTBEATs come from system 7, also to the --out endpoint;
HOME_POSITION and GLOBAL_POSITION_INT sit on --home; the log rows are one --control-hz
period apart and land in LOG_DIR/instanceI/; and the PID altitude offset of a model 20 %
heavier than the true vehicle is the closed form (m_model − m_true) g / P_z with the P_z
of the --gains file. One pair, one flight, for the whole module."""
from __future__ import annotations

import json
import math
import re
import socket
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from fc.control.gains import GAINS_DIR
from quadlib import flightlog
from quadlib import mission as M
from quadlib.flightlog import COL
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle
from tests.pairs import claimed, pair

TRUE = load_vehicle()
MODEL_MASS_KG = 0.78            # the FC's model: 1.2 x the true 0.65 kg
P_Z = 16.0                      # the --gains file's altitude P, with I_z = 0 (the shipped file's differ)
D_Z = 4.0                       # and a D that settles the hold (ζ = D / 2√(P m) = 0.62) well within it
SYSID = 7
HOME = (45.5, 7.25, 250.0)
CONTROL_HZ = 100.0
LOITER_S = 8.0
EARTH_RADIUS_M = 6378137.0      # the local tangent plane's sphere (README: home's local tangent plane)


def hover_items() -> list[M.Item]:
    """Up to 1 m where it stands (3, 0), hold 8 s, land."""
    return [M.Item(M.NAV_TAKEOFF, M.FRAME_LOCAL_ENU, z=1.0),
            M.Item(M.NAV_LOITER_TIME, M.FRAME_LOCAL_ENU, param1=LOITER_S, x=3.0, y=0.0, z=1.0),
            M.Item(M.NAV_LAND, M.FRAME_LOCAL_ENU, x=3.0, y=0.0, z=0.0)]


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fcflags")
    model = tmp / "model.yaml"
    model.write_text(DEFAULT_VEHICLE.read_text().replace("mass_kg: 0.65", f"mass_kg: {MODEL_MASS_KG}"))
    gains = tmp / "pid.yaml"
    shipped = (GAINS_DIR / "pid.yaml").read_text()
    for key, value in (("P_z", P_Z), ("I_z", 0.0), ("D_z", D_Z)):
        shipped = re.sub(rf"(?m)^{key}: [^ ]+", f"{key}: {value}", shipped)
    gains.write_text(shipped)
    assert all(f"\n{key}: {value} " in shipped for key, value in (("P_z", P_Z), ("I_z", 0.0), ("D_z", D_Z)))
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    out.bind(("127.0.0.1", 0))
    out.settimeout(0.2)
    logs = tmp / "logs"
    fc_args = ("--controller", "pid", "--gains", str(gains), "--vehicle", str(model), "--control-hz", f"{CONTROL_HZ:g}",
               "--sysid", str(SYSID), "--out", f"udp:127.0.0.1:{out.getsockname()[1]}",
               "--home", ",".join(f"{v:g}" for v in HOME))
    try:
        with claimed() as instance, pair(instance, logs, sim_args=("--control-hz", f"{CONTROL_HZ:g}"),
                                         fc_args=fc_args) as (link, _, _):
            assert link.upload(hover_items()) == M.ACCEPTED
            rep = link.fly_mission(timeout_s=60)
            data, meta = flightlog.read(rep.log_path)
            yield {"link": link, "rep": rep, "data": data, "meta": meta, "instance": instance, "logs": logs,
                   "out": out}
    finally:
        out.close()


def test_sysid_is_the_system_every_message_comes_from(flown):
    link = flown["link"]
    assert link.target == (SYSID, mav.MAV_COMP_ID_AUTOPILOT1)
    assert link.heartbeat.get_srcSystem() == SYSID
    assert flown["rep"].outcome_text == "landed at the end of the mission"   # commands to system 7 were obeyed


def test_out_sends_telemetry_to_the_extra_endpoint_too(flown):
    codec = mav.MAVLink(None)
    codec.robust_parsing = True
    end, hb = time.monotonic() + 5, None
    while hb is None and time.monotonic() < end:
        try:
            data, _ = flown["out"].recvfrom(65536)
        except socket.timeout:
            continue
        hb = next((m for m in codec.parse_buffer(data) or [] if m.get_type() == "HEARTBEAT"), None)
    assert hb is not None and hb.get_srcSystem() == SYSID and hb.autopilot == mav.MAV_AUTOPILOT_PX4


def test_home_is_the_home_position_and_the_origin_of_global_positions(flown):
    link = flown["link"]
    assert link.command(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_HOME_POSITION) == mav.MAV_RESULT_ACCEPTED
    home = link.wait(lambda m: m.get_type() == "HOME_POSITION", 3)
    assert (home.latitude, home.longitude, home.altitude) == (455000000, 72500000, 250000)
    pos = link.wait(lambda m: m.get_type() == "GLOBAL_POSITION_INT", 3)
    # landed back at (3 m East, 0 m North) of home
    east = math.radians(pos.lon / 1e7 - HOME[1]) * EARTH_RADIUS_M * math.cos(math.radians(HOME[0]))
    north = math.radians(pos.lat / 1e7 - HOME[0]) * EARTH_RADIUS_M
    assert east == pytest.approx(3.0, abs=0.02) and north == pytest.approx(0.0, abs=0.02)
    assert pos.alt == pytest.approx(250000, abs=20)


def test_control_hz_sets_the_period_of_the_flight_and_its_log(flown):
    data, meta = flown["data"], flown["meta"]
    assert meta["control_period_s"] == 1 / CONTROL_HZ
    assert np.allclose(np.diff(data[:, 0]), 1 / CONTROL_HZ, atol=1e-9, rtol=0)


def test_gains_and_vehicle_set_the_law_and_its_model_as_the_hover_offset_shows(flown):
    data, meta = flown["data"], flown["meta"]
    assert meta["controller"] == "pid" and meta["gains"]["P_z"] == P_Z
    assert flown["link"].params()["PID_Z_P"] == P_Z
    # hover: U1 = m_model g + P_z e with no integral, equal to the true weight m_true g, so the
    # vehicle holds (m_model − m_true) g / P_z above the reference (79.7 mm; none with the
    # true mass as model)
    t = data[:, 0]
    hold = (t > 2.0 + LOITER_S - 1.5) & (t < 2.0 + LOITER_S - 0.5)     # the last of the 8 s hold, after a 2 s takeoff
    offset = data[hold, COL["z_m"]] - data[hold, COL["zd_m"]]
    want = (MODEL_MASS_KG - TRUE.mass_kg) * TRUE.gravity_m_s2 / P_Z
    assert np.all(data[hold, COL["zd_m"]] == 1.0)
    assert offset == pytest.approx(np.full(offset.shape, want), abs=2e-5)


def test_log_dir_gets_each_flight_in_an_instance_folder(flown):
    path = Path(flown["rep"].log_path)
    assert path.parent == (flown["logs"] / f"instance{flown['instance']}").resolve()
    assert path.stem == "flight-0001"


def test_log_dir_gets_each_flight_as_npy_with_its_json_metadata(flown):
    """README: 'Each flight writes its log ... to LOG_DIR/instanceI/flight-NNNN.npy with its
    metadata in flight-NNNN.json beside it' (float64, as flown)."""
    folder = flown["logs"] / f"instance{flown['instance']}"
    assert sorted(p.name for p in folder.iterdir()) == ["flight-0001.json", "flight-0001.npy"]
    data = np.load(folder / "flight-0001.npy")
    assert data.dtype == np.float64 and np.array_equal(data, flown["data"])
    assert json.loads((folder / "flight-0001.json").read_text())["columns"] == list(flightlog.COLUMNS)
