"""``python -m harness``: fly the figure-8 reference in process with each controller and
print the tracking indices (eq 45–48). No sockets: the quickest look at the laws."""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time

from fc.control import Controller, ControlModel, load_gains
from harness import references
from harness.closed_loop import fly
from quadlib.config import ConfigError
from quadlib.simlink import CONTROL_HZ
from quadlib.vehicle import DEFAULT_VEHICLE, load_vehicle


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m harness", description=__doc__)
    p.add_argument("--controller", choices=["smc", "backstepping", "pid", "all"], default="all")
    p.add_argument("--vehicle", default=str(DEFAULT_VEHICLE))
    p.add_argument("--period-s", type=float, default=25.0, help="one lap of the 8, s (default 25)")
    p.add_argument("--control-hz", type=float, default=CONTROL_HZ)
    p.add_argument("--ref-mode", type=int, choices=[0, 1], default=None,
                   help="POS_REF_MODE for every law: 0 command filter, 1 analytic (default: the gains files')")
    args = p.parse_args(argv)
    try:
        vehicle = load_vehicle(args.vehicle)
    except ConfigError as exc:
        print(f"harness: {exc}", file=sys.stderr)
        return 2
    model = ControlModel.from_params(vehicle)
    laws = ["smc", "backstepping", "pid"] if args.controller == "all" else [args.controller]
    ref = references.figure8(2 * math.pi / args.period_s)
    print(f"figure-8 x = 3 cos wt, y = 1.5 sin 2wt, z = 2 m, one lap of {args.period_s:g} s, from hover at (3, 0, 2)")
    print(f"{'controller':<13}{'axis':<6}{'IAE':>10}{'ISE':>10}{'ITAE':>10}{'ITSE':>10}   status")
    for law in laws:
        t0 = time.perf_counter()
        gains = load_gains(law)
        if args.ref_mode is not None:
            gains = dataclasses.replace(gains, outer_loop=dataclasses.replace(gains.outer_loop,
                                                                              ref_mode=float(args.ref_mode)))
        f = fly(vehicle, Controller(law, gains, model, 1.0 / args.control_hz), ref, args.period_s,
                start_position_m=(3.0, 0.0, 2.0))
        wall = time.perf_counter() - t0
        idx = f.indices()
        for axis in ("x", "y", "z", "total"):
            i = idx[axis]
            tail = f"   {f.status.name.lower()}, {args.period_s / wall:.0f}x real time" if axis == "total" else ""
            print(f"{law if axis == 'x' else '':<13}{axis:<6}{i['iae']:>10.4f}{i['ise']:>10.4f}"
                  f"{i['itae']:>10.4f}{i['itse']:>10.4f}{tail}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
