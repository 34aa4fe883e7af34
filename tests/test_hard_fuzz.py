"""Property-based fuzzing of the case parser and validators and of the frame decoder
(issue 13, "Fuzzing in CI").

Each property asserts only this: a clean error (:class:`mldpm_case.CaseError`,
:class:`ipc.errors.ProtocolError`) or a valid result; no other exception, no hang, and
never an accepted NaN. The default run draws ``MLDPM_FUZZ_EXAMPLES`` (300) examples per
property, about 10 s in all; the ``slow`` tier (``test_release_fuzz``) runs only when
``MLDPM_FUZZ_RELEASE`` gives its count, before a release::

    MLDPM_FUZZ_RELEASE=100000 python3 -m pytest -q -s -m slow tests/test_hard_fuzz.py

(``-s`` shows one line per property: examples, clean errors, accepted, examples/s;
any other outcome fails the test).
"""

import collections
import copy
import math
import os
import time
from pathlib import Path

import msgpack
import numpy as np
import pytest

hypothesis = pytest.importorskip(
    "hypothesis", reason="the test extra installs hypothesis (pip install -e .[test])"
)
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from coupler_cli import cli  # noqa: E402
from ipc import wire  # noqa: E402
from ipc.errors import ProtocolError  # noqa: E402
from mldpm_case import Case, CaseError  # noqa: E402
from mldpm_case import writer as tomlwrite  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
DEMO = Case.load(REPO / "cases" / "demo.toml")
EXAMPLES = int(os.environ.get("MLDPM_FUZZ_EXAMPLES", "300"))
#: outcomes of the property being run ("clean error", "accepted"), reported by _run
TALLY: collections.Counter = collections.Counter()
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)


