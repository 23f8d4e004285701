"""A minimal RFC 6455 client over a plain socket, for tests that must write frames no well-behaved
library would (fragments, control frames between them, bad close reasons) or must stop reading.

``handshake(port)`` opens ``/ws`` and returns the socket after the 101; ``frame(...)`` builds one
client frame (masked, as RFC 6455 §5.3 requires of clients); ``read_frame`` reads one server frame.
"""

from __future__ import annotations

import base64
import os
import socket
import struct

import msgpack

CONT, TEXT, BINARY, CLOSE, PING, PONG = 0x0, 0x1, 0x2, 0x8, 0x9, 0xA


def handshake(port: int, path: str = "/ws", rcvbuf: int | None = None, timeout: float = 10.0) -> socket.socket:
    """A connected socket past the websocket opening handshake (``rcvbuf``: its SO_RCVBUF, set first)."""
    sock = socket.socket()
    if rcvbuf is not None:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    sock.settimeout(timeout)
    sock.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = sock.recv(1)
        if not chunk:
            raise ConnectionError(f"closed during the handshake: {head!r}")
        head += chunk
    status = head.split(b"\r\n", 1)[0]
    if b" 101 " not in status:
        raise ConnectionError(f"handshake refused: {status!r}")
    return sock


def frame(opcode: int, payload: bytes = b"", fin: bool = True, rsv: int = 0, mask: bool = True) -> bytes:
    """One frame: FIN bit, RSV bits (``rsv`` 0..7), ``opcode``, the (masked) ``payload``."""
    head = bytes([(0x80 if fin else 0) | (rsv & 7) << 4 | opcode])
    n = len(payload)
    bit = 0x80 if mask else 0
    if n < 126:
        head += bytes([bit | n])
    elif n < 1 << 16:
        head += bytes([bit | 126]) + struct.pack("!H", n)
    else:
        head += bytes([bit | 127]) + struct.pack("!Q", n)
    if not mask:
        return head + payload
    key = os.urandom(4)
    return head + key + bytes(b ^ key[k % 4] for k, b in enumerate(payload))


def close_frame(code: int | None, reason: bytes = b"") -> bytes:
    return frame(CLOSE, b"" if code is None else struct.pack("!H", code) + reason)


def message(payload: dict) -> bytes:
    """A protocol message as one binary frame."""
    return frame(BINARY, msgpack.packb(payload, use_bin_type=True))


def _exact(sock: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise ConnectionError("the server closed the TCP connection")
        data += chunk
    return data


def read_frame(sock: socket.socket) -> tuple[bool, int, bytes]:
    """(fin, opcode, payload) of the next server frame (servers never mask)."""
    b0, b1 = _exact(sock, 2)
    n = b1 & 0x7F
    if n == 126:
        n = struct.unpack("!H", _exact(sock, 2))[0]
    elif n == 127:
        n = struct.unpack("!Q", _exact(sock, 8))[0]
    if b1 & 0x80:
        key = _exact(sock, 4)
        payload = bytes(b ^ key[k % 4] for k, b in enumerate(_exact(sock, n)))
    else:
        payload = _exact(sock, n)
    return bool(b0 & 0x80), b0 & 0x0F, payload


def read_until_close(sock: socket.socket, limit: int = 10000) -> tuple[list[tuple[int, bytes]], int | None]:
    """Frames up to and including the server's close: (every (opcode, payload), the close code or None
    for an empty close). ConnectionError if the TCP connection ends without a close frame."""
    frames = []
    for _ in range(limit):
        _, opcode, payload = read_frame(sock)
        frames.append((opcode, payload))
        if opcode == CLOSE:
            return frames, struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else None
    raise AssertionError(f"no close frame within {limit} frames")


def decoded(frames: list[tuple[int, bytes]]) -> list[dict]:
    """The binary frames among ``frames`` as protocol messages."""
    return [msgpack.unpackb(p, raw=False) for op, p in frames if op == BINARY]
