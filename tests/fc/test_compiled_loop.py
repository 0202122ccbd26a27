"""GIVEN the flight controller's loop and the simulator's, blocking as gcs runs them (pinned
together), each in a thread of this process on real loopback sockets of a claimed instance,
and a ground station (gcs.link) flying the figure-8 WHEN the FC flies its path legs in its
compiled loop (fc.lockstep.serve_leg: answered and sent without the interpreter) THEN the
flight's log is the in-process loop's bit for bit, through every mission item it reaches
there, a log that fills up mid-leg (a small first log), and the landing, the simulator's loop
compiled too or not; the loop took most
steps (it is what flew), handing back what was not its to do; and the simulator received
the answers the interpreter's loop sends, their MAVLink sequence unbroken."""
from __future__ import annotations

import socket
import threading

import numpy as np
import pytest

from fc import flight as flight_module
from fc.autopilot import Autopilot, Options
from fc.autopilot import warm_up as fc_warm_up
from fc.param_store import ParamStore
from gcs import fly as flying
from gcs.link import Link
from gcs.missionfile import load
from harness.bench import in_process
from quadlib import frames, simlink, udp
from quadlib.simlink import gcs_port, sim_port
from quadlib.vehicle import load_vehicle
from sitl import kernel as sim_kernel
from sitl.server import LockstepServer, ServerOptions
from sitl.world import SimVehicle
from tests.paths import ROOT

pytestmark = pytest.mark.skipif(not udp.AVAILABLE, reason="the compiled loops need numba's JIT")


def fly(tmp_path, instance, serving: bool, sim_serving: bool = False):
    """(summary, log, serve's answers, rows each serve took, what the simulator received:
    with ``sim_serving``, its own loop compiled too, as gcs runs it, nothing is recorded)."""
    fc_warm_up()       # as each process does before it binds: no flight waits on the compiler
    sim_kernel.warm_up()
    mission = load(ROOT / "missions" / "figure8.yaml")
    params = load_vehicle()
    sim_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sim_sock.bind(("127.0.0.1", sim_port(instance)))
    sim = LockstepServer(SimVehicle(params, start_position_m=frames.pos_ned_to_enu(*mission.start_ned),
                                    start_yaw_rad=0.0), sim_sock, ServerOptions(spin_s=0.0),
                         log=open("/dev/null", "w"))
    sim._serving = sim_serving     # else every datagram through handle_datagram, recorded
    received = []
    handle = sim.handle_datagram
    sim.handle_datagram = lambda data, addr: received.append(data) or handle(data, addr)
    ap = Autopilot(params, ParamStore("smc"), Options(instance=instance, log_dir=tmp_path, spin_s=0.0),
                   log=open("/dev/null", "w"))
    calls, taken = [], []
    serve = ap.vehicle.serve

    def counted(end, fd, buffers, sim_addr, until_s):
        before = ap.vehicle.flight._n if ap.vehicle.flight is not None else 0
        r = serve(end, fd, buffers, sim_addr, until_s)
        if r is not None:
            calls.append(r[0])
            taken.append(ap.vehicle.flight._n - before if ap.vehicle.flight is not None else 0)
        return r

    ap.vehicle.serve = counted if serving else (lambda *args: None)
    threads = [threading.Thread(target=sim.run, daemon=True), threading.Thread(target=ap.run, daemon=True)]
    for t in threads:
        t.start()
    link = Link(f"udpin:127.0.0.1:{gcs_port(instance)}", timeout_s=30)
    try:
        link.wait_ready()
        summary, data = flying.fly(link, mission, "smc")
    finally:
        link.close()
        sim.running = ap.running = False
        for t in threads:
            t.join(timeout=5)
        sim_sock.close()
        ap.sim_sock.close()
        ap.gcs_sock.close()
    assert not any(t.is_alive() for t in threads)
    return summary, data, calls, taken, received


def answers(received: list) -> list:
    """The HIL_ACTUATOR_CONTROLS the simulator received, once each (a state sent again is
    answered again), as (time_usec, controls); their MAVLink sequence, the FC's heartbeats to
    the simulator counted in it, has no gap."""
    mav = simlink.new_mavlink(255, 190)
    frames_in = [m for k, data in enumerate(received) if k == 0 or data != received[k - 1]   # an answer sent again
                 for m in simlink.parse_datagram(mav, data)[0]]
    seqs = [m.get_seq() for m in frames_in]
    assert all((b - a) % 256 == 1 for a, b in zip(seqs, seqs[1:])), [
        (frames_in[k].get_type(), seqs[k], seqs[k + 1]) for k in range(len(seqs) - 1) if (seqs[k + 1] - seqs[k]) % 256 != 1]
    got = [(m.time_usec, tuple(m.controls[:4])) for m in frames_in if m.get_type() == "HIL_ACTUATOR_CONTROLS"]
    return [g for k, g in enumerate(got) if k == 0 or g != got[k - 1]]


@pytest.mark.parametrize("log_rows", [flight_module.LOG_ROWS, 1000])
def test_the_fcs_compiled_loop_flies_the_in_process_loops_bits(tmp_path, instance, monkeypatch, log_rows):
    monkeypatch.setattr(flight_module, "LOG_ROWS", log_rows)
    summary, data, calls, taken, received = fly(tmp_path, instance, True)
    _, expected = in_process(load(ROOT / "missions" / "figure8.yaml"), "smc")
    assert summary["outcome"] == "COMPLETED" and data.shape == expected.shape
    assert np.array_equal(data, expected)
    steps = len(expected)
    assert sum(taken) > steps / 2                   # two thirds of the figure-8 are path legs
    assert {udp.LEFT, udp.DUE, udp.TAIL} <= set(calls)  # a take-off/landing state, chores, an item reached
    assert (udp.FULL in calls) == (log_rows < steps)
    if log_rows < steps:
        both = fly(tmp_path / "both", instance, True, sim_serving=True)   # as gcs runs a pair
        assert both[0]["outcome"] == "COMPLETED" and np.array_equal(both[1], expected)
        return
    plain = fly(tmp_path / "plain", instance, False)
    assert plain[2] == [] and np.array_equal(plain[1], expected)
    assert answers(received) == answers(plain[4]) and len(answers(received)) == steps - 1   # the touchdown ends it
