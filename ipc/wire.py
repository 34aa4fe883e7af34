"""The wire format: one frame per message, msgpack header plus raw array bytes.

A frame is::

    prefix   16 bytes   b"MLDP" | header_len (uint32 LE) | payload_len (uint64 LE)
    header   header_len bytes of msgpack: a map
               v       protocol version (int), must equal PROTOCOL_VERSION
               type    "hello" | "fields" | "heartbeat" | "final" | "abort"
               step    sync point number (int; -1 for heartbeats)
               time    mech time of that sync point [s] (float)
               meta    map of plain data (hello info, error text, ...)
               arrays  list of [name, dtype, shape, nbytes]
    payload  payload_len bytes: the arrays' raw C-order bytes, in header order

Arrays are never pickled: the dtype must be in :data:`DTYPES` (little-endian
numbers and bool), the shape a list of non-negative ints, and ``nbytes`` must
equal ``prod(shape) * itemsize``; the byte counts must add up to
``payload_len``. The header is unpacked with bounded msgpack limits and the
payload length is checked against the receiver's limit *before* anything is
allocated, so a garbled or hostile prefix cannot make the reader allocate
gigabytes. Every refusal is a :class:`ipc.errors.ProtocolError` saying what
was expected and what came.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

import msgpack
import numpy as np

from .errors import ProtocolError

PROTOCOL_VERSION = 1
MAGIC = b"MLDP"
PREFIX = struct.Struct("<4sIQ")
PREFIX_SIZE = PREFIX.size
#: largest msgpack header accepted [bytes]
MAX_HEADER = 1 << 20
#: default largest payload accepted [bytes] (the arrays of one message)
MAX_PAYLOAD = 1 << 32
#: the only dtypes that may cross the wire
DTYPES = ("<f8", "<f4", "<i8", "<i4", "<u8", "<u4", "|u1", "|b1")
MESSAGE_TYPES = ("hello", "fields", "heartbeat", "final", "abort")
#: most arrays in one message
MAX_ARRAYS = 64


@dataclass
class Message:
    """One message of the coupling protocol."""

    #: one of MESSAGE_TYPES
    type: str
    #: sync point number (0 = init); -1 for heartbeats
    step: int = -1
    #: mech time of the sync point [s]
    time: float = 0.0
    #: named arrays (fields messages)
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    #: plain data (hello info, abort text, final summary)
    meta: dict = field(default_factory=dict)


def _as_wire_array(name: str, a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype.byteorder == ">" or (a.dtype.byteorder == "=" and np.little_endian is False):
        a = a.astype(a.dtype.newbyteorder("<"))
    a = np.ascontiguousarray(a)
    if a.dtype.str not in DTYPES:
        raise ProtocolError(
            f"field {name!r}: dtype {a.dtype} cannot be sent; allowed: {', '.join(DTYPES)}"
        )
    return a


def encode(msg: Message, max_payload: int = MAX_PAYLOAD) -> tuple[bytes, list[memoryview]]:
    """Frame a message: (prefix + header bytes, list of payload buffers).

    The payload buffers are views of the arrays (no copy); write them after the
    head, in order."""
    if msg.type not in MESSAGE_TYPES:
        raise ProtocolError(f"message type must be one of {MESSAGE_TYPES}, got {msg.type!r}")
    if len(msg.fields) > MAX_ARRAYS:
        raise ProtocolError(f"at most {MAX_ARRAYS} arrays per message, got {len(msg.fields)}")
    descr, bufs, total = [], [], 0
    for name, arr in msg.fields.items():
        a = _as_wire_array(name, arr)
        descr.append([str(name), a.dtype.str, list(a.shape), int(a.nbytes)])
        bufs.append(memoryview(a).cast("B") if a.nbytes else memoryview(b""))
        total += a.nbytes
    if total > max_payload:
        raise ProtocolError(
            f"message of {total} bytes exceeds the frame limit of {max_payload} bytes"
        )
    header = msgpack.packb(
        {
            "v": PROTOCOL_VERSION,
            "type": msg.type,
            "step": int(msg.step),
            "time": float(msg.time),
            "meta": msg.meta,
            "arrays": descr,
        },
        use_bin_type=True,
    )
    if len(header) > MAX_HEADER:
        raise ProtocolError(f"header of {len(header)} bytes exceeds {MAX_HEADER} bytes")
    return PREFIX.pack(MAGIC, len(header), total) + header, bufs


def encode_bytes(msg: Message, max_payload: int = MAX_PAYLOAD) -> bytes:
    """The whole frame as one bytes object (tests, in-memory channel)."""
    head, bufs = encode(msg, max_payload)
    return b"".join([head, *[bytes(b) for b in bufs]])


def parse_prefix(prefix: bytes, max_payload: int = MAX_PAYLOAD) -> tuple[int, int]:
    """(header_len, payload_len) of a frame prefix, checked against the limits."""
    if len(prefix) != PREFIX_SIZE:
        raise ProtocolError(f"frame prefix: expected {PREFIX_SIZE} bytes, got {len(prefix)}")
    magic, hlen, plen = PREFIX.unpack(prefix)
    if magic != MAGIC:
        raise ProtocolError(
            f"malformed frame: expected magic {MAGIC!r}, got {magic!r} "
            "(peer is not an mldpm solver, or the stream lost sync)"
        )
    if hlen == 0 or hlen > MAX_HEADER:
        raise ProtocolError(f"malformed frame: header length must be 1..{MAX_HEADER}, got {hlen}")
    if plen > max_payload:
        raise ProtocolError(
            f"oversized frame: payload of {plen} bytes exceeds the limit of {max_payload} bytes"
        )
    return hlen, plen


def parse_header(
    raw: bytes, payload_len: int
) -> tuple[dict, list[tuple[str, np.dtype, tuple, int]]]:
    """Unpack and check a header; return it and its array descriptors."""
    if len(raw) > MAX_HEADER:
        raise ProtocolError(f"oversized header: {len(raw)} bytes, limit {MAX_HEADER}")
    try:
        h = msgpack.unpackb(
            raw,
            raw=False,
            strict_map_key=True,
            use_list=True,
            max_str_len=MAX_HEADER,
            max_bin_len=MAX_HEADER,
            max_array_len=1 << 16,
            max_map_len=1 << 12,
            max_ext_len=0,
        )
    except Exception as exc:  # msgpack raises several unrelated types
        raise ProtocolError(f"malformed frame: header is not valid msgpack ({exc})") from None
    if not isinstance(h, dict):
        raise ProtocolError(f"malformed frame: header must be a map, got {type(h).__name__}")
    missing = {"v", "type", "step", "time", "meta", "arrays"} - set(h)
    if missing:
        raise ProtocolError(f"malformed frame: header lacks {sorted(missing)}")
    if h["v"] != PROTOCOL_VERSION:
        raise ProtocolError(
            f"wrong protocol version: expected {PROTOCOL_VERSION}, got {h['v']!r} "
            "(both solvers must come from the same mldpm version)"
        )
    if h["type"] not in MESSAGE_TYPES:
        raise ProtocolError(
            f"malformed frame: message type expected one of {MESSAGE_TYPES}, got {h['type']!r}"
        )
    if isinstance(h["step"], bool) or not isinstance(h["step"], int):
        raise ProtocolError(f"malformed frame: step expected an int, got {h['step']!r}")
    if (
        isinstance(h["time"], bool)
        or not isinstance(h["time"], (int, float))
        or not math.isfinite(h["time"])
    ):
        raise ProtocolError(f"malformed frame: time expected a finite number, got {h['time']!r}")
    if not isinstance(h["meta"], dict):
        raise ProtocolError("malformed frame: meta expected a map")
    arrays = h["arrays"]
    if not isinstance(arrays, list) or len(arrays) > MAX_ARRAYS:
        raise ProtocolError(f"malformed frame: arrays expected a list of <= {MAX_ARRAYS}")
    out, total = [], 0
    for d in arrays:
        if not (isinstance(d, list) and len(d) == 4 and isinstance(d[0], str)):
            raise ProtocolError(
                f"malformed frame: array descriptor expected [name, dtype, shape, nbytes], got {d!r}"
            )
        name, dt, shape, nbytes = d
        if dt not in DTYPES:
            raise ProtocolError(
                f"array {name!r}: dtype expected one of {', '.join(DTYPES)}, got {dt!r}"
            )
        if (
            not isinstance(shape, list)
            or len(shape) > 8
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in shape)
        ):
            raise ProtocolError(f"array {name!r}: shape expected non-negative ints, got {shape!r}")
        dtype = np.dtype(dt)
        expect = math.prod(shape) * dtype.itemsize
        if nbytes != expect:
            raise ProtocolError(
                f"array {name!r}: byte count expected {expect} for shape {tuple(shape)} "
                f"{dt}, got {nbytes}"
            )
        total += expect
        out.append((name, dtype, tuple(shape), expect))
    if total != payload_len:
        raise ProtocolError(
            f"malformed frame: payload expected {total} bytes (sum of arrays), "
            f"frame says {payload_len}"
        )
    return h, out


def message_from(h: dict, arrays: dict[str, np.ndarray]) -> Message:
    return Message(
        type=h["type"], step=h["step"], time=float(h["time"]), fields=arrays, meta=h["meta"]
    )


def decode_bytes(frame: bytes, max_payload: int = MAX_PAYLOAD) -> Message:
    """Decode one whole frame held in memory (in-memory channel, tests)."""
    hlen, plen = parse_prefix(frame[:PREFIX_SIZE], max_payload)
    if len(frame) != PREFIX_SIZE + hlen + plen:
        raise ProtocolError(
            f"malformed frame: expected {PREFIX_SIZE + hlen + plen} bytes, got {len(frame)}"
        )
    h, descr = parse_header(frame[PREFIX_SIZE : PREFIX_SIZE + hlen], plen)
    off = PREFIX_SIZE + hlen
    arrays = {}
    for name, dtype, shape, nb in descr:
        a = np.empty(shape, dtype=dtype)
        memoryview(a).cast("B")[:] = frame[off : off + nb] if nb else b""
        arrays[name] = a
        off += nb
    return message_from(h, arrays)
