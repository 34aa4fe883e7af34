"""Throughput and latency of the FIFO channel (``ipc.channel.FifoChannel``).

Two real processes (this script and a copy of itself started with ``--peer``)
open a private FIFO pair exactly as the solvers do and measure:

* ``oneway_MBps``: one side sends 10 MB float64 arrays (framed: msgpack header +
  raw bytes), the other receives them into fresh numpy arrays; MB/s = bytes /
  (time from the first send to the peer's acknowledgement of the last);
* ``jacobi_MBps``: a Jacobi sync point with 10 MB each way (both send, then
  both receive, as the runner does); MB/s per direction;
* ``jacobi_50MB_s``: the time of one Jacobi exchange of 50 MB each way (the
  issue's no-deadlock case, 800x the 64 KiB pipe buffer);
* ``sync_latency_us``: one empty sync point (a ``fields`` message without
  arrays each way, Jacobi order), median and 90th percentile over many;
* ``raw_fifo_MBps``: ``os.write``/``os.readv`` of the same bytes over a bare
  FIFO with the same 1 MiB pipe buffer, no framing, no threads: the ceiling.

MB = 1e6 bytes. Floor (issue 5): ``oneway_MBps`` >= 500 for 10 MB arrays. The
last line printed is one JSON object with all figures.

Run it alone on the machine (it is a throughput measurement)::

    flock /tmp/mldpm-heavy.lock python3 benchmarks/ipc_throughput.py
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from ipc.channel import PIPE_SIZE, FifoChannel, make_fifo_dir, remove_fifo_dir  # noqa: E402
from ipc.schedule import Timeouts  # noqa: E402
from ipc.wire import Message  # noqa: E402

MB = 1e6
FLOOR_MBPS = 500.0
TIMEOUTS = Timeouts(open=30.0, io=30.0, heartbeat=1.0)


def array(nbytes: int, seed: float) -> np.ndarray:
    return np.full(nbytes // 8, seed, dtype=np.float64)


def jacobi(ch: FifoChannel, step: int, fields: dict) -> Message:
    """One sync point in the runner's Jacobi order: queue own, receive, flush."""
    ch.send(Message("fields", step, float(step), fields), wait=False)
    msg = ch.recv(timeout=60.0)
    ch.wait_sent()
    return msg


def peer(fifo_dir: str, a: argparse.Namespace) -> None:
    """The other side: mirrors the sequence of :func:`main`."""
    ch = FifoChannel(fifo_dir, "flow", TIMEOUTS).open()
    big = array(a.size, 2.0)
    for _ in range(a.batches):
        for _ in range(a.reps):
            msg = ch.recv(timeout=60.0)
            assert msg.fields["x"].nbytes == a.size
        ch.send(Message("fields", 0, 0.0, {}))  # ack of the batch
    for k in range(a.batches * a.reps):
        jacobi(ch, k, {"x": big})
    jacobi(ch, 0, {"x": array(a.big, 3.0)})
    for k in range(a.lat):
        jacobi(ch, k, {})
    ch.send(Message("final", 0, 0.0))
    ch.recv(timeout=60.0)
    ch.close()