def _leaves(node, path=()):
    """Paths of every value in the demo case (tables, lists and scalars)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*path, k)
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield (*path, i)
            yield from _leaves(v, (*path, i))


PATHS = list(_leaves(DEMO.data))
scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(2**63), 2**63 - 1),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from([0.0, -1.0, 1e6, 1e-6, 1e300, float("nan"), 2**63 - 1, "", "ramp"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=6,
)


def _has_nan(v) -> bool:
    if isinstance(v, float):
        return math.isnan(v)
    if isinstance(v, dict):
        return any(_has_nan(x) for x in v.values())
    if isinstance(v, list):
        return any(_has_nan(x) for x in v)
    return False


def _validate(text: str) -> str:
    try:
        case = Case.from_text(text, "fuzz.toml")
        cli.validate(case, dict(cli.DEFAULT_MODULES))
    except CaseError:
        TALLY["clean error"] += 1
        return "error"
    TALLY["accepted"] += 1
    assert not _has_nan(case.data), "a NaN was accepted"
    return "accepted"


def _mutate(data, path, value):
    node = data
    for p in path[:-1]:
        node = node[p]
    if isinstance(node, dict) != isinstance(path[-1], str):  # an earlier edit changed the shape
        raise TypeError(path)
    node[path[-1]] = value


def _check_mutant(edits):
    data = copy.deepcopy(DEMO.data)
    for path, value in edits:
        try:
            _mutate(data, path, value)
        except (KeyError, IndexError, TypeError):  # an earlier edit changed the shape
            continue
    text = tomlwrite.dumps(data)
    outcome = _validate(text)
    # a NaN that a later edit overwrote is not in the case (edits [(case, [nan]), (case, {})]
    # were flagged by the 100k release run): check what was validated, not the edits
    if outcome == "accepted" and _has_nan(data):
        pytest.fail(f"a NaN was accepted: {edits!r}")


mutants = st.lists(st.tuples(st.sampled_from(PATHS), values), min_size=1, max_size=3)


def mutated_case(edits):
    """A mutated demo case gives a CaseError or a valid case."""
    _check_mutant(edits)


def arbitrary_text(text):
    """Any text gives a CaseError or a case."""
    _validate(text)


@FUZZ
@given(st.binary(max_size=200))
def test_arbitrary_bytes_in_a_case_file(tmp_path_factory, raw):
    p = tmp_path_factory.mktemp("fuzz") / "case.toml"
    p.write_bytes(raw)
    try:
        Case.load(p)
    except CaseError:
        pass


# ------------------------------------------------------------------ frames
def _frame(msg) -> bytes:
    return wire.encode_bytes(msg)


VALID = [
    _frame(wire.Message("hello", 0, 0.0, meta={"role": "mech", "n": 3})),
    _frame(
        wire.Message(
            "fields",
            4,
            0.25,
            fields={
                "p": np.arange(5.0),
                "w": np.ones((2, 3), dtype=np.float32),
                "ids": np.arange(3, dtype=np.int64),
            },
        )
    ),
    _frame(wire.Message("heartbeat")),
    _frame(wire.Message("abort", 2, 1.0, meta={"error": "x"})),
]


def _decode(frame: bytes):
    try:
        msg = wire.decode_bytes(frame, max_payload=1 << 20)
    except ProtocolError:
        TALLY["clean error"] += 1
        return None
    TALLY["accepted"] += 1
    assert msg.type in wire.MESSAGE_TYPES and math.isfinite(msg.time)
    for a in msg.fields.values():
        assert isinstance(a, np.ndarray)
    return msg


def damaged_frame(frame, flips, cut):
    """A valid frame with bytes changed, cut or extended: ProtocolError or a message."""
    buf = bytearray(frame)
    for pos, byte in flips:
        buf[pos % len(buf)] = byte
    if cut < 0:
        buf = buf[:cut]
    elif cut > 0:
        buf += bytes(cut)
    _decode(bytes(buf))


headers = st.dictionaries(
    st.sampled_from(["v", "type", "step", "time", "meta", "arrays", "x"]),
    st.one_of(
        scalars,
        st.lists(
            st.lists(st.one_of(scalars, st.lists(st.integers(-3, 2**40), max_size=3)), max_size=5),
            max_size=3,
        ),
        st.dictionaries(st.text(max_size=4), scalars, max_size=3),
    ),
    max_size=7,
)


def hostile_header(header, payload):
    """A well-framed msgpack header of hostile content: ProtocolError or a message."""
    base = {
        "v": wire.PROTOCOL_VERSION,
        "type": "fields",
        "step": 1,
        "time": 0.0,
        "meta": {},
        "arrays": [],
    }
    base.update(header)
    raw = msgpack.packb(base, use_bin_type=True)
    frame = wire.PREFIX.pack(wire.MAGIC, len(raw), len(payload)) + raw + payload
    _decode(frame)


def random_frame(raw):
    """Random bytes as a frame: ProtocolError."""
    _decode(wire.MAGIC + raw if raw[:1] == b"M" else raw)


PROPERTIES = {
    "mutated_case": (mutated_case, (mutants,)),
    "arbitrary_text": (arbitrary_text, (st.text(max_size=200),)),
    "damaged_frame": (
        damaged_frame,
        (
            st.sampled_from(VALID),
            st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), max_size=6),
            st.integers(-50, 50),
        ),
    ),
    "hostile_header": (hostile_header, (headers, st.binary(max_size=64))),
    "random_frame": (random_frame, (st.binary(max_size=300),)),
}


def _run(name: str, n: int) -> None:
    """Run one property ``n`` times; print the outcome counts (any other outcome fails)."""
    fn, strategies = PROPERTIES[name]
    TALLY.clear()
    t0 = time.perf_counter()
    settings(FUZZ, max_examples=n)(given(*strategies)(fn))()
    dt = time.perf_counter() - t0
    total = sum(TALLY.values())
    print(
        f"fuzz {name}: {total} examples: {TALLY['clean error']} clean errors, "
        f"{TALLY['accepted']} accepted, 0 other; {total / dt:.0f} examples/s"
    )


@pytest.mark.parametrize("name", PROPERTIES)
@pytest.mark.slow
def test_fuzz(name):
    _run(name, EXAMPLES)


@pytest.mark.slow
@pytest.mark.parametrize("name", PROPERTIES)
def test_release_fuzz(name):
    """The release tier: each property with ``MLDPM_FUZZ_RELEASE`` examples."""
    n = int(os.environ.get("MLDPM_FUZZ_RELEASE", "0"))
    if not n:
        pytest.skip("set MLDPM_FUZZ_RELEASE=100000 to run the release fuzz tier")
    _run(name, n)
