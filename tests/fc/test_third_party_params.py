"""GIVEN a real sitl + fc pair WHEN MAVSDK (the PyPI ``mavsdk`` package) and MAVProxy 1.8 (through
its prompt) read and write parameters THEN they get PX4's encoding — an INT32 parameter such as
CTRL_TYPE carried bytewise (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), a REAL32 as its
float — so CTRL_TYPE reads 2, a write of 0 or 1 takes effect and reads back, as checked with raw
pymavlink decoding the bytes with struct; an out-of-range write is refused (the old value echoed,
a STATUSTEXT saying why) and each client reports the failure; and MAVProxy has every parameter
within 3 s of coming up."""
from __future__ import annotations

import re
import struct

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.param import Param, ParamError, ParamResult
from pymavlink.dialects.v20 import common as mav

from tests import mavproxy
from tests.pairs import pair
from tests.rawgcs import RawGCS

PARAM_COUNT = 52       # the README's Parameters list by hand: 1 + 12 SMC + 8 BS + 13 PID + 5 POS + 5 MIS + 6 FS + RTL + COM


def read_raw(instance: int, name: str):
    """(value decoded bytewise with struct, param_type, the float field's four bytes) of ``name``
    by PARAM_REQUEST_READ over raw pymavlink."""
    g = RawGCS(instance)
    try:
        g.send("param_request_read", *g.target, name.encode(), -1)
        m = g.expect("PARAM_VALUE", lambda m: m.param_id == name, 5.0, name)
    finally:
        g.close()
    raw = struct.pack("<f", m.param_value)
    value = struct.unpack("<i", raw)[0] if m.param_type == mav.MAV_PARAM_TYPE_INT32 else m.param_value
    return value, m.param_type, raw


def test_mavsdk_reads_and_sets_int32_parameters_and_reads_floats(tmp_path, instance):
    with pair(instance, tmp_path, connect=False):     # the default controller: SMC, CTRL_TYPE 2
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        sdk.add_any_connection(f"udpin://0.0.0.0:{14550 + 10 * instance}")
        system = sdk.first_autopilot(20.0)
        assert system is not None
        param = Param(system)
        try:
            assert param.get_param_int("CTRL_TYPE") == 2
            param.set_param_int("CTRL_TYPE", 0)
            assert param.get_param_int("CTRL_TYPE") == 0
            param.set_param_int("FS_GCS_ACTION", 1)
            assert param.get_param_int("FS_GCS_ACTION") == 1
            assert param.get_param_float("MIS_CRUISE_SPD") == 1.0           # README default
            param.set_param_float("MIS_CRUISE_SPD", 0.75)
            assert param.get_param_float("MIS_CRUISE_SPD") == 0.75
            param.set_param_int("CTRL_TYPE", 2)
            assert param.get_param_int("CTRL_TYPE") == 2
            # refused: out of range by the FC (its echo keeps 2: MAVSDK retries, then gives up);
            # of the other type by MAVSDK itself, which knows each parameter's type from the FC
            with pytest.raises(ParamError) as refused:
                param.set_param_int("CTRL_TYPE", 7)
            assert refused.value.result == ParamResult.TIMEOUT and param.get_param_int("CTRL_TYPE") == 2
            with pytest.raises(ParamError) as wrong:
                param.set_param_float("CTRL_TYPE", 1.0)
            assert wrong.value.result == ParamResult.WRONG_TYPE
        finally:
            del param, system
            sdk.destroy()
        # what the FC holds, by raw pymavlink and struct: the int32's bytes in the float field
        assert read_raw(instance, "CTRL_TYPE") == (2, mav.MAV_PARAM_TYPE_INT32, b"\x02\x00\x00\x00")
        assert read_raw(instance, "FS_GCS_ACTION")[:2] == (1, mav.MAV_PARAM_TYPE_INT32)
        assert read_raw(instance, "MIS_CRUISE_SPD")[:2] == (0.75, mav.MAV_PARAM_TYPE_REAL32)


def test_mavproxy_shows_ctrl_type_2_and_its_param_set_takes_effect(tmp_path, instance):
    with pair(instance, tmp_path, connect=False):
        # each step waits for what MAVProxy printed, not for a fixed time (a loaded machine is slow)
        lines = mavproxy.timed_session(14550 + 10 * instance, [
            (f"Received {PARAM_COUNT} parameters", "param show CTRL_TYPE"),
            (r"CTRL_TYPE\s+2\s*$", "param set CTRL_TYPE 1"), (2.0, "param show CTRL_TYPE"),
            (r"CTRL_TYPE\s+1\s*$", "param set CTRL_TYPE 7"),
            ("Failed to set CTRL_TYPE to 7", "param show CTRL_TYPE"), (2.0, "")], tmp_path,
            modules=mavproxy.MODULES + ",param")
        out = "\n".join(text for _, text in lines)
        assert read_raw(instance, "CTRL_TYPE")[:2] == (1, mav.MAV_PARAM_TYPE_INT32)
    shown = re.findall(r"^.*CTRL_TYPE\s+(\S+)\s*$", out, re.MULTILINE)
    assert shown == ["2", "1", "1"], out                                   # 7 is refused: still 1
    assert "PARAM_SET refused: CTRL_TYPE = 7 is outside [0, 2]" in out and "Failed to set CTRL_TYPE to 7" in out, out
    assert f"Received {PARAM_COUNT} parameters" in out, out


def test_mavproxy_has_every_parameter_within_3_s_of_coming_up(tmp_path, instance):
    """MAVProxy's ftp module not loaded (tests/fc/test_mavftp.py times it loaded): MAVProxy then
    asks with PARAM_REQUEST_LIST on its second 1 Hz check. Counted from its "Connect" line, when it is up
    and listening: the Python start before it (0.5-1 s, more on a loaded machine) is MAVProxy's own."""
    with pair(instance, tmp_path):
        lines = mavproxy.timed_lines(14550 + 10 * instance, f"Received {PARAM_COUNT} parameters", tmp_path,
                                     modules=mavproxy.MODULES + ",param")
    t_up = next((t for t, ln in lines if ln.startswith("Connect ")), None)
    t_all = next((t for t, ln in lines if f"Received {PARAM_COUNT} parameters" in ln), None)
    assert t_up is not None and t_all is not None, lines
    assert t_all - t_up <= 3.0, lines
