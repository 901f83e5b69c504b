"""A small socketcand server: the rig's CAN bus over TCP on the loopback address.

socketcand (linux-can) is the standard text protocol for CAN over TCP; python-can's
`socketcand` interface is one of its clients, so `python -m can.logger -i socketcand
-c can0 --bus-kwargs host=127.0.0.1 port=P` and `python -m can.viewer` reach the rig
through this server. What is served (each client a TCP connection):

- greeting `< hi >`; `< open CHANNEL >` answers `< ok >` for the served channel
  (else `< error ... >` and the connection closes); then BCM mode;
- `< rawmode >` / `< bcmmode >` answer `< ok >`; in RAW mode every frame on the bus
  reaches the client as `< frame ID SECS.USECS DATA >` (ID 3 hex digits standard, 8
  extended; DATA hex without spaces, as socketcand sends it); BCM subscriptions
  and filters are not served (`< error ... >`);
- `< send ID DLC B0 B1 ... >` (any mode) puts a frame on the bus: the node receives
  it and every other RAW client sees it, as on a real bus; `< echo >` answers `< echo >`.

No discovery beacon is sent (it is a UDP broadcast). Text that is not a command,
or a `< send >` that does not parse (bad hex, DLC over 8 or not matching the bytes,
an ID out of range) is counted in `malformed` and ignored; the connection stays up.

The server looks like a python-can bus to the node (`send`, `recv`, `shutdown`):
`send` never blocks. Each client has a bounded outgoing queue written by its own
thread; a client that stops reading loses frames (counted in `dropped`) instead of
stalling the rig.
"""
from __future__ import annotations

import queue
import socket
import threading
import time

import can

#: Frames kept for one slow client before new ones are dropped (~4 s of telemetry).
CLIENT_QUEUE = 5000
#: After `< ok >` to rawmode, frames start this much later, so a client that reads
#: the answer with one recv() (python-can does) gets it alone.
RAW_START_S = 0.05
MAX_COMMAND = 256


def format_frame(msg: can.Message, t: float | None = None) -> str:
    """A RAW mode `< frame ... >` line."""
    cid = f"{msg.arbitration_id:08X}" if msg.is_extended_id else f"{msg.arbitration_id:03X}"
    ts = time.time() if t is None else t
    return f"< frame {cid} {ts:.6f} {bytes(msg.data).hex().upper()} >"


def parse_send(tokens: list[str]) -> can.Message:
    """`send ID DLC B...` tokens -> a frame, or ValueError."""
    if len(tokens) < 3:
        raise ValueError("send needs an ID and a DLC")
    ids, dlc_s, data_s = tokens[1], tokens[2], tokens[3:]
    if len(ids) == 8:
        ext = True
    elif 1 <= len(ids) <= 3:
        ext = False
    else:
        raise ValueError(f"ID {ids!r}: 3 hex digits (standard) or 8 (extended)")
    cid = int(ids, 16)
    if cid > (0x1FFFFFFF if ext else 0x7FF):
        raise ValueError(f"ID {ids!r} out of range")
    dlc = int(dlc_s, 16)
    if not 0 <= dlc <= 8 or dlc != len(data_s):
        raise ValueError(f"DLC {dlc_s!r} with {len(data_s)} data bytes")
    if any(not 1 <= len(b) <= 2 for b in data_s):
        raise ValueError("a data byte is not one or two hex digits")
    data = bytes(int(b, 16) for b in data_s)
    return can.Message(arbitration_id=cid, is_extended_id=ext, data=data, dlc=dlc,
                       timestamp=time.time())


