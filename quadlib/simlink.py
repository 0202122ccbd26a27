"""The contract between the simulator and the flight controller (MAVLink over UDP).

Simulator → FC, one UDP datagram per control period: ODOMETRY (float32 state, NED/FRD,
stamped with simulated time) followed by EXTENDED_SYS_STATE (landed state). ODOMETRY's
``quality`` is −1 once the vehicle has crashed. FC → simulator: HIL_ACTUATOR_CONTROLS
with controls[0..3] = Ω_j/Ω_max for rotors 1..4 (1 front, 2 −y/right, 3 back, 4 +y/left),
``time_usec`` = the stamp of the state it answers, ``flags`` bit 0 = lockstep.

Reset between trials: COMMAND_LONG MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN (246) with
param1 = 1 addressed to the simulator (component SIM_COMPONENT_ID): the simulator
"reboots" the vehicle in place — initial state, time 0, generators re-seeded — answers
COMMAND_ACK (ACCEPTED) and sends the state at t = 0.
"""
from __future__ import annotations

import struct
from typing import NamedTuple

from quadlib import fastlink

CONTROL_HZ = 250.0             # the lockstep control rate both sides default to
PHYSICS_HZ = 1000.0            # the simulator's RK4 rate by default
SIM_PORT_BASE = 9002
SIM_SYSTEM_ID = 1
SIM_COMPONENT_ID = 25          # MAV_COMP_ID_USER1: the vehicle simulator
FC_COMPONENT_ID = 1            # MAV_COMP_ID_AUTOPILOT1
LOCKSTEP_FLAG = 1
QUALITY_OK = 100
QUALITY_CRASHED = -1


GCS_PORT_BASE = 14550         # where the FC sends to ground stations
FC_PORT_BASE = 18570          # where the FC listens for them


def sim_port(instance: int) -> int:
    """UDP port the simulator of ``--instance I`` binds on 127.0.0.1."""
    return SIM_PORT_BASE + 10 * instance


def gcs_port(instance: int) -> int:
    """UDP port the FC of ``--instance I`` sends telemetry to (QGC, MAVProxy, MAVSDK listen)."""
    return GCS_PORT_BASE + 10 * instance


def fc_port(instance: int) -> int:
    """UDP port the FC of ``--instance I`` receives ground-station traffic on."""
    return FC_PORT_BASE + 10 * instance


_F32 = struct.Struct("<f")


def f32(v: float) -> float:
    """The value a float32 MAVLink field carries (round to nearest, as pymavlink packs)."""
    return _F32.unpack(_F32.pack(v))[0]


_F32N = {n: struct.Struct(f"<{n}f") for n in range(1, 17)}


def f32s(values) -> tuple:
    """f32 of each value, in one struct round trip."""
    st = _F32N[len(values)]
    return st.unpack(st.pack(*values))


class VehicleSample(NamedTuple):
    """What the simulator reports each control period, already rounded to float32."""

    time_usec: int
    pos_ned_m: tuple
    vel_ned_m_s: tuple
    q_ned_frd: tuple          # (w, x, y, z), body FRD → NED
    rates_frd_rad_s: tuple    # body rates (p, q, r) in FRD
    landed: bool
    crashed: bool


def sample_from_state(time_usec: int, v, landed: bool, crashed: bool) -> VehicleSample:
    """The sample of quadlib.wire.get_state's values ``v`` (a list: NED position, velocity,
    quaternion, FRD rates)."""
    return VehicleSample(time_usec, (v[0], v[1], v[2]), (v[3], v[4], v[5]), (v[6], v[7], v[8], v[9]),
                         (v[10], v[11], v[12]), landed, crashed)   # positional, tuples written out: the cheapest


def new_mavlink(system_id: int, component_id: int):
    """A pymavlink MAVLink 2 codec that turns junk into bad-data messages, never exceptions."""
    from pymavlink.dialects.v20 import common as mavlink

    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.robust_parsing = True
    return mav


