"""``python -m sitl``: the simulated vehicle as its own process, lockstep over MAVLink."""
from __future__ import annotations

import argparse
import math
import socket
import sys

from quadlib.config import ConfigError
from quadlib.lifecycle import exit_now, on_stop, pin_to_cpu
from quadlib.simlink import CONTROL_HZ, PHYSICS_HZ, sim_port
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle
from quadlib import frames
from quadlib.spin import spin_for
from sitl.server import LockstepServer, ServerOptions
from sitl import kernel
from sitl.world import SimVehicle


def _triple(text: str) -> tuple:
    parts = text.split(",")
    vals = tuple(float(p) for p in parts)
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected N,E,D in metres, got {text!r}")
    return vals


def _rate(text: str) -> float:
    v = float(text)
    if not (v > 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def parse_args(argv):
    p = argparse.ArgumentParser(prog="python -m sitl", description=__doc__)
    p.add_argument("--instance", type=int, default=0, help="binds UDP 127.0.0.1:9002+10*I (default 0)")
    p.add_argument("--vehicle", default=str(DEFAULT_VEHICLE), help="vehicle YAML (default: OS4)")
    p.add_argument("--physics-hz", type=_rate, default=PHYSICS_HZ, help=f"RK4 rate (default {PHYSICS_HZ:g})")
    p.add_argument("--control-hz", type=_rate, default=CONTROL_HZ, help=f"lockstep control rate (default {CONTROL_HZ:g})")
    p.add_argument("--speedup", type=float, default=0.0, help="1 = real time, 0 = as fast as possible (default)")
    p.add_argument("--start-ned", type=_triple, default=(0.0, 0.0, 0.0), metavar="N,E,D",
                   help="initial position, m, local NED (default 0,0,0)")
    p.add_argument("--start-yaw-deg", type=float, default=90.0,
                   help="initial NED heading, deg (default 90: facing East, the paper's ψ = 0)")
    p.add_argument("--resend-ms", type=_rate, default=10.0, help="re-send the state after this silence (default 10)")
    p.add_argument("--loss", type=float, default=0.0, help="inject datagram loss in [0, 1) both ways (testing)")
    p.add_argument("--loss-seed", type=int, default=0)
    p.add_argument("--exit-with-parent", action="store_true", help="stop when the launching process dies")
    p.add_argument("--cpu", type=int, help="run on this CPU only, waiting on the socket without spinning "
                                           "(give the flight controller the same one: quadlib.spin)")
    args = p.parse_args(argv)
    if not 0.0 <= args.loss < 1.0:
        p.error(f"--loss must be in [0, 1), got {args.loss}")
    if not (args.speedup >= 0 and math.isfinite(args.speedup)):
        p.error(f"--speedup must be 0 or positive, got {args.speedup}")
    return args


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        params = load_vehicle(args.vehicle)
        if args.cpu is not None:
            pin_to_cpu(args.cpu)
    except (ConfigError, ValueError) as exc:
        print(f"sitl: {exc}", file=sys.stderr)
        return 2
    start = frames.pos_ned_to_enu(*args.start_ned)
    yaw = math.pi / 2 - math.radians(args.start_yaw_deg)
    vehicle = SimVehicle(params, start_position_m=start, start_yaw_rad=yaw, physics_hz=args.physics_hz)
    kernel.warm_up()  # before binding: a peer that reaches us never waits on the compiler
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    port = sim_port(args.instance)
    try:
        sock.bind(("127.0.0.1", port))
    except OSError as exc:
        print(f"sitl: cannot bind 127.0.0.1:{port} ({exc.strerror}); is another instance running?", file=sys.stderr)
        return 2
    server = LockstepServer(vehicle, sock, ServerOptions(control_hz=args.control_hz, speedup=args.speedup,
                                                         resend_s=args.resend_ms / 1000.0, loss=args.loss,
                                                         loss_seed=args.loss_seed,
                                                         spin_s=spin_for(args.cpu)))

    on_stop(lambda: setattr(server, "running", False), args.exit_with_parent)
    print(f"sitl: instance {args.instance} on udp 127.0.0.1:{port}, physics {args.physics_hz:g} Hz, "
          f"control {args.control_hz:g} Hz", file=sys.stderr, flush=True)
    server.run()
    counts = ", ".join(f"{k} {v}" for k, v in sorted(server.counts.items()))
    print(f"sitl: stopped at t={server.t_us / 1e6:.3f}s ({counts})", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    exit_now(main())
