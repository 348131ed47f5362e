"""The DEM/FDM coupling protocol, version 1, written from docs/protocol.md alone.

Standard library only. A stand-in solver imports this module to speak to our Rust
participants (or to another stand-in): frames are a 16-byte little-endian header
(magic "DFCP", version, kind, flags, payload length) and a little-endian payload.
Messages are plain dicts with a "kind" key.
"""

import math
import socket
import struct
import time

MAGIC = b"DFCP"
VERSION = 1
HEADER = struct.Struct("<4sHHII")
MAX_PAYLOAD = 64 << 20
MAX_STRING = 65536

HELLO, INTERFACE, STATE, FORCES, CKPT_REQ, CKPT_ACK, FINISH, ABORT = range(1, 9)
NAMES = {1: "Hello", 2: "InterfaceDescription", 3: "StepState", 4: "StepForces",
         5: "CheckpointRequest", 6: "CheckpointAck", 7: "Finish", 8: "Abort"}
FDM_SERVER, DEM_CLIENT = 1, 2


class ProtocolError(Exception):
    """The peer sent something the protocol does not allow (the connection is then dropped)."""


class PeerAborted(Exception):
    def __init__(self, step, reason):
        super().__init__("the peer aborted at step %d: %s" % (step, reason))
        self.step, self.reason = step, reason


# ---------------------------------------------------------------- encoding

def _str(s):
    b = s.encode("utf-8")
    if len(b) > MAX_STRING:
        raise ProtocolError("string of %d bytes is too long" % len(b))
    return struct.pack("<I", len(b)) + b


def _vec2(points, field):
    out = []
    for i, (x, y) in enumerate(points):
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ProtocolError("%s[%d] is not finite (%r, %r): refusing to send" % (field, i, x, y))
        out.append(x)
        out.append(y)
    return struct.pack("<%dd" % len(out), *out)


def frame(kind, payload):
    return HEADER.pack(MAGIC, VERSION, kind, 0, len(payload)) + payload


def hello(role, step, dt, thickness, name, token, units="SI"):
    p = struct.pack("<BHQdd", role, VERSION, step, dt, thickness) + _str(name) + _str(units) + _str(token)
    return frame(HELLO, p)


def interface(ids, coords, segments):
    p = struct.pack("<I", len(ids)) + struct.pack("<%dI" % len(ids), *ids) + _vec2(coords, "coords")
    flat = [i for s in segments for i in s]
    p += struct.pack("<I", len(segments)) + struct.pack("<%dI" % len(flat), *flat)
    return frame(INTERFACE, p)


def step_state(step, t, coords, velocities):
    if not math.isfinite(t):
        raise ProtocolError("time is not finite")
    p = struct.pack("<QdI", step, t, len(coords)) + _vec2(coords, "coords") + _vec2(velocities, "velocities")
    return frame(STATE, p)


def step_forces(step, forces):
    return frame(FORCES, struct.pack("<QI", step, len(forces)) + _vec2(forces, "forces"))


def checkpoint_ack(step, tag):
    return frame(CKPT_ACK, struct.pack("<Q", step) + _str(tag))


def finish(step):
    return frame(FINISH, struct.pack("<Q", step))


def abort(step, reason):
    return frame(ABORT, struct.pack("<Q", step) + _str(reason[:4000]))


# ---------------------------------------------------------------- decoding

class _Reader:
    def __init__(self, kind, b):
        self.kind, self.b, self.o = kind, b, 0

    def take(self, field, n):
        if self.o + n > len(self.b):
            raise ProtocolError("%s payload truncated at field %s" % (NAMES[self.kind], field))
        s = self.b[self.o:self.o + n]
        self.o += n
        return s

    def unpack(self, field, fmt):
        st = struct.Struct("<" + fmt)
        return st.unpack(self.take(field, st.size))

    def f64(self, field):
        (v,) = self.unpack(field, "d")
        if not math.isfinite(v):
            raise ProtocolError("%s field %s is not finite" % (NAMES[self.kind], field))
        return v

    def string(self, field):
        (n,) = self.unpack(field, "I")
        if n > MAX_STRING:
            raise ProtocolError("string too long")
        return self.take(field, n).decode("utf-8")

    def vec2(self, field, n):
        vals = self.unpack(field, "%dd" % (2 * n))
        for i, v in enumerate(vals):
            if not math.isfinite(v):
                raise ProtocolError("%s field %s[%d] is not finite" % (NAMES[self.kind], field, i))
        return [(vals[2 * i], vals[2 * i + 1]) for i in range(n)]

    def done(self):
        if self.o != len(self.b):
            raise ProtocolError("%s payload has %d trailing bytes" % (NAMES[self.kind], len(self.b) - self.o))