def raw_fifo(nbytes: int, reps: int) -> float:
    """MB/s of a bare FIFO between two processes (write side here)."""
    d = make_fifo_dir(prefix="mldpm-bench-")
    path = d / "mech_to_flow"
    code = (
        "import os,sys,fcntl\n"
        "fd=os.open(sys.argv[1],os.O_RDONLY)\n"
        f"fcntl.fcntl(fd,fcntl.F_SETPIPE_SZ,{PIPE_SIZE})\n"
        "buf=bytearray(1<<22); mv=memoryview(buf); n=0\n"
        "while True:\n"
        "    k=os.readv(fd,[mv])\n"
        "    if not k: break\n"
        "    n+=k\n"
        "print(n)\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, text=True
    )
    fd = os.open(path, os.O_WRONLY)
    try:
        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, PIPE_SIZE)
    except OSError:
        pass
    data = memoryview(array(nbytes, 1.0)).cast("B")
    t0 = time.perf_counter()
    for _ in range(reps):
        off = 0
        while off < nbytes:
            off += os.write(fd, data[off : off + (1 << 22)])
    os.close(fd)
    got = int(child.communicate(timeout=60)[0])
    dt = time.perf_counter() - t0
    remove_fifo_dir(d)
    assert got == nbytes * reps, (got, nbytes * reps)
    return nbytes * reps / dt / MB


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=10_000_000, help="array bytes [B] (10 MB)")
    ap.add_argument("--reps", type=int, default=10, help="messages per batch")
    ap.add_argument("--batches", type=int, default=3, help="batches (best and median reported)")
    ap.add_argument("--big", type=int, default=50_000_000, help="bytes of the big Jacobi exchange")
    ap.add_argument("--lat", type=int, default=2000, help="empty sync points timed")
    ap.add_argument("--peer", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.peer:
        peer(a.peer, a)
        return

    d = make_fifo_dir(prefix="mldpm-bench-")
    args = [
        f"--size={a.size}",
        f"--reps={a.reps}",
        f"--batches={a.batches}",
        f"--big={a.big}",
        f"--lat={a.lat}",
    ]
    child = subprocess.Popen([sys.executable, __file__, "--peer", str(d), *args])
    try:
        ch = FifoChannel(d, "mech", TIMEOUTS).open()
        x = array(a.size, 1.0)
        oneway = []
        for _ in range(a.batches):
            t0 = time.perf_counter()
            for k in range(a.reps):
                ch.send(Message("fields", k, float(k), {"x": x}), wait=False)
            ch.recv(timeout=60.0)
            oneway.append(a.size * a.reps / (time.perf_counter() - t0) / MB)
        jac = []
        for _ in range(a.batches):
            t0 = time.perf_counter()
            for k in range(a.reps):
                msg = jacobi(ch, k, {"x": x})
            jac.append(a.size * a.reps / (time.perf_counter() - t0) / MB)
            assert msg.fields["x"][0] == 2.0
        t0 = time.perf_counter()
        msg = jacobi(ch, 0, {"x": array(a.big, 4.0)})
        big_s = time.perf_counter() - t0
        assert msg.fields["x"].nbytes == a.big and msg.fields["x"][-1] == 3.0
        lat = []
        for k in range(a.lat):
            t0 = time.perf_counter()
            jacobi(ch, k, {})
            lat.append((time.perf_counter() - t0) * 1e6)
        ch.send(Message("final", 0, 0.0))
        ch.recv(timeout=60.0)
        ch.close()
        if child.wait(60) != 0:
            raise SystemExit(f"peer failed with exit code {child.returncode}")
    finally:
        if child.poll() is None:
            child.kill()
        remove_fifo_dir(d)
    raw = max(raw_fifo(a.size, a.reps) for _ in range(a.batches))
    lat.sort()
    res = {
        "array_MB": a.size / MB,
        "oneway_MBps": round(max(oneway), 1),
        "oneway_MBps_median": round(statistics.median(oneway), 1),
        "jacobi_MBps": round(max(jac), 1),
        "jacobi_MBps_median": round(statistics.median(jac), 1),
        "jacobi_50MB_s": round(big_s, 3),
        "sync_latency_us": round(statistics.median(lat), 1),
        "sync_latency_us_p90": round(lat[int(0.9 * len(lat))], 1),
        "raw_fifo_MBps": round(raw, 1),
        "floor_MBps": FLOOR_MBPS,
        "ok": max(oneway) >= FLOOR_MBPS,
    }
    print(
        f"10 MB arrays, one way: {res['oneway_MBps']:.0f} MB/s best, "
        f"{res['oneway_MBps_median']:.0f} median (floor {FLOOR_MBPS:.0f}); "
        f"raw FIFO {res['raw_fifo_MBps']:.0f} MB/s"
    )
    print(
        f"Jacobi 10 MB each way: {res['jacobi_MBps']:.0f} MB/s per direction; "
        f"50 MB each way in {big_s:.2f} s"
    )
    print(
        f"empty sync point: {res['sync_latency_us']:.0f} us median, "
        f"{res['sync_latency_us_p90']:.0f} us p90 over {a.lat}"
    )
    print(json.dumps(res))


if __name__ == "__main__":
    main()
