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
from dataclasses import dataclass

SIM_PORT_BASE = 9002
SIM_SYSTEM_ID = 1
SIM_COMPONENT_ID = 25          # MAV_COMP_ID_USER1: the vehicle simulator
FC_COMPONENT_ID = 1            # MAV_COMP_ID_AUTOPILOT1
LOCKSTEP_FLAG = 1
QUALITY_OK = 100
QUALITY_CRASHED = -1


def sim_port(instance: int) -> int:
    """UDP port the simulator of ``--instance I`` binds on 127.0.0.1."""
    return SIM_PORT_BASE + 10 * instance


_F32 = struct.Struct("<f")


def f32(v: float) -> float:
    """The value a float32 MAVLink field carries (round to nearest, as pymavlink packs)."""
    return _F32.unpack(_F32.pack(v))[0]


@dataclass(frozen=True)
class VehicleSample:
    """What the simulator reports each control period, already rounded to float32."""

    time_usec: int
    pos_ned_m: tuple
    vel_ned_m_s: tuple
    q_ned_frd: tuple          # (w, x, y, z), body FRD → NED
    rates_frd_rad_s: tuple    # body rates (p, q, r) in FRD
    landed: bool
    crashed: bool