class _Client:
    def __init__(self, server: "SocketcandServer", sock: socket.socket, addr):
        self.server, self.sock, self.addr = server, sock, addr
        self.mode = "no_bus"
        self.raw_from = float("inf")
        self.out: queue.Queue[str | None] = queue.Queue(CLIENT_QUEUE)
        self.alive = True
        self.reader = threading.Thread(target=self._read, daemon=True, name=f"socketcand-r{addr}")
        self.writer = threading.Thread(target=self._write, daemon=True, name=f"socketcand-w{addr}")

    def start(self) -> None:
        self.writer.start()
        self.reader.start()
        self.put("< hi >", control=True)

    def put(self, line: str, control: bool = False) -> None:
        try:
            self.out.put_nowait(line)
        except queue.Full:
            if control:     # an answer is worth more than the oldest frame
                try:
                    self.out.get_nowait()
                    self.out.put_nowait(line)
                except (queue.Empty, queue.Full):
                    pass
            self.server.count("dropped")

    def wants_frames(self) -> bool:
        return self.alive and self.mode == "raw" and time.monotonic() >= self.raw_from

    def _write(self) -> None:
        try:
            while True:
                lines = [self.out.get()]
                # one write for whatever is waiting (a telemetry cycle is 11 frames)
                while lines[-1] is not None and len(lines) < 256:
                    try:
                        lines.append(self.out.get_nowait())
                    except queue.Empty:
                        break
                done = lines[-1] is None
                if done:
                    lines.pop()
                if lines:
                    self.sock.sendall("".join(lines).encode("ascii"))
                if done:
                    break
        except OSError:
            pass
        finally:
            self.close()

    def _read(self) -> None:
        buf = ""
        try:
            while self.alive:
                chunk = self.sock.recv(4096)
                if not chunk:
                    break
                buf += chunk.decode("ascii", errors="replace")
                buf = self._commands(buf)
        except OSError:
            pass
        finally:
            self.close()

    def _commands(self, buf: str) -> str:
        while True:
            start = buf.find("<")
            if start < 0:
                if buf.strip():
                    self.server.count("malformed")
                return ""
            if buf[:start].strip():
                self.server.count("malformed")
            end = buf.find(">", start)
            if end < 0:
                if len(buf) - start > MAX_COMMAND:
                    self.server.count("malformed")
                    return ""
                return buf[start:]
            self._command(buf[start + 1:end].split())
            buf = buf[end + 1:]

    def _command(self, tokens: list[str]) -> None:
        srv = self.server
        if not tokens:
            srv.count("malformed")
            return
        cmd = tokens[0]
        if self.mode == "no_bus":
            if cmd == "open" and len(tokens) == 2 and tokens[1] == srv.channel:
                self.mode = "bcm"
                self.put("< ok >", control=True)
            else:
                self.put(f"< error could not open bus (this server has {srv.channel}) >",
                         control=True)
                self.out.put(None)
            return
        if cmd == "send":
            try:
                msg = parse_send(tokens)
            except ValueError:
                srv.count("malformed")
                return
            srv.from_client(msg, self)
        elif cmd == "rawmode":
            self.mode = "raw"
            self.raw_from = time.monotonic() + RAW_START_S
            self.put("< ok >", control=True)
        elif cmd == "bcmmode":
            self.mode = "bcm"
            self.put("< ok >", control=True)
        elif cmd == "echo":
            self.put("< echo >", control=True)
        else:
            srv.count("malformed")
            self.put(f"< error {cmd} is not served here (rawmode, bcmmode, send, echo) >",
                     control=True)

    def close(self) -> None:
        if not self.alive:
            return
        self.alive = False
        try:
            self.out.put_nowait(None)
        except queue.Full:
            pass
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self.sock.close()
        self.server.forget(self)


class SocketcandServer:
    """The rig's side of a socketcand bus on host:port (a python-can-like bus)."""

    def __init__(self, channel: str = "can0", host: str = "127.0.0.1", port: int = 29536):
        self.channel = channel
        self.host = host
        self.listener = socket.create_server((host, port))
        self.port = self.listener.getsockname()[1]
        self.channel_info = f"socketcand server {channel}@{host}:{self.port}"
        self.rx: queue.Queue[can.Message] = queue.Queue()
        self.clients: list[_Client] = []
        self.counters = {"malformed": 0, "dropped": 0, "clients": 0}
        self._lock = threading.Lock()
        self._open = True
        self.acceptor = threading.Thread(target=self._accept, daemon=True, name="socketcand-accept")
        self.acceptor.start()

    def count(self, key: str) -> None:
        with self._lock:
            self.counters[key] = self.counters.get(key, 0) + 1

    def _accept(self) -> None:
        while self._open:
            try:
                sock, addr = self.listener.accept()
            except OSError:
                break
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            c = _Client(self, sock, addr)
            with self._lock:
                self.clients.append(c)
                self.counters["clients"] += 1
            c.start()

    def forget(self, client: _Client) -> None:
        with self._lock:
            if client in self.clients:
                self.clients.remove(client)

    def from_client(self, msg: can.Message, sender: _Client) -> None:
        self.rx.put(msg)
        self._broadcast(msg, exclude=sender)

    def _broadcast(self, msg: can.Message, exclude=None) -> None:
        line = format_frame(msg)
        with self._lock:
            targets = [c for c in self.clients if c is not exclude and c.wants_frames()]
        for c in targets:
            c.put(line)

    # --------------------------------------------------------- python-can bus API
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        if not self._open:
            raise can.CanOperationError("the socketcand server is shut down")
        self._broadcast(msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        try:
            if timeout is None:
                return self.rx.get()
            return self.rx.get(timeout=timeout) if timeout > 0 else self.rx.get_nowait()
        except queue.Empty:
            return None

    @property
    def n_clients(self) -> int:
        with self._lock:
            return len(self.clients)

    def shutdown(self) -> None:
        if not self._open:
            return
        self._open = False
        self.listener.close()
        with self._lock:
            clients = list(self.clients)
        for c in clients:
            c.close()
