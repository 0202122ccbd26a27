"""GIVEN the FC's parameter store and its parameter server (fc.param_store), with no sockets
WHEN a ground station lists, reads and sets parameters THEN it is served as the README's
"Parameters" says: every parameter of quadlib.params by name and index, values as float32 — INT32 ones bytewise,
as PX4 sends them, a PARAM_SET of the other type refused —, every PARAM_SET answered with PARAM_VALUE — the old value when refused, with a STATUSTEXT
saying why — and a change takes effect at the next flight."""
from __future__ import annotations

import math
import struct

import pytest
from pymavlink.dialects.v20 import common as mav

from fc.param_store import INDEX, ParamStore
from quadlib.modes import SUB_MISSION
from quadlib.params import CONTROLLERS, OUTER_LOOP, PARAMS, section_params
from quadlib.simlink import f32
from tests.fc.fc_parts import HOP, Parts, wire

REAL32, INT32 = mav.MAV_PARAM_TYPE_REAL32, mav.MAV_PARAM_TYPE_INT32
README_NAMES = (["CTRL_TYPE"] + [f"SMC_{k}{i}" for k in ("K", "EPS", "SIG") for i in range(1, 5)]
                + [f"BS_A{i}" for i in range(1, 9)]
                + [f"PID_{a}_{t}" for a in ("ROLL", "PITCH", "YAW", "Z") for t in "PID"]
                + ["PID_N", "POS_KP", "POS_KD", "POS_FILT_W", "POS_TILT_MAX", "POS_REF_MODE", "MIS_TAKEOFF_SPD", "MIS_CRUISE_SPD", "MIS_ACCEL", "MIS_LAND_SPD",
                   "FS_SIM_TIMEOUT", "FS_GCS_ACTION", "FS_GCS_TIMEOUT", "FS_TILT_MAX", "FS_POS_ERR_MAX",
                   "FS_TIME_MAX", "MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "COM_DISARM_PRFLT"])


def gcs():
    return mav.MAVLink(None)


def values_of(sent):
    return [m for m in sent if m.get_type() == "PARAM_VALUE"]


def bytewise(value: int) -> float:
    """The float whose four bytes are the int32 ``value``'s (PX4's PARAM_ENCODE_BYTEWISE), by struct."""
    return struct.unpack("<f", struct.pack("<i", value))[0]


def held(msg) -> float:
    """A PARAM_VALUE's value decoded bytewise by its param_type, by struct."""
    if msg.param_type == INT32:
        return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
    return msg.param_value


def param_set(name: str, value: float, ptype: int = REAL32):
    carried = bytewise(int(value)) if ptype == INT32 else value
    return wire(gcs().param_set_encode(1, 1, name.encode(), carried, ptype))


def test_the_index_is_each_parameters_position_and_covers_the_readmes_list():
    assert sorted(INDEX) == sorted(README_NAMES)
    assert all(PARAMS[i].name == name for name, i in INDEX.items())


def test_param_request_list_sends_every_parameter_once_with_its_index_and_the_count():
    p = Parts()
    got = values_of(p.send(wire(gcs().param_request_list_encode(1, 1))))
    assert [m.param_index for m in got] == list(range(len(PARAMS)))
    assert {m.param_id for m in got} == set(README_NAMES)
    assert all(m.param_count == len(PARAMS) for m in got)
    assert all(held(m) == p.store.values[m.param_id] for m in got)
    types = {m.param_id: m.param_type for m in got}
    assert types["CTRL_TYPE"] == types["FS_GCS_ACTION"] == INT32 and types["POS_KP"] == REAL32


def test_int32_parameters_travel_bytewise_as_px4_sends_them():
    p = Parts()                                            # smc: CTRL_TYPE 2
    ctrl, = values_of(p.send(wire(gcs().param_request_read_encode(1, 1, b"CTRL_TYPE", -1))))
    assert struct.pack("<f", ctrl.param_value) == b"\x02\x00\x00\x00"   # the int32 2's bytes, not 2.0's
    assert ctrl.param_value != 2.0 and held(ctrl) == 2.0
    echo = values_of(p.send(param_set("CTRL_TYPE", 0, INT32)))[-1]   # after the POS_* the switch changed
    assert struct.pack("<f", echo.param_value) == b"\x00\x00\x00\x00" and p.store.controller_name == "pid"
    echo, = values_of(p.send(param_set("FS_GCS_ACTION", 1, INT32)))
    assert held(echo) == 1.0 == p.store.values["FS_GCS_ACTION"]
    assert not [t for t, _ in p.texts if "refused" in t]


def outer_loop_in_file(controller: str) -> dict[str, float]:
    """POS_* as fc/gains/<controller>.yaml writes them, read with yaml alone (as float32)."""
    import yaml

    from fc.control.gains import GAINS_DIR

    outer = yaml.safe_load((GAINS_DIR / f"{controller}.yaml").read_text())["outer_loop"]
    names = {p.key: p.name for p in section_params(OUTER_LOOP)}
    return {names[k]: f32(v) for k, v in outer.items()}


def test_switching_ctrl_type_loads_the_new_laws_own_outer_loop_and_announces_each_change():
    """Each law's outer loop is tuned with it (fc/gains/*.yaml): a CTRL_TYPE that changes the
    law brings the new law's POS_KP, POS_KD, POS_FILT_W, each sent as PARAM_VALUE before the
    CTRL_TYPE echo (a GCS's cached copy stays true, and a client waiting for the echo has them
    behind it); the operator's tilt clamp stays; a POS_KP set under a law is that law's when
    it comes back; a refused CTRL_TYPE changes nothing."""
    tuned = ("POS_KP", "POS_KD", "POS_FILT_W")
    smc, pid = outer_loop_in_file("smc"), outer_loop_in_file("pid")
    assert all(smc[n] != pid[n] for n in tuned)
    p = Parts()                                                        # smc
    assert {n: p.store.values[n] for n in smc} == smc
    assert values_of(p.send(param_set("POS_TILT_MAX", 0.4)))[0].param_value == f32(0.4)
    sent = values_of(p.send(param_set("CTRL_TYPE", CONTROLLERS.index("pid"), INT32)))
    assert [m.param_id for m in sent] == [*tuned, "CTRL_TYPE"]
    assert {m.param_id: m.param_value for m in sent[:-1]} == {n: pid[n] for n in tuned}
    assert {n: p.store.values[n] for n in tuned} == {n: pid[n] for n in tuned}
    assert p.store.values["POS_TILT_MAX"] == f32(0.4)                 # the operator's, not the file's 0.5
    assert p.texts_with("CTRL_TYPE pid: its own outer loop, POS_KP POS_KD POS_FILT_W changed")
    assert values_of(p.send(param_set("POS_KP", 3.0)))[0].param_value == 3.0
    assert [m.param_id for m in values_of(p.send(param_set("CTRL_TYPE", CONTROLLERS.index("pid"), INT32)))] \
        == ["CTRL_TYPE"]                                               # the same law again: nothing reloaded
    before = dict(p.store.values)
    assert [m.param_id for m in values_of(p.send(param_set("CTRL_TYPE", 3, INT32)))] == ["CTRL_TYPE"]
    assert p.store.values == before                                    # refused (no law 3): nothing changed
    values_of(p.send(param_set("CTRL_TYPE", CONTROLLERS.index("smc"), INT32)))
    assert {n: p.store.values[n] for n in tuned} == {n: smc[n] for n in tuned}
    values_of(p.send(param_set("CTRL_TYPE", CONTROLLERS.index("pid"), INT32)))
    assert p.store.values["POS_KP"] == 3.0                             # pid's, as last set under pid


@pytest.mark.parametrize("name,carried,ptype,sent_as", [
    ("CTRL_TYPE", 0.0, REAL32, "REAL32"),          # a float 0.0 (the C cast): refused, not taken as 0
    ("FS_GCS_ACTION", 1.0, REAL32, "REAL32"),      # the float 1.0's bytes would be int 1065353216
    ("POS_KP", bytewise(3), INT32, "INT32"),
    ("POS_KP", 3.0, mav.MAV_PARAM_TYPE_UINT8, "UINT8"),
])
def test_a_param_set_of_the_wrong_type_is_refused_with_the_old_value(name, carried, ptype, sent_as):
    p = Parts()
    old = p.store.values[name]
    echo, = values_of(p.send(wire(gcs().param_set_encode(1, 1, name.encode(), carried, ptype))))
    assert echo.param_id == name and held(echo) == old and p.store.values[name] == old
    assert echo.param_type == (INT32 if name != "POS_KP" else REAL32)
    assert [t for t, s in p.texts if t == f"PARAM_SET refused: {name} is "
            f"{'INT32' if echo.param_type == INT32 else 'REAL32'}, sent as {sent_as}"
            and s == mav.MAV_SEVERITY_WARNING]


def test_param_request_read_by_name_and_by_index():
    p = Parts()
    by_name, = values_of(p.send(wire(gcs().param_request_read_encode(1, 1, b"FS_GCS_TIMEOUT", -1))))
    assert (by_name.param_id, by_name.param_value, by_name.param_index) == ("FS_GCS_TIMEOUT", 5.0,
                                                                            INDEX["FS_GCS_TIMEOUT"])
    by_index, = values_of(p.send(wire(gcs().param_request_read_encode(1, 1, b"", INDEX["POS_KD"]))))
    assert (by_index.param_id, by_index.param_value) == ("POS_KD", outer_loop_in_file("smc")["POS_KD"])


def test_param_request_read_of_an_unknown_name_or_index_sends_nothing():
    p = Parts()
    assert values_of(p.send(wire(gcs().param_request_read_encode(1, 1, b"NO_SUCH", -1)))) == []
    assert values_of(p.send(wire(gcs().param_request_read_encode(1, 1, b"", len(PARAMS))))) == []


def test_param_set_in_range_is_stored_as_float32_and_echoed():
    p = Parts()
    echo, = values_of(p.send(param_set("MIS_CRUISE_SPD", 0.7)))
    assert echo.param_id == "MIS_CRUISE_SPD" and echo.param_value == f32(0.7)
    assert p.store.values["MIS_CRUISE_SPD"] == f32(0.7) != 0.7
    assert echo.param_index == INDEX["MIS_CRUISE_SPD"] and echo.param_count == len(PARAMS)


@pytest.mark.parametrize("name,value,why", [("MIS_CRUISE_SPD", 50.0, "outside"), ("FS_TILT_MAX", -1.0, "outside"),
                                            ("POS_KP", math.nan, "finite"), ("SMC_K1", math.inf, "finite"),
                                            ("FS_GCS_ACTION", -1.0, "outside"), ("FS_GCS_ACTION", 2.0, "outside"),
                                            ("CTRL_TYPE", 3.0, "outside")])
def test_a_refused_param_set_is_answered_with_the_old_value_and_the_reason(name, value, why):
    p = Parts()
    old = p.store.values[name]
    sent = p.send(param_set(name, value, INT32 if name in ("FS_GCS_ACTION", "CTRL_TYPE") else REAL32))
    echo, = values_of(sent)
    assert echo.param_id == name and held(echo) == old and p.store.values[name] == old
    assert [t for t, s in p.texts if "PARAM_SET refused" in t and why in t and s == mav.MAV_SEVERITY_WARNING]


def test_a_param_set_of_an_unknown_name_is_refused_with_a_statustext():
    p = Parts()
    assert values_of(p.send(param_set("NO_SUCH_PARAM", 1.0))) == []
    assert p.texts_with("PARAM_SET refused: unknown parameter NO_SUCH_PARAM")


def test_store_set_reasons_name_the_parameter():
    store = ParamStore("smc")
    assert "POS_KP" in store.set("POS_KP", 1e9)
    assert "unknown parameter" in store.set("NOPE", 1.0)
    assert store.set("POS_KP", 3.0) is None and store.values["POS_KP"] == 3.0


def test_a_parameter_change_takes_effect_at_the_next_flight():
    p = Parts(HOP)
    p.ready()
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == 0
    first = p.vehicle.flight.controller
    p.send(param_set("CTRL_TYPE", float(CONTROLLERS.index("pid")), INT32))
    p.send(param_set("POS_KP", 3.0))                      # after the switch, which brings pid's own POS_*
    assert p.vehicle.flight.controller is first                                          # this flight: unchanged
    assert first.gains.outer_loop.kp == outer_loop_in_file("smc")["POS_KP"] != 3.0
    assert first.name == "smc"
    p.follow_until(lambda: p.vehicle.flight is None)
    p.feed(p.vehicle.sample)
    assert p.vehicle.set_mode(SUB_MISSION) and p.vehicle.arm(p.now) == 0
    nxt = p.vehicle.flight.controller
    assert nxt.name == "pid" and nxt.gains.outer_loop.kp == 3.0


def test_autopilot_version_says_params_are_encoded_bytewise_not_by_c_cast():
    p = Parts()
    caps = p.tele.builders[mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION]().capabilities
    assert caps & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert not caps & mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_outer_loop_comes_from_the_flown_laws_own_gains_file(controller, tmp_path):
    """Each law's gains file has its own outer_loop (the study tunes it with the law); the FC
    flying ``controller`` takes its POS_* from that file, whichever law's file is read last."""
    from fc.control.gains import GAINS_DIR

    import re

    text = (GAINS_DIR / f"{controller}.yaml").read_text()
    own = tmp_path / f"{controller}.yaml"
    own.write_text(re.sub(r"(?m)^  kp: [^ ]+", "  kp: 7.5", text, count=1))
    assert "\n  kp: 7.5 " in own.read_text()
    store = ParamStore(controller, gains_path=own)
    assert store.values["POS_KP"] == 7.5 and store.values["CTRL_TYPE"] == CONTROLLERS.index(controller)
