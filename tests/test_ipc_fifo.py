"""The FIFO channel between two real processes (ipc.channel.FifoChannel).

This test process plays "mech" in-process; ``tests/fake_solvers/peer.py`` plays
"flow" in a subprocess. Each test runs under a hard subprocess timeout; the
time bounds are generous for a loaded 2-core machine (the 50 MB exchange takes
well under a second here) but far below a hang.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ipc import wire
from ipc.channel import FifoChannel, make_fifo_dir, remove_fifo_dir
from ipc.errors import (
    EXIT_LOST_PEER,
    EXIT_PROTOCOL,
    EXIT_TIMEOUT,
    IpcTimeout,
    LostPeer,
    PeerAborted,
    ProtocolError,
)
from ipc.schedule import Timeouts
from ipc.wire import Message

HERE = Path(__file__).resolve().parent
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(HERE.parent), str(HERE)]))


@pytest.fixture
def fifo_dir():
    d = make_fifo_dir()
    yield d
    remove_fifo_dir(d)
    assert not d.exists()


def peer(fifo_dir, *args, io=10.0, hb=0.2, open_=10.0):
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "fake_solvers.peer",
            str(fifo_dir),
            "flow",
            *map(str, args),
            "--io",
            str(io),
            "--hb",
            str(hb),
            "--open",
            str(open_),
        ],
        env=ENV,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_private_dir_and_fifo_modes(fifo_dir):
    assert (fifo_dir.stat().st_mode & 0o777) == 0o700
    for name in ("mech_to_flow", "flow_to_mech"):
        st = (fifo_dir / name).stat()
        assert (st.st_mode & 0o777) == 0o600


@pytest.mark.slow
def test_jacobi_50MB_both_ways_no_deadlock(fifo_dir):
    """Both sides send 50 MB before receiving: 800x the pipe buffer."""
    n = int(50e6 / 8)
    p = peer(fifo_dir, "jacobi", 2, 50)
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=10, io=10, heartbeat=0.2)).open()
    t0 = time.monotonic()
    for k in range(2):
        ch.send(
            Message("fields", k, float(k), {"x": np.arange(n, dtype=np.float64) + k + 1000}),
            wait=False,
        )
        msg = ch.recv(timeout=20)
        ch.wait_sent()
        assert msg.step == k
        np.testing.assert_array_equal(msg.fields["x"], np.arange(n, dtype=np.float64) + k)
    dt = time.monotonic() - t0
    ch.close()
    assert p.wait(20) == 0, p.stderr.read()
    assert dt < 15.0, f"two 50 MB Jacobi exchanges took {dt:.1f} s"


def test_peer_that_never_starts_times_out(fifo_dir):
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=1.0, io=3.0, heartbeat=0.5))
    t0 = time.monotonic()
    with pytest.raises(
        IpcTimeout,
        match=r"the flow solver did not open its end of .* within "
        r"1 s \(timeouts.open\)",
    ):
        ch.open()
    assert 0.9 < time.monotonic() - t0 < 5.0


@pytest.mark.slow
def test_peer_timeout_seen_by_the_peer_process(fifo_dir):
    p = peer(fifo_dir, "hello", open_=1.0)
    assert p.wait(20) == EXIT_TIMEOUT
    assert "the mech solver did not open its end" in p.stderr.read()


def test_dead_peer_seen_within_seconds(fifo_dir):
    p = peer(fifo_dir, "sleep", 60)
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=10, io=30, heartbeat=0.2)).open()
    p.send_signal(signal.SIGKILL)
    p.wait(10)
    t0 = time.monotonic()
    with pytest.raises(LostPeer, match="the flow solver is gone"):
        ch.recv(timeout=20)
    assert time.monotonic() - t0 < 3.0
    ch.close()


@pytest.mark.slow
def test_slow_peer_is_not_killed_but_hung_one_is(fifo_dir):
    """io = 1.5 s: a peer silent for 3 s but beating its heart is fine; a stopped
    one (SIGSTOP: no heartbeats) is declared hung after io."""
    p = peer(fifo_dir, "sleep", 3.0, io=1.5, hb=0.2)
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=10, io=1.5, heartbeat=0.2)).open()
    msg = ch.recv(timeout=20)
    assert msg.type == "final"
    ch.close()
    p.wait(10)

    p = peer(fifo_dir, "sleep", 60, io=30, hb=0.2)
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=10, io=1.5, heartbeat=0.2)).open()
    os.kill(p.pid, signal.SIGSTOP)
    try:
        t0 = time.monotonic()
        with pytest.raises(IpcTimeout, match=r"no message or heartbeat from the flow solver"):
            ch.recv(timeout=20)
        assert time.monotonic() - t0 < 5.0
    finally:
        os.kill(p.pid, signal.SIGKILL)
        p.wait(10)
        ch.close()


def _raw_peer(fifo_dir, tmp_path, data: bytes):
    f = tmp_path / "frame.hex"
    f.write_text(data.hex())
    return peer(fifo_dir, "raw", f)


def _frame(header: dict, payload: bytes = b"") -> bytes:
    import msgpack

    h = msgpack.packb(header, use_bin_type=True)
    return wire.PREFIX.pack(wire.MAGIC, len(h), len(payload)) + h + payload


@pytest.mark.parametrize(
    "kind, match",
    [
        ("magic", r"expected magic b'MLDP', got b'GET '"),
        (
            "oversized",
            r"oversized frame: payload of 1000000000000 bytes exceeds the limit of "
            r"1048576 bytes",
        ),
        ("version", r"wrong protocol version: expected 1, got 2"),
        ("dtype", r"dtype expected one of .*, got '\|O'"),
    ],
)
def test_bad_frames_from_a_real_process_refused(fifo_dir, tmp_path, kind, match):
    good = {"v": 1, "type": "fields", "step": 0, "time": 0.0, "meta": {}, "arrays": []}
    data = {
        "magic": b"GET / HTTP/1.1\r\n\r\n",
        "oversized": wire.PREFIX.pack(wire.MAGIC, 10, 10**12) + b"\0" * 10,
        "version": _frame({**good, "v": 2}),
        "dtype": _frame({**good, "arrays": [["x", "|O", [1], 8]]}, b"\0" * 8),
    }[kind]
    p = _raw_peer(fifo_dir, tmp_path, data)
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=10, io=10, heartbeat=0.2), max_payload=1 << 20)
    try:
        with pytest.raises(ProtocolError, match=match):
            ch.open()  # the reader may see the bad frame already while connecting
            ch.recv(timeout=10)
    finally:
        ch.close()
        p.wait(20)


def test_abort_message_carries_the_error(fifo_dir):
    code = (
        "import sys; from ipc.channel import FifoChannel; from ipc.schedule import Timeouts;"
        f"c = FifoChannel({str(fifo_dir)!r}, 'flow', Timeouts(10, 10, 0.2)).open();"
        "c.abort('ValueError: Newton did not converge at t=3 s')"
    )
    p = subprocess.Popen([sys.executable, "-c", code], env=ENV)
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=10, io=10, heartbeat=0.2))
    # on a loaded machine the abort may already be there when open() returns
    with pytest.raises(PeerAborted, match="flow aborted: ValueError: Newton did not converge"):
        ch.open()
        ch.recv(timeout=10)
    ch.close()
    assert p.wait(10) == 0


def test_writing_to_dead_peer_is_lost_peer_not_hang(fifo_dir):
    p = peer(fifo_dir, "sleep", 60)
    ch = FifoChannel(fifo_dir, "mech", Timeouts(open=10, io=30, heartbeat=0.2)).open()
    p.kill()
    p.wait(10)
    t0 = time.monotonic()
    with pytest.raises(LostPeer):
        for _ in range(50):  # 50 x 8 MB: would block forever on a pipe nobody reads
            ch.send(Message("fields", 0, 0.0, {"x": np.zeros(10**6)}))
    assert time.monotonic() - t0 < 5.0
    ch.close()
    assert EXIT_LOST_PEER != EXIT_PROTOCOL  # distinct codes (scripts rely on it)


@pytest.mark.parametrize(
    "spoil, match",
    [
        ("mode", r"FIFO mode 0o644 lets others in; expected 0600"),
        ("file", r"expected a FIFO, found another kind of file"),
    ],
)
def test_fifo_that_others_can_open_is_refused(fifo_dir, spoil, match):
    """A FIFO readable by others, or a regular file in its place, is refused
    before anything is opened (the private-directory rule of docs/ipc.md)."""
    path = fifo_dir / "flow_to_mech"
    if spoil == "mode":
        os.chmod(path, 0o644)
    else:
        path.unlink()
        path.write_text("")
    with pytest.raises(ProtocolError, match=match):
        FifoChannel(fifo_dir, "mech", Timeouts(open=1, io=3, heartbeat=0.5)).open()
    path.unlink()