def parse(kind, payload):
    r = _Reader(kind, payload)
    if kind == HELLO:
        role, version, step = r.unpack("role", "BHQ")
        m = dict(kind="Hello", role=role, version=version, step=step, dt=r.f64("dt"),
                 thickness=r.f64("slice_thickness"), name=r.string("solver_name"),
                 units=r.string("units"), token=r.string("token"))
    elif kind == INTERFACE:
        (n,) = r.unpack("n_points", "I")
        ids = list(r.unpack("ids", "%dI" % n))
        coords = r.vec2("coords", n)
        (m_,) = r.unpack("n_segments", "I")
        flat = r.unpack("segments", "%dI" % (2 * m_))
        segs = [(flat[2 * i], flat[2 * i + 1]) for i in range(m_)]
        m = dict(kind="InterfaceDescription", ids=ids, coords=coords, segments=segs)
    elif kind == STATE:
        step, = r.unpack("step", "Q")
        t = r.f64("time")
        (n,) = r.unpack("n_points", "I")
        m = dict(kind="StepState", step=step, time=t, coords=r.vec2("coords", n),
                 velocities=r.vec2("velocities", n))
    elif kind == FORCES:
        step, n = r.unpack("step", "QI")
        m = dict(kind="StepForces", step=step, forces=r.vec2("forces", n))
    elif kind in (CKPT_REQ, CKPT_ACK):
        (step,) = r.unpack("step", "Q")
        m = dict(kind=NAMES[kind], step=step, tag=r.string("tag"))
    elif kind == FINISH:
        (step,) = r.unpack("step", "Q")
        m = dict(kind="Finish", step=step)
    elif kind == ABORT:
        (step,) = r.unpack("step", "Q")
        m = dict(kind="Abort", step=step, reason=r.string("reason"))
    else:
        raise ProtocolError("unknown message kind %d" % kind)
    r.done()
    return m


def _exact(sock, n):
    buf = bytearray()
    while len(buf) < n:
        chunk = sock.recv(n - len(buf))
        if not chunk:
            raise ProtocolError("the peer closed the connection")
        buf += chunk
    return bytes(buf)


def recv(sock, max_payload=MAX_PAYLOAD):
    """Next message; raises PeerAborted on Abort, ProtocolError on a bad frame,
    socket.timeout when the peer is silent longer than the socket's timeout."""
    magic, version, kind, flags, n = HEADER.unpack(_exact(sock, HEADER.size))
    if magic != MAGIC:
        raise ProtocolError("bad magic %r" % magic)
    if version != VERSION:
        raise ProtocolError("protocol version mismatch: peer %d, ours %d" % (version, VERSION))
    if kind not in NAMES:
        raise ProtocolError("unknown message kind %d" % kind)
    if flags != 0:
        raise ProtocolError("reserved flags not zero")
    if n > max_payload:
        raise ProtocolError("payload of %d bytes above the cap" % n)
    m = parse(kind, _exact(sock, n))
    if m["kind"] == "Abort":
        raise PeerAborted(m["step"], m["reason"])
    return m


def expect(sock, kind):
    m = recv(sock)
    if m["kind"] != kind:
        raise ProtocolError("expected %s, received %s" % (kind, m["kind"]))
    return m


def check_hello(h, role, dt, thickness, token, step):
    """The refusals of docs/protocol.md, in its order; returns None or the reason."""
    if h["token"] != token:
        return "run token mismatch"
    if h["version"] != VERSION:
        return "protocol version mismatch: peer %d, ours %d" % (h["version"], VERSION)
    if h["role"] != role:
        return "wrong role: expected %d, found %d" % (role, h["role"])
    if h["units"] != "SI":
        return "units mismatch: %r" % h["units"]
    if struct.pack("<d", h["dt"]) != struct.pack("<d", dt):
        return "time step mismatch: peer %r s, ours %r s" % (h["dt"], dt)
    if h["thickness"] != thickness:
        return "slice thickness mismatch: peer %r m, ours %r m" % (h["thickness"], thickness)
    if h["step"] != step:
        return "start step mismatch: peer %d, ours %d" % (h["step"], step)
    return None


def connect(host, port, timeout, retry_for):
    deadline = time.monotonic() + retry_for
    while True:
        try:
            s = socket.create_connection((host, port), timeout=timeout)
            s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            s.settimeout(timeout)
            return s
        except ConnectionRefusedError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.05)


def bits(x):
    """The 64 bits of a float as an integer (for bit-exact result files)."""
    return struct.unpack("<Q", struct.pack("<d", x))[0]
