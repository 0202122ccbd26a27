"""``python -m fc``: the flight controller as its own process (see fc.autopilot)."""
from __future__ import annotations

import argparse
import math
import socket
import sys
from pathlib import Path

from fc.autopilot import Autopilot, InstanceBusy, Options, parse_endpoint, warm_up
from fc.param_store import ParamStore
from quadlib.config import ConfigError
from quadlib.lifecycle import exit_now, on_stop, pin_to_cpu
from quadlib.mission import Home
from quadlib.params import CONTROLLERS
from quadlib.signing import read_key
from quadlib.simlink import CONTROL_HZ, gcs_port, sim_port
from quadlib.spin import spin_for
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m fc", description=__doc__)
    p.add_argument("--instance", type=int, default=0, help="simulator at udp 9002+10*I, GCS at 14550+10*I")
    p.add_argument("--controller", choices=CONTROLLERS, default="smc")
    p.add_argument("--gains", help="gains YAML for --controller (default fc/gains/<controller>.yaml)")
    p.add_argument("--vehicle", default=str(DEFAULT_VEHICLE), help="the controller's model of the vehicle")
    p.add_argument("--control-hz", type=float, default=CONTROL_HZ, help=f"must match the simulator's (default {CONTROL_HZ:g})")
    p.add_argument("--sysid", type=int, default=1, help="MAVLink system id (default 1)")
    p.add_argument("--out", action="append", default=[], metavar="URL", help="extra GCS endpoint udp:HOST:PORT")
    p.add_argument("--no-default-gcs", action="store_true", help="do not send to 127.0.0.1:14550+10*I")
    p.add_argument("--home", default="43.5867,13.5150,100", metavar="LAT,LON,ALT",
                   help="home: latitude, longitude (deg), altitude AMSL (m)")
    p.add_argument("--exit-with-parent", action="store_true", help="stop when the launching process dies")
    p.add_argument("--cpu", type=int, help="run on this CPU only, waiting on the socket without spinning "
                                           "(give the simulator the same one: quadlib.spin)")
    p.add_argument("--log-dir", default="runs/fc", help="flight logs go to LOG_DIR/instanceI/ (default runs/fc)")
    p.add_argument("--listen", default="127.0.0.1", metavar="ADDR",
                   help="address the ground-station port binds (default loopback; 0.0.0.0 for every interface)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing: FILE holds a passphrase (as MAVProxy's 'signing key PASSPHRASE'); "
                        "only commands, modes, parameter and mission writes signed with it are obeyed")
    args = p.parse_args(argv)
    try:
        outs = [parse_endpoint(u) for u in args.out]
        lat, lon, alt = (float(v) for v in args.home.split(","))
        if not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(alt)):
            raise ValueError(f"--home {args.home!r} is out of range")
        if not 1 <= args.sysid <= 250:
            raise ValueError(f"--sysid {args.sysid} must be in 1..250")
        if not (args.control_hz > 0 and math.isfinite(args.control_hz)):
            raise ValueError(f"--control-hz must be positive, got {args.control_hz}")
        try:
            socket.inet_aton(args.listen)
        except OSError:
            raise ValueError(f"--listen {args.listen!r} is not an IPv4 address") from None
        if args.cpu is not None:
            pin_to_cpu(args.cpu)
        store = ParamStore(args.controller, args.gains)
        model = load_vehicle(args.vehicle)
        key = read_key(args.signing_key) if args.signing_key else None
    except (ConfigError, ValueError) as exc:
        print(f"fc: {exc}", file=sys.stderr)
        return 2
    opt = Options(instance=args.instance, system_id=args.sysid, outs=outs, home=Home(lat, lon, alt),
                  log_dir=Path(args.log_dir), gcs_default=not args.no_default_gcs, control_hz=args.control_hz,
                  spin_s=spin_for(args.cpu), listen=args.listen, signing_key=key)
    if not args.listen.startswith("127.") and key is None:
        print(f"fc: warning: listening on {args.listen} without --signing-key: any host that reaches this "
              f"machine can command the vehicle", file=sys.stderr, flush=True)
    warm_up()  # before binding: a peer that reaches us never waits on the compiler
    try:
        ap = Autopilot(model, store, opt)
    except InstanceBusy as exc:
        print(f"fc: {exc}", file=sys.stderr)
        return 2

    on_stop(lambda: setattr(ap, "running", False), args.exit_with_parent)
    print(f"fc: instance {args.instance}, {args.controller}, simulator udp 127.0.0.1:{sim_port(args.instance)}, "
          f"ground stations udp 127.0.0.1:{gcs_port(args.instance)} (listening on "
          f"{ap.gcs_sock.getsockname()[1]}{', MAVLink 2 signing required' if key else ''})",
          file=sys.stderr, flush=True)
    ap.run()
    counts = ", ".join(f"{k} {v}" for k, v in sorted(ap.counts.items())) or "no send or receive errors"
    print(f"fc: stopped after {ap.vehicle.flights_flown} flights ({counts}; {ap.authority.refused} writes "
          f"refused)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    exit_now(main())
