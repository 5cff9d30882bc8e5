"""The UDP server under garbage: 100 000 random/malformed datagrams, then a real cflib client."""

from __future__ import annotations

import random
import socket
import struct
import time

from cfctl.link.cflib_link import CflibLink
from sitl.server import CrtpServer
from tests.crtp_fake import FakeVehicle

VALID = [  # well-formed requests to mutate (port/channel header, payload)
    (0xFD, b"\x00"), (0xDD, b"\x00"), (0x5D, b"\x05"), (0x5C, b"\x03"), (0x5C, b"\x02\x01\x00"),
    (0x5D, b"\x06\x01\x07\x00\x00"), (0x5D, b"\x03\x01\x01"), (0x2C, b"\x02\x00\x00"),
    (0x2D, b"\x00\x00"), (0x2E, b"\x00\x00\x01"), (0x2F, b"\x07\x00\x00"),
    (0x2F, b"\x00ptest\x00u8\x00\x08\x01"), (0x4C, b"\x02\x00"), (0x4D, b"\x00" * 6),
    (0xFC, struct.pack("<Bd", 0, 1.0)), (0x3C, bytes(14)), (0x7C, bytes(15)), (0x8C, bytes(10)),
    (0x9C, b"\x0c"), (0xDC, b"\x01\x01"), (0xDE, b"hello"),
]


def _garbage(rng: random.Random, n: int) -> list[bytes]:
    out = []
    for _ in range(n):
        kind = rng.randrange(5)
        if kind == 0:  # random bytes, any length incl. empty and oversized
            out.append(rng.randbytes(rng.randrange(0, 64)))
        elif kind == 1:  # a valid request truncated
            h, p = rng.choice(VALID)
            out.append(bytes([h]) + p[:rng.randrange(len(p) + 1)])
        elif kind == 2:  # a valid request with random ids / bytes flipped
            h, p = rng.choice(VALID)
            b = bytearray(p)
            for _ in range(rng.randrange(1, 4)):
                if b:
                    b[rng.randrange(len(b))] = rng.randrange(256)
            out.append(bytes([h]) + bytes(b))
        elif kind == 3:  # a valid payload on a wrong port/channel
            out.append(bytes([rng.randrange(256)]) + rng.choice(VALID)[1])
        else:  # valid request with junk appended (beyond 30 bytes sometimes)
            h, p = rng.choice(VALID)
            out.append(bytes([h]) + p + rng.randbytes(rng.randrange(1, 30)))
    return out


BURST = 128
"""Datagrams sent back to back (well inside the server socket's default receive buffer)."""
BURST_SLACK = 64
"""Datagrams a burst may still have in flight before the next one is sent."""


def _let_server_catch_up(ep, target: int, timeout_s: float = 0.2) -> None:
    """Per burst (never per packet): wait until the server has read ``target`` datagrams."""
    end = time.monotonic() + timeout_s
    while ep.rx_datagrams < target and time.monotonic() < end:
        time.sleep(0.0005)


def test_garbage_then_real_client():
    rng = random.Random(2)
    datagrams = _garbage(rng, 100_000)
    with CrtpServer(port=0, vehicle_factory=lambda i: FakeVehicle()) as server:
        addr = ("127.0.0.1", server.ports[0])
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 16)
        sock.setblocking(False)
        t0 = time.monotonic()
        for i in range(0, len(datagrams), BURST):
            for d in datagrams[i:i + BURST]:
                try:
                    sock.sendto(d, addr)
                except BlockingIOError:
                    pass
            try:  # keep our own receive buffer drained
                while True:
                    sock.recv(64)
            except BlockingIOError:
                pass
            _let_server_catch_up(server.endpoints[0], i + BURST - BURST_SLACK)
        sock.close()
        elapsed = time.monotonic() - t0
        ep = server.endpoints[0]
        assert server.running, server.error
        assert ep.rx_datagrams > 90_000, (ep.rx_datagrams, elapsed)
        with CflibLink(server.uris[0]) as link:
            assert link.state() is not None
            link.set_param("ptest.u8", 9)
            assert link.get_param("ptest.u8") == 9
        assert server.running
