"""GIVEN the simulator's lockstep server WHEN the same datagrams drive it with the compiled
period (sitl.kernel.lockstep_step) and with the Python one THEN it sends the same bytes,
ends in the same state and counts the same events: lift-off, flight, duplicates, commands
out of range, stamps from the future, a touchdown and a crash."""
from __future__ import annotations

import numpy as np

from quadlib import simlink
from quadlib.vehicle import load_vehicle
from sitl.server import LockstepServer, ServerOptions
from sitl.world import SimVehicle

P = load_vehicle()
HOVER = P.hover_rotor_speed_rad_s / P.max_rotor_speed_rad_s


def commands(k):
    if k < 60:
        return (0.8,) * 4                                  # lift off
    if k < 200:
        return (HOVER, HOVER * 0.99, HOVER, HOVER * 1.01)   # roll and yaw
    if k == 210:
        return (1.5, -0.1, float("nan"), HOVER)            # warned about, then clamped
    if k < 400:
        return (HOVER * 0.97,) * 4                          # sink to a touchdown
    return (0.05,) * 4                                      # fall from the next hop: a crash


def drive(compiled: bool, steps: int = 700, params=P):
    srv = LockstepServer(SimVehicle(params, start_position_m=(3.0, 0.0, 0.0)), sock=None, options=ServerOptions(),
                         log=open("/dev/null", "w"))
    srv._compiled = compiled
    sent = []
    srv._send = sent.append
    fc = simlink.new_mavlink(1, 1)
    for k in range(steps):
        stamp = srv.t_us
        if 430 <= k < 480:
            c = (1.0,) * 4                                  # climb again before the fall
        else:
            c = commands(k)
        srv.handle_datagram(simlink.encode_controls(fc, stamp, simlink.f32s(c)), ("127.0.0.1", 1))
        if k % 50 == 7:
            srv.handle_datagram(simlink.encode_controls(fc, stamp, simlink.f32s(c)), ("127.0.0.1", 1))  # duplicate
        if k % 97 == 3:
            srv.handle_datagram(simlink.encode_controls(fc, srv.t_us + 4000, (0.5,) * 4), ("127.0.0.1", 1))
    return sent, srv.vehicle.x.copy(), srv.vehicle.contact, dict(srv.counts), srv.mav.seq


def test_compiled_period_sends_the_python_periods_bytes():
    fast, plain = drive(True), drive(False)
    assert fast[0] == plain[0] and np.array_equal(fast[1], plain[1])
    assert fast[2:] == plain[2:]
    assert fast[2].name == "CRASHED" and fast[3]["duplicate"] == 14 and fast[3]["steps"] == 700
    assert {"clamped", "nonfinite", "future"} <= fast[3].keys()


def test_compiled_period_with_motor_lag_sends_the_python_periods_bytes():
    lagged = P.replace(motor_time_constant_s=0.03)     # rotor speeds are states then
    fast, plain = drive(True, 300, lagged), drive(False, 300, lagged)
    assert fast[0] == plain[0] and np.array_equal(fast[1], plain[1]) and fast[2:] == plain[2:]
    assert fast[1][13] != 0.0 and fast[2].name == "AIRBORNE"
