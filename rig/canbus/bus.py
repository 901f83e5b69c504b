"""Opening the node's bus: python-can `virtual`, our socketcand server, or `socketcan`.

- `virtual` (default): python-can's in-process bus; only threads of the same process
  see it (tests, scripts that embed the node).
- `socketcand`: the node serves the socketcand protocol on host:port (loopback by
  default) for clients in other processes (rig/canbus/socketcand.py).
- `socketcan`: a Linux CAN interface (real hardware, or vcan). The kernel sets the
  bit rate (`ip link set can0 type can bitrate 1000000`); python-can cannot. This
  path cannot be exercised on a kernel without AF_CAN (as the development machine).

python-can's `udp_multicast` is deliberately not offered: it puts frames on the
machine's network.
"""
from __future__ import annotations

from dataclasses import dataclass

import can

from rig.errors import RigError

INTERFACES = ("virtual", "socketcand", "socketcan")
#: Bits on the wire of one classic frame with 8 data bytes and an 11-bit ID, worst
#: case with bit stuffing (47 + 64 bits, + 24 stuff bits).
BITS_PER_FRAME = 135


@dataclass(frozen=True)
class BusOptions:
    interface: str = "virtual"
    channel: str = "can0"
    host: str = "127.0.0.1"
    port: int = 29536
    bitrate: int = 1_000_000

    def validated(self) -> "BusOptions":
        if self.interface not in INTERFACES:
            raise RigError("--interface", self.interface, " | ".join(INTERFACES))
        if not isinstance(self.channel, str) or not 1 <= len(self.channel) <= 16 \
                or any(c.isspace() or c in "<>" for c in self.channel):
            raise RigError("--channel", self.channel, "1-16 characters, no spaces or < >")
        if not isinstance(self.port, int) or not 0 <= self.port <= 65535:
            raise RigError("--port", self.port, "0 .. 65535 (0: any free port)")
        if not isinstance(self.bitrate, int) or not 10_000 <= self.bitrate <= 1_000_000:
            raise RigError("--bitrate", self.bitrate, "10000 .. 1000000 bit/s (classic CAN)")
        return self


def open_bus(opts: BusOptions):
    """The bus object (python-can's send/recv/shutdown) for the options."""
    opts = opts.validated()
    if opts.interface == "virtual":
        return can.Bus(interface="virtual", channel=opts.channel, receive_own_messages=False)
    if opts.interface == "socketcand":
        from rig.canbus.socketcand import SocketcandServer
        try:
            return SocketcandServer(opts.channel, opts.host, opts.port)
        except OSError as exc:
            raise RigError("--host/--port", f"{opts.host}:{opts.port}",
                           f"an address this machine can listen on ({exc.strerror})") from None
    try:
        return can.Bus(interface="socketcan", channel=opts.channel)
    except (OSError, can.CanError, AttributeError) as exc:
        raise RigError("--channel", opts.channel,
                       f"a SocketCAN interface that exists and is up ({exc})") from None


def bus_load(frames_per_s: float, bitrate: int) -> float:
    """Fraction of the bus a frame rate takes (worst-case stuffing)."""
    return frames_per_s * BITS_PER_FRAME / bitrate
