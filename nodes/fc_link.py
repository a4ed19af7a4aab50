"""The flight-computer link: UDP datagrams between the bridge node and an external flight computer
(fsw_c/fc_link.h, docs/hil.md), the usual Ethernet link of a HIL rig, on loopback by default.

A cycle datagram carries the inputs of one control cycle (the contract's encoding of the newest imu
sample and guidance command); the computer answers with the command of that cycle. The link counts
what goes wrong: cycles with no valid reply in time (lost), replies that arrive after their cycle was
given up (late), a second reply to one cycle (duplicate) and datagrams that fail the length, magic,
version, CRC or contract checks (corrupt). For tests and rehearsals it can impair itself: drop,
corrupt or duplicate datagrams with given probabilities, in both directions, from a seeded generator.
"""
import random
import socket
import struct
import time
import zlib
from typing import NamedTuple

from aresim.messages.types import CONTROL_COMMAND, MessageError, decode

MAGIC = 0x4C434641
VERSION = 1
KIND_CYCLE, KIND_COMMAND, KIND_STOP, KIND_START = 1, 2, 3, 4
_HEADER = struct.Struct("<IHHIqIIIHH")
HEADER_BYTES = _HEADER.size
MAX_BYTES = 512


class Packet(NamedTuple):
    kind: int
    seq: int
    frame: int
    compute_ns: int
    rejected: int
    repeats: int
    a: bytes
    b: bytes


def pack(kind, seq, frame, a=b"", b=b"", compute_ns=0, rejected=0, repeats=0):
    body = _HEADER.pack(MAGIC, VERSION, kind, seq & 0xFFFFFFFF, frame, compute_ns, rejected, repeats, len(a), len(b))
    body += a + b
    return body + struct.pack("<I", zlib.crc32(body))


def unpack(data):
    """The Packet of a datagram, or None when it is not a whole, intact packet of this version."""
    if len(data) < HEADER_BYTES + 4:
        return None
    magic, version, kind, seq, frame, compute_ns, rejected, repeats, la, lb = _HEADER.unpack_from(data)
    body = HEADER_BYTES + la + lb
    if magic != MAGIC or version != VERSION or len(data) != body + 4:
        return None
    if struct.unpack_from("<I", data, body)[0] != zlib.crc32(data[:body]):
        return None
    return Packet(kind, seq, frame, compute_ns, rejected, repeats, data[HEADER_BYTES:HEADER_BYTES + la],
                  data[HEADER_BYTES + la:body])


def parse_address(text, allow_network=False, what="--fc-address"):
    """(host, port) of ``HOST:PORT`` (IPv4); ValueError naming the option, also for a host off loopback
    unless allowed."""
    import ipaddress
    host, sep, port = text.rpartition(":")
    try:
        ip = ipaddress.IPv4Address(host)
        port = int(port)
    except ValueError:
        raise ValueError(f"{what} must be IPV4:PORT, got {text!r}") from None
    if not sep or not 0 < port < 65536:
        raise ValueError(f"{what} must be IPV4:PORT, got {text!r}")
    if not ip.is_loopback and not allow_network:
        raise ValueError(f"{what} {text} is not on loopback (add --allow-network for a flight computer on the network)")
    return str(ip), port


class Impairment:
    """Seeded loss, corruption and duplication of the link's datagrams (none by default)."""

    def __init__(self, drop=0.0, corrupt=0.0, duplicate=0.0, seed=1):
        self.drop, self.corrupt, self.duplicate = float(drop), float(corrupt), float(duplicate)
        self.active = bool(drop or corrupt or duplicate)
        self.rng = random.Random(seed)
        self.injected = {"dropped": 0, "corrupted": 0, "duplicated": 0}

    def apply(self, data):
        """The datagrams that travel for one sent (none, one, or two)."""
        if not self.active:
            return (data,)
        if self.rng.random() < self.drop:
            self.injected["dropped"] += 1
            return ()
        corrupted = self.rng.random() < self.corrupt
        if corrupted:
            b = bytearray(data)
            b[self.rng.randrange(len(b))] ^= 1 << self.rng.randrange(8)
            data = bytes(b)
        out = (data, data) if self.rng.random() < self.duplicate else (data,)
        self.injected["duplicated"] += len(out) - 1
        self.injected["corrupted"] += len(out) if corrupted else 0  # per corrupted datagram delivered
        return out