def parse_datagram(mav, data: bytes) -> tuple[list, int]:
    """(messages, bad) of one datagram: bad counts undecodable chunks (bad CRC, junk,
    unknown ids, a truncated tail). Each datagram is parsed on its own, so a broken one
    cannot spill into the next."""
    from pymavlink.dialects.v20 import common as mavlink

    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavlink.HEADER_LEN_V1 + 2
    try:
        msgs = mav.parse_buffer(data) or []
    except Exception:  # pymavlink raises on some corrupt headers even when robust
        return [], 1
    good = [m for m in msgs if m.get_type() != "BAD_DATA" and not m.get_type().startswith("UNKNOWN_")]
    leftover = len(mav.buf) - mav.buf_index > 0
    return good, len(msgs) - len(good) + leftover


_NAN21 = (float("nan"),) * 21
_LOCAL_NED = 1                  # MAV_FRAME_LOCAL_NED
_ESTIMATOR_NAIVE = 1            # MAV_ESTIMATOR_TYPE_NAIVE
ON_GROUND, IN_AIR = 1, 2        # MAV_LANDED_STATE


def encode_sample(mav, s: VehicleSample) -> bytes:
    """ODOMETRY + EXTENDED_SYS_STATE, concatenated in one datagram (quadlib.fastlink)."""
    odo = fastlink.frame(mav, fastlink.ODOMETRY, s.time_usec, *s.pos_ned_m, *s.q_ned_frd, *s.vel_ned_m_s,
                         *s.rates_frd_rad_s, *_NAN21, *_NAN21, _LOCAL_NED, _LOCAL_NED, 0, _ESTIMATOR_NAIVE,
                         QUALITY_CRASHED if s.crashed else QUALITY_OK)
    ext = fastlink.frame(mav, fastlink.EXT_STATE, 0, ON_GROUND if s.landed else IN_AIR)
    return odo + ext


def sample_from_fields(f, landed_state: int) -> VehicleSample:
    """The VehicleSample of ODOMETRY fields in wire order (fastlink.split)."""
    return VehicleSample(time_usec=f[0], pos_ned_m=f[1:4], vel_ned_m_s=f[8:11], q_ned_frd=f[4:8],
                         rates_frd_rad_s=f[11:14], landed=landed_state == ON_GROUND,
                         crashed=f[60] == QUALITY_CRASHED)


def decode_sample(odometry, landed_state: int) -> VehicleSample:
    """The VehicleSample an ODOMETRY message (pymavlink) and the landed state beside it carry."""
    o = odometry
    return VehicleSample(time_usec=o.time_usec, pos_ned_m=(o.x, o.y, o.z), vel_ned_m_s=(o.vx, o.vy, o.vz),
                         q_ned_frd=tuple(o.q), rates_frd_rad_s=(o.rollspeed, o.pitchspeed, o.yawspeed),
                         landed=landed_state == ON_GROUND, crashed=o.quality == QUALITY_CRASHED)


_ZEROS12 = (0.0,) * 12


def packed(mav, msg) -> bytes:
    """``msg`` framed by the pymavlink object ``mav`` (its ids, its signing), its sequence
    number counted as MAVLink.send counts it: ``msg.pack(mav)`` alone does not count, and
    frames that all carry one number read as 255 lost between each two to a ground station
    (pymavlink's mav_loss, QGroundControl's and MAVProxy's link statistics)."""
    data = bytes(msg.pack(mav))
    mav.seq = (mav.seq + 1) % 256
    return data


def encode_controls(mav, time_usec: int, controls) -> bytes:
    """HIL_ACTUATOR_CONTROLS answering the state stamped ``time_usec``."""
    return fastlink.frame(mav, fastlink.HIL_CONTROLS, time_usec, LOCKSTEP_FLAG, *controls, *_ZEROS12, 0)
