"""Who may change the vehicle: the gate every ground-station message passes before the
mission server, the parameter server or the command table sees it.

A *write* is any message that changes the vehicle, its mission, its parameters, its
telemetry or its signing key: COMMAND_LONG and COMMAND_INT (but the three that only ask
for a message), SET_MODE, SET_POSITION_TARGET_LOCAL_NED (offboard setpoints), PARAM_SET, the
mission writes and SETUP_SIGNING. Reads —
parameter and mission downloads, message requests, heartbeats — always pass, so
telemetry flows to every ground station.

- **With a signing key** (``--signing-key FILE`` or SETUP_SIGNING), only a write signed
  with that key passes (MAVLink 2 signing: pymavlink checks the signature and the
  per-stream timestamps, so a replay fails too). An unsigned or wrongly signed one is
  refused in the protocol's own way: COMMAND_ACK DENIED, PARAM_VALUE with the value held,
  MISSION_ACK DENIED, and a STATUSTEXT saying why.
- **Without a key**, every ground station may write while the vehicle is disarmed, as
  today on loopback. The one whose write armed the vehicle is *in control* of that
  flight: another ground station's writes are refused until the vehicle disarms, unless
  the one in control has been silent for CONTROL_SILENCE_S (a dead ground station must
  not leave a flight nobody can land).

A ground station is its address and its MAVLink (system, component). SETUP_SIGNING sets,
changes or (all-zero key, zero timestamp) removes the key: signed with the current key,
or with no key set while the vehicle is disarmed (MAVProxy's ``signing setup``).
Plain object, no sockets: built with the callables the refusals go out through.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import common as mav

from quadlib import signing

CONTROL_SILENCE_S = 5.0      # the ground station in control unheard this long: another may take over
TEXT_EVERY_S = 1.0           # refusals are each acknowledged, but told in a STATUSTEXT at most this often, in all
READ_COMMANDS = frozenset({mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                           mav.MAV_CMD_GET_HOME_POSITION})
WRITES = frozenset({"COMMAND_LONG", "COMMAND_INT", "SET_MODE", "SET_POSITION_TARGET_LOCAL_NED", "PARAM_SET", "MISSION_COUNT", "MISSION_ITEM",
                    "MISSION_ITEM_INT", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT", "MISSION_WRITE_PARTIAL_LIST",
                    "SETUP_SIGNING"})
MISSION_ACKED = frozenset({"MISSION_COUNT", "MISSION_CLEAR_ALL", "MISSION_WRITE_PARTIAL_LIST"})


def is_write(msg) -> bool:
    kind = msg.get_type()
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        return msg.command not in READ_COMMANDS
    return kind in WRITES


def peer_of(msg, addr) -> tuple:
    """A ground station: (its address, its MAVLink system id, its component id)."""
    return (tuple(addr), msg.get_srcSystem(), msg.get_srcComponent())


def describe(peer) -> str:
    (host, port), system, component = peer
    return f"{system}/{component} at {host}:{port}"


class Authority:
    """``admit(msg, addr, now)`` before the services, ``after(msg, addr, now, was_armed)``
    once they handled it. Built with:

    - ``codec``: the FC's pymavlink MAVLink object for the ground-station link (signing is
      set on it, so outgoing telemetry is signed too);
    - ``vehicle``: anything with ``armed``;
    - ``ack(command, result, src)``, ``param_echo(name)``, ``mission_ack(peer, result, type)``,
      ``text(message, severity)``: where refusals go.
    """

    def __init__(self, codec, vehicle, *, ack, param_echo, mission_ack, text, key: bytes | None = None):
        self.codec, self.vehicle = codec, vehicle
        self.ack, self.param_echo, self.mission_ack, self.text = ack, param_echo, mission_ack, text
        self.in_control: tuple | None = None
        self.control_heard_s = 0.0
        self._told_s, self._untold = -1e9, 0
        self.refused = 0            # writes refused here, for the tests and the exit line
        if key is not None:
            signing.enable(codec, key)

    @property
    def signed(self) -> bool:
        """Whether a key is set: writes must then be signed with it."""
        return self.codec.signing.secret_key is not None

    def admit(self, msg, addr, now: float) -> bool:
        """True: let the services handle ``msg``; False: it was refused or served here."""
        peer = peer_of(msg, addr)
        if not self.vehicle.armed:
            self.in_control = None
        elif peer == self.in_control:
            self.control_heard_s = now
        if msg.get_type() == "SETUP_SIGNING":
            self._setup_signing(msg, peer, now)
            return False
        if not is_write(msg):
            return True
        if self.signed:
            if msg.get_signed():
                return True
            why = "its signature is wrong or replayed" if signing.signed_frame(msg) else "it is not signed"
            self._refuse(msg, peer, now, f"{why}, and this flight controller obeys only messages signed with its key")
            return False
        if self.in_control is None or peer == self.in_control:
            return True
        silent_s = now - self.control_heard_s
        if silent_s <= CONTROL_SILENCE_S:
            self._refuse(msg, peer, now, f"ground station {describe(self.in_control)} is in control of this flight")
            return False
        self.text(f"ground station {describe(peer)} takes control: {describe(self.in_control)} silent for "
                  f"{silent_s:.0f} s", mav.MAV_SEVERITY_WARNING)
        self.in_control, self.control_heard_s = peer, now
        return True

    def after(self, msg, addr, now: float, was_armed: bool) -> None:
        """The write that armed the vehicle names the ground station in control."""
        if not was_armed and self.vehicle.armed:
            self.in_control, self.control_heard_s = peer_of(msg, addr), now

    def heard_from_trusted(self, msgs, addr) -> bool:
        """Whether ``msgs`` (one datagram from ``addr``) may count as the ground station being
        heard (the GCS-loss failsafe, and being kept among the telemetry peers): with a key,
        only a signed message does; without, in a flight only the one in control's."""
        if self.signed:
            return any(m.get_signed() for m in msgs)
        return (self.in_control is None or not self.vehicle.armed
                or any(peer_of(m, addr) == self.in_control for m in msgs))

    # -- refusals ----------------------------------------------------------------------
    def _refuse(self, msg, peer, now: float, why: str) -> None:
        self.refused += 1
        kind = msg.get_type()
        what = f"command {msg.command}" if kind in ("COMMAND_LONG", "COMMAND_INT") else kind
        if now - self._told_s >= TEXT_EVERY_S:   # one text a second in all: rotating ids cannot flood the loop
            more = f" ({self._untold} more refused since the last)" if self._untold else ""
            self._told_s, self._untold = now, 0
            self.text(f"{what} from {describe(peer)} refused: {why}{more}", mav.MAV_SEVERITY_WARNING)
        else:
            self._untold += 1
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self.ack(msg.command, mav.MAV_RESULT_DENIED, msg)
        elif kind == "PARAM_SET":
            self.param_echo(msg.param_id)
        elif kind in MISSION_ACKED:
            self.mission_ack(peer[1:], mav.MAV_MISSION_DENIED, getattr(msg, "mission_type", 0))

    def _setup_signing(self, msg, peer, now: float) -> None:
        key = bytes(msg.secret_key)   # uint8_t[32]: pymavlink gives a list of ints
        remove = not any(key) and msg.initial_timestamp == 0
        if self.signed and not msg.get_signed():
            self._refuse(msg, peer, now, "a new key must be signed with the current one")
        elif not self.signed and self.vehicle.armed:
            self._refuse(msg, peer, now, "signing cannot be set up while armed")
        elif len(key) != signing.KEY_BYTES or msg.initial_timestamp > signing.timestamp_now() + signing.FUTURE_LIMIT:
            self._refuse(msg, peer, now, f"the key must have {signing.KEY_BYTES} bytes and the timestamp "
                                         f"be at most an hour ahead of this clock")
        elif remove:
            if self.signed:
                signing.disable(self.codec)
                self.text(f"signing removed by {describe(peer)}: unsigned commands are obeyed again",
                          mav.MAV_SEVERITY_WARNING)
        else:
            changed = self.signed
            signing.enable(self.codec, key, initial_timestamp=msg.initial_timestamp)
            self.text(f"signing key {'changed' if changed else 'set'} by {describe(peer)}: only signed commands "
                      f"are obeyed", mav.MAV_SEVERITY_NOTICE)
