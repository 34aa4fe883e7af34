"""The wire format (ipc.wire): round trip, and every refusal says expected vs got.

Exact comparisons: the payload is raw bytes, so arrays must come back
bit-identical (no tolerance).
"""

import struct

import msgpack
import numpy as np
import pytest

from ipc import wire
from ipc.errors import ProtocolError
from ipc.wire import Message


def _frame(header: dict, payload: bytes = b"") -> bytes:
    h = msgpack.packb(header, use_bin_type=True)
    return wire.PREFIX.pack(wire.MAGIC, len(h), len(payload)) + h + payload


def _header(**kw):
    h = {
        "v": wire.PROTOCOL_VERSION,
        "type": "fields",
        "step": 3,
        "time": 0.5,
        "meta": {},
        "arrays": [],
    }
    h.update(kw)
    return h


def test_round_trip_is_bit_exact():
    rng = np.random.default_rng(0)
    f = {
        "pressure": rng.normal(size=1000),
        "ids": np.arange(7, dtype=np.int64),
        "mask": np.array([True, False]),
        "m": rng.normal(size=(3, 4)).astype(np.float32),
        "empty": np.zeros(0),
    }
    msg = wire.decode_bytes(wire.encode_bytes(Message("fields", 4, 0.25, f, {"a": [1, 2]})))
    assert (msg.type, msg.step, msg.time, msg.meta) == ("fields", 4, 0.25, {"a": [1, 2]})
    for k, v in f.items():
        assert msg.fields[k].dtype == v.dtype and msg.fields[k].shape == v.shape
        np.testing.assert_array_equal(msg.fields[k], v)


def test_non_contiguous_and_big_endian_are_sent_as_values():
    a = np.arange(20.0)[::2]
    b = np.arange(5.0).astype(">f8")
    msg = wire.decode_bytes(wire.encode_bytes(Message("fields", 0, 0.0, {"a": a, "b": b})))
    np.testing.assert_array_equal(msg.fields["a"], a)
    np.testing.assert_array_equal(msg.fields["b"], b)
    assert msg.fields["b"].dtype.str == "<f8"


def test_object_arrays_are_never_sent():
    with pytest.raises(ProtocolError, match="dtype object cannot be sent"):
        wire.encode(Message("fields", 0, 0.0, {"x": np.array([{}, 1], dtype=object)}))


def test_bad_magic():
    frame = wire.encode_bytes(Message("final", 1, 1.0))
    with pytest.raises(ProtocolError, match=r"expected magic b'MLDP', got b'XXXX'"):
        wire.decode_bytes(b"XXXX" + frame[4:])


def test_oversized_frame_refused_before_allocation():
    prefix = wire.PREFIX.pack(wire.MAGIC, 10, 1 << 40)
    with pytest.raises(
        ProtocolError,
        match=r"oversized frame: payload of 1099511627776 bytes "
        r"exceeds the limit of 1000 bytes",
    ):
        wire.parse_prefix(prefix, max_payload=1000)


def test_oversized_header_refused():
    prefix = wire.PREFIX.pack(wire.MAGIC, wire.MAX_HEADER + 1, 0)
    with pytest.raises(ProtocolError, match="header length must be"):
        wire.parse_prefix(prefix)


def test_wrong_protocol_version():
    with pytest.raises(ProtocolError, match=r"wrong protocol version: expected 1, got 99"):
        wire.decode_bytes(_frame(_header(v=99)))


def test_header_not_msgpack():
    junk = b"\xc1\xc1\xc1"
    frame = wire.PREFIX.pack(wire.MAGIC, len(junk), 0) + junk
    with pytest.raises(ProtocolError, match="header is not valid msgpack"):
        wire.decode_bytes(frame)


def test_ext_types_refused():
    h = msgpack.packb({"v": 1, "x": msgpack.ExtType(1, b"pickle!")})
    frame = wire.PREFIX.pack(wire.MAGIC, len(h), 0) + h
    with pytest.raises(ProtocolError):
        wire.decode_bytes(frame)


@pytest.mark.parametrize(
    "descr, match",
    [
        (["x", "|O", [2], 16], r"dtype expected one of .*, got '\|O'"),
        (["x", "<f8", [3], 16], r"byte count expected 24 for shape \(3,\) <f8, got 16"),
        (["x", "<f8", [-1], 8], r"shape expected non-negative ints"),
        (["x", "<f8"], r"array descriptor expected"),
    ],
)
def test_bad_array_descriptors(descr, match):
    with pytest.raises(ProtocolError, match=match):
        wire.decode_bytes(_frame(_header(arrays=[descr]), b"\0" * 16))


def test_payload_length_must_match_arrays():
    with pytest.raises(ProtocolError, match=r"payload expected 8 bytes .* frame says 16"):
        wire.decode_bytes(_frame(_header(arrays=[["x", "<f8", [1], 8]]), b"\0" * 16))


def test_truncated_frame():
    frame = wire.encode_bytes(Message("fields", 0, 0.0, {"x": np.zeros(4)}))
    with pytest.raises(ProtocolError, match="malformed frame: expected"):
        wire.decode_bytes(frame[:-3])


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("type", "gossip", "message type expected one of"),
        ("step", "3", "step expected an int"),
        ("time", float("nan"), "time expected a finite number"),
    ],
)
def test_bad_header_fields(field, value, match):
    with pytest.raises(ProtocolError, match=match):
        wire.decode_bytes(_frame(_header(**{field: value})))


def test_prefix_layout_is_fixed():
    """16 bytes, little-endian: other implementations can frame without msgpack docs."""
    assert wire.PREFIX_SIZE == 16
    head, _ = wire.encode(Message("heartbeat"))
    magic, hlen, plen = struct.unpack("<4sIQ", head[:16])
    assert magic == b"MLDP" and hlen == len(head) - 16 and plen == 0