class Link:
    """The bridge's end: a UDP socket, the cycle sent, the reply awaited and checked."""

    def __init__(self, address, bind_host="127.0.0.1", impairment=None, spin_us=0.0):
        self.address = address
        self.spin_ns = round(spin_us * 1e3)  # poll for the reply this long before sleeping on the socket
        self.name = f"udp {address[0]}:{address[1]}"
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((bind_host, 0))
        self.imp = impairment or Impairment()
        self.seq = 0
        self.answered = set()         # cycles with a valid reply
        self.counts = {"cycles": 0, "replies": 0, "lost": 0, "late": 0, "duplicate": 0, "corrupt": 0, "resent": 0}
        self.fc_rejected = self.fc_repeats = 0  # the computer's own counts, from its newest reply
        self.rtt_ns = []
        self.compute_ns = []

    def _send(self, data):
        for d in self.imp.apply(data):
            self.sock.sendto(d, self.address)

    def start(self, timeout_s=5.0, every_s=0.05):
        """Tell the computer a flight begins (it drops the state of any earlier one) and wait for its
        answer; False when none came in timeout_s (nothing there, or not this link's version)."""
        end = time.monotonic_ns() + round(timeout_s * 1e9)
        while time.monotonic_ns() < end:
            self.sock.sendto(pack(KIND_START, self.seq, -1), self.address)
            self.seq += 1
            wait_end = min(end, time.monotonic_ns() + round(every_s * 1e9))
            while (left := wait_end - time.monotonic_ns()) > 0:
                self.sock.settimeout(left * 1e-9)
                try:
                    p = unpack(self.sock.recv(MAX_BYTES))
                except socket.timeout:
                    break
                if p is not None and p.kind == KIND_START:
                    return True
        return False

    def send_cycle(self, frame, imu=b"", guidance=b""):
        self._sent_ns = time.monotonic_ns()
        self._send(pack(KIND_CYCLE, self.seq, frame, imu, guidance))
        self.seq += 1
        self.counts["cycles"] += 1

    def resend(self, frame, imu=b"", guidance=b""):
        self.counts["resent"] += 1
        self._send(pack(KIND_CYCLE, self.seq, frame, imu, guidance))
        self.seq += 1

    def await_reply(self, frame, deadline_ns):
        """The decoded command of cycle frame, or None at the monotonic deadline; everything else
        received meanwhile is counted and dropped."""
        spin_end = time.monotonic_ns() + self.spin_ns
        while True:
            now = time.monotonic_ns()
            left = deadline_ns - now
            if left <= 0:
                return None
            self.sock.settimeout(0.0 if now < spin_end else left * 1e-9)
            try:
                data = self.sock.recv(MAX_BYTES)
            except BlockingIOError:
                continue
            except socket.timeout:
                return None
            cmd = self._arrived(data, frame, time.monotonic_ns())
            if cmd is not None:
                return cmd

    def _arrived(self, data, frame, rx):
        """The command in a datagram received while cycle frame is open, or None (counted)."""
        if self.imp.active:  # the return direction is impaired too
            got = self.imp.apply(data)
            if not got:
                return None
            data = got[0]
        p = unpack(data)
        if p is None or p.kind != KIND_COMMAND:
            self.counts["corrupt"] += 1
            return None
        if p.frame < frame or p.frame in self.answered:
            self.counts["duplicate" if p.frame in self.answered else "late"] += 1
            return None
        if p.frame > frame:  # a reply to a cycle not yet sent cannot be ours
            self.counts["corrupt"] += 1
            return None
        try:
            cmd = decode(CONTROL_COMMAND, p.a, f"{self.name} command")
        except MessageError:
            self.counts["corrupt"] += 1
            return None
        if cmd["frame"] != frame:
            self.counts["corrupt"] += 1
            return None
        self.answered.add(frame)
        self.counts["replies"] += 1
        self.fc_rejected, self.fc_repeats = p.rejected, p.repeats
        self.rtt_ns.append(rx - self._sent_ns)
        self.compute_ns.append(p.compute_ns)
        return cmd

    def drain(self, frame):
        """Count what is already queued before cycle frame is sent (replies that came after their
        cycle was given up, duplicates); returns how many datagrams were read."""
        n = 0
        self.sock.settimeout(0.0)
        while True:
            try:
                data = self.sock.recv(MAX_BYTES)
            except (BlockingIOError, InterruptedError):
                return n
            n += 1
            self._arrived(data, frame, time.monotonic_ns())

    def stop(self):
        try:
            self.sock.sendto(pack(KIND_STOP, self.seq, -1), self.address)
        except OSError:
            pass
        self.sock.close()

    def report(self):
        """Counts and timing of the link (ms)."""
        import numpy as np
        rep = dict(self.counts, address=f"{self.address[0]}:{self.address[1]}", fc_rejected=self.fc_rejected,
                   fc_repeats=self.fc_repeats, injected=dict(self.imp.injected))
        rtt = np.asarray(self.rtt_ns, dtype=float) * 1e-6
        comp = np.asarray(self.compute_ns, dtype=float) * 1e-6
        for name, a in (("rtt", rtt), ("transport", rtt - comp), ("fc_compute", comp),
                        ("rtt_jitter", np.abs(np.diff(rtt)))):
            for q in (50, 99):
                rep[f"{name}_p{q}_ms"] = float(np.percentile(a, q)) if a.size else None
            rep[f"{name}_max_ms"] = float(a.max()) if a.size else None
        return rep
