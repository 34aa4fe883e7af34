"""Channels between the two solvers: a pair of POSIX FIFOs, or memory (tests).

FIFO layout: a private directory (mode 0700) holding ``mech_to_flow`` and
``flow_to_mech`` (mode 0600); each side writes one and reads the other.

Opening cannot deadlock and cannot hang (the issue's known traps):

1. open the *read* end with ``O_NONBLOCK`` (succeeds at once, no writer needed);
2. open the *write* end with ``O_NONBLOCK`` in a retry loop until the deadline
   ``timeouts.open``: it fails with ``ENXIO`` while the peer has not opened its
   read end; a peer that never starts is an :class:`IpcTimeout`;
3. raise the pipe buffer to 1 MiB (``F_SETPIPE_SZ``, best effort);
4. wait for the peer's first heartbeat: before any writer connected a
   non-blocking read returns b"" just like EOF, so EOF means a dead peer only
   after the first byte arrived.

Each channel then runs two daemon threads:

* a *reader* that always drains the peer's FIFO into a queue of decoded
  messages (so the peer's writes never block on us, whatever we do: this is
  what makes the Jacobi exchange of arrays far larger than the pipe buffer
  deadlock-free), drops heartbeats after noting their arrival, and reports
  EOF (dead peer) and silence longer than ``timeouts.io`` (hung peer);
* a *writer* that writes queued frames with ``poll`` (every write has a
  deadline) and sends a heartbeat whenever it has been idle for
  ``timeouts.heartbeat``, so a slow but alive peer is never taken as dead.

Errors seen by either thread are re-raised in the caller's thread at the next
:meth:`send`, :meth:`recv` or :meth:`check` (and by :class:`ipc.progress.Progress`
updates inside a solver's subcycles).
"""

from __future__ import annotations

import errno
import fcntl
import os
import queue
import select
import stat
import threading
import time
from pathlib import Path

import numpy as np

from . import wire
from .errors import IpcError, IpcTimeout, LostPeer, PeerAborted, ProtocolError
from .schedule import Timeouts
from .wire import Message

ROLES = ("mech", "flow")
PIPE_SIZE = 1 << 20
_POLL_SLICE = 0.2


def peer_of(role: str) -> str:
    if role not in ROLES:
        raise ValueError(f"role must be 'mech' or 'flow', got {role!r}")
    return "flow" if role == "mech" else "mech"


def fifo_paths(fifo_dir: Path, role: str) -> tuple[Path, Path]:
    """(write path, read path) of ``role`` in ``fifo_dir``."""
    peer = peer_of(role)
    return Path(fifo_dir) / f"{role}_to_{peer}", Path(fifo_dir) / f"{peer}_to_{role}"


def make_fifo_dir(parent: str | Path | None = None, prefix: str = "mldpm-ipc-") -> Path:
    """A new private directory (0700) with both FIFOs (0600) in it."""
    import tempfile

    d = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    os.chmod(d, 0o700)
    for role in ROLES:
        os.mkfifo(fifo_paths(d, role)[0], 0o600)
    return d


def remove_fifo_dir(d: str | Path, also: tuple[str, ...] = ()) -> None:
    """Remove the FIFOs, the regular files named in ``also`` and their directory
    (ignores what is already gone).

    Never follows a symlink (issue 13.9: one planted in the temp folder made the
    stale clean-up delete files in its target): ``d`` is opened with ``O_NOFOLLOW``
    and its entries removed relative to that descriptor, each only if it is what it
    should be (a FIFO, a regular file) and not a link.
    """
    d = Path(d)
    try:
        dfd = os.open(d, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC)
    except OSError:  # gone, or a symlink / not a directory: not ours to empty
        return
    try:
        wanted = [(fifo_paths(d, role)[0].name, stat.S_ISFIFO) for role in ROLES]
        wanted += [(name, stat.S_ISREG) for name in also]
        for name, is_kind in wanted:
            try:
                if is_kind(os.stat(name, dir_fd=dfd, follow_symlinks=False).st_mode):
                    os.unlink(name, dir_fd=dfd)
            except OSError:
                pass
    finally:
        os.close(dfd)
    try:
        d.rmdir()
    except OSError:
        pass


def _ensure_fifo(p: Path) -> None:
    try:
        os.mkfifo(p, 0o600)
    except FileExistsError:
        pass
    st = os.lstat(p)
    if not stat.S_ISFIFO(st.st_mode):
        raise ProtocolError(f"{p}: expected a FIFO, found another kind of file")
    if st.st_uid != os.getuid():
        raise ProtocolError(f"{p}: FIFO owned by uid {st.st_uid}, expected {os.getuid()}")
    if st.st_mode & 0o077:
        raise ProtocolError(
            f"{p}: FIFO mode {oct(st.st_mode & 0o777)} lets others in; expected 0600"
        )


class _Base:
    """What both channels share: the error slot, stats, checked receive."""

    def __init__(self, role: str, timeouts: Timeouts | None = None):
        self.role = role
        self.peer = peer_of(role)
        self.timeouts = timeouts or Timeouts()
        self.bytes_sent = 0
        self.bytes_received = 0
        self._error: BaseException | None = None
        #: the peer's abort, which explains any EOF that follows it
        self._abort: PeerAborted | None = None
        self._inbox: queue.Queue = queue.Queue()
        self._closed = False

    # errors found by helper threads surface here
    def _fail(self, exc: BaseException) -> None:
        if self._error is None:
            self._error = exc
        self._inbox.put(None)

    def check(self) -> None:
        """Raise the error a helper thread saw (dead or hung peer, bad frame);
        a peer's abort message takes precedence over the EOF that follows it."""
        if self._abort is not None:
            raise self._abort
        if self._error is not None:
            raise self._error

    def _incoming(self, msg: Message) -> None:
        """A decoded non-heartbeat message from the peer."""
        if msg.type == "abort" and self._abort is None:
            self._abort = PeerAborted(
                f"{self.peer} aborted: {msg.meta.get('error', '(no message)')}"
            )
        self._inbox.put(msg)

    def recv(self, timeout: float | None = None) -> Message:
        """The next non-heartbeat message; an ``abort`` raises :class:`PeerAborted`.

        ``timeout`` bounds the total wait; default: wait as long as the peer
        keeps sending heartbeats (silence is caught by the reader)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            try:
                msg = self._inbox.get(timeout=_POLL_SLICE)
            except queue.Empty:
                msg = None
                if deadline is not None and time.monotonic() > deadline:
                    raise IpcTimeout(
                        f"{self.role}: no message from {self.peer} within {timeout:g} s"
                    ) from None
            if msg is None:
                self.check()
                continue
            if msg.type == "abort":
                self.check()
            return msg


class FifoChannel(_Base):
    """The real channel: two FIFOs, a reader and a writer thread.

    Parameters
    ----------
    fifo_dir
        Private directory holding (or to hold) the two FIFOs.
    role
        "mech" or "flow": which FIFO this side writes.
    timeouts
        Open / silence / heartbeat deadlines [s].
    max_payload
        Largest payload accepted from the peer [bytes]; larger frames are refused
        before anything is allocated.
    """

    def __init__(
        self,
        fifo_dir: str | Path,
        role: str,
        timeouts: Timeouts | None = None,
        max_payload: int = wire.MAX_PAYLOAD,
    ):
        super().__init__(role, timeouts)
        self.fifo_dir = Path(fifo_dir)
        self.max_payload = max_payload
        self.tx_path, self.rx_path = fifo_paths(self.fifo_dir, role)
        self._rfd = -1
        self._wfd = -1
        self._outbox: queue.Queue = queue.Queue()
        self._sent_upto = 0
        self._queued = 0
        self._sent_cv = threading.Condition()
        self._stop = threading.Event()
        self._last_rx = time.monotonic()
        self._connected = threading.Event()
        self._threads: list[threading.Thread] = []

    # ------------------------------------------------------------------ open
    def open(self) -> FifoChannel:
        """Open both ends (see module doc); returns once the peer is connected."""
        t = self.timeouts
        deadline = time.monotonic() + t.open
        if not self.fifo_dir.is_dir():
            raise IpcError(
                f"{self.role}: the FIFO folder {self.fifo_dir} does not exist or is "
                "not a folder; --coupled takes the folder mldpm-run makes (run the "
                "case with mldpm-run, or make the folder, mode 0700, for both)"
            )
        for p in (self.tx_path, self.rx_path):
            _ensure_fifo(p)
        self._rfd = os.open(self.rx_path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
        while True:
            try:
                self._wfd = os.open(self.tx_path, os.O_WRONLY | os.O_NONBLOCK | os.O_CLOEXEC)
                break
            except OSError as exc:
                if exc.errno != errno.ENXIO:
                    raise
                if time.monotonic() > deadline:
                    self._close_fds()
                    raise IpcTimeout(
                        f"{self.role}: the {self.peer} solver did not open its end of "
                        f"{self.fifo_dir} within {t.open:g} s (timeouts.open); "
                        f"is it running? (start it with --coupled {self.fifo_dir})"
                    ) from None
                time.sleep(0.01)
        for fd in (self._wfd, self._rfd):
            try:
                fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, PIPE_SIZE)
            except (OSError, AttributeError):
                pass  # keep the default size; correctness does not depend on it
        self._last_rx = time.monotonic()
        for target, name in ((self._reader, "reader"), (self._writer, "writer")):
            th = threading.Thread(target=target, name=f"ipc-{self.role}-{name}", daemon=True)
            th.start()
            self._threads.append(th)
        while not self._connected.wait(_POLL_SLICE):
            self.check()
            if time.monotonic() > deadline:
                self.close()
                raise IpcTimeout(
                    f"{self.role}: the {self.peer} solver opened its read end but never "
                    f"wrote within {t.open:g} s (timeouts.open)"
                )
        self.check()
        return self

    # ------------------------------------------------------------------ sending
    def send(self, msg: Message, wait: bool = True) -> None:
        """Queue a message for the writer thread; with ``wait`` return once written.

        With ``wait=False`` the arrays must stay untouched until :meth:`wait_sent`."""
        self.check()
        if self._closed:
            raise ProtocolError(f"{self.role}: send on a closed channel")
        head, bufs = wire.encode(msg)
        size = len(head) + sum(len(b) for b in bufs)
        with self._sent_cv:
            self._queued += size
            target = self._queued
        self._outbox.put((head, bufs, size))
        if wait:
            self.wait_sent(target)

    def wait_sent(self, target: int | None = None) -> None:
        """Block until everything queued so far has been written (or an error)."""
        with self._sent_cv:
            target = self._queued if target is None else target
            while self._sent_upto < target:
                if self._error is not None:
                    break
                self._sent_cv.wait(_POLL_SLICE)
        self.check()

    def _write_all(self, buf, deadline_gap: float) -> None:
        mv = memoryview(buf).cast("B") if not isinstance(buf, memoryview) else buf
        off, n = 0, len(mv)
        poller = select.poll()
        poller.register(self._wfd, select.POLLOUT)
        last = time.monotonic()
        while off < n:
            try:
                k = os.write(self._wfd, mv[off : off + (1 << 22)])
                off += k
                self.bytes_sent += k
                if k:
                    last = time.monotonic()
                continue
            except BlockingIOError:
                pass
            except BrokenPipeError:
                raise LostPeer(
                    f"{self.role}: the {self.peer} solver is gone (EPIPE writing to its FIFO)"
                ) from None
            if self._stop.is_set():
                raise LostPeer(f"{self.role}: channel closed while writing")
            for _fd, ev in poller.poll(int(_POLL_SLICE * 1000)):
                if ev & (select.POLLERR | select.POLLHUP):
                    raise LostPeer(
                        f"{self.role}: the {self.peer} solver is gone (its read end closed)"
                    )
            if time.monotonic() - last > deadline_gap:
                raise IpcTimeout(
                    f"{self.role}: the {self.peer} solver did not read for "
                    f"{deadline_gap:g} s (timeouts.io); is it hung?"
                )

    def _writer(self) -> None:
        hb = self.timeouts.heartbeat
        beat_head = wire.encode(Message("heartbeat"))[0]
        try:
            self._write_all(beat_head, self.timeouts.io)  # first byte: "connected"
            while not self._stop.is_set():
                try:
                    item = self._outbox.get(timeout=hb)
                except queue.Empty:
                    self._write_all(beat_head, self.timeouts.io)
                    continue
                if item is None:
                    break
                head, bufs, size = item
                self._write_all(head, self.timeouts.io)
                for b in bufs:
                    self._write_all(b, self.timeouts.io)
                with self._sent_cv:
                    self._sent_upto += size
                    self._sent_cv.notify_all()
        except IpcError as exc:
            self._fail(exc)
        except OSError as exc:
            self._fail(LostPeer(f"{self.role}: writing to {self.peer} failed: {exc}"))
        finally:
            with self._sent_cv:
                self._sent_cv.notify_all()

    # ------------------------------------------------------------------ receiving
    def _read_into(self, mv: memoryview) -> None:
        off, n = 0, len(mv)
        poller = select.poll()
        poller.register(self._rfd, select.POLLIN)
        while off < n:
            try:
                k = os.readv(self._rfd, [mv[off:]])
            except BlockingIOError:
                k = None
            if k:
                off += k
                self.bytes_received += k
                self._last_rx = time.monotonic()
                if not self._connected.is_set():
                    self._connected.set()
                continue
            if k == 0:
                if self._connected.is_set():
                    raise LostPeer(f"{self.role}: the {self.peer} solver is gone (EOF on its FIFO)")
                time.sleep(0.01)  # no writer connected yet: b"" is not EOF
            else:
                poller.poll(int(_POLL_SLICE * 1000))
            if self._stop.is_set():
                raise _Stopped()
            silent = time.monotonic() - self._last_rx
            if self._connected.is_set() and silent > self.timeouts.io:
                raise IpcTimeout(
                    f"{self.role}: no message or heartbeat from the {self.peer} solver for "
                    f"{silent:.1f} s (timeouts.io = {self.timeouts.io:g} s); is it hung?"
                )

    def _reader(self) -> None:
        prefix = bytearray(wire.PREFIX_SIZE)
        try:
            while not self._stop.is_set():
                self._read_into(memoryview(prefix))
                hlen, plen = wire.parse_prefix(bytes(prefix), self.max_payload)
                raw = bytearray(hlen)
                self._read_into(memoryview(raw))
                h, descr = wire.parse_header(bytes(raw), plen)
                arrays = {}
                for name, dtype, shape, nb in descr:
                    a = np.empty(shape, dtype=dtype)
                    if nb:
                        self._read_into(memoryview(a).cast("B"))
                    arrays[name] = a
                if h["type"] == "heartbeat":
                    continue
                self._incoming(wire.message_from(h, arrays))
        except _Stopped:
            pass
        except IpcError as exc:
            self._fail(exc)
        except OSError as exc:
            self._fail(LostPeer(f"{self.role}: reading from {self.peer} failed: {exc}"))

    # ------------------------------------------------------------------ closing
    def close(self, flush_timeout: float = 5.0) -> None:
        """Let queued frames go out (up to ``flush_timeout``), stop threads, close fds."""
        if self._closed:
            return
        self._closed = True
        self._outbox.put(None)
        for th in self._threads:
            if th.name.endswith("writer"):
                th.join(flush_timeout)
        self._stop.set()
        for th in self._threads:
            th.join(1.0)
        self._close_fds()

    def abort(self, error: str, step: int = -1, t: float = 0.0) -> None:
        """Best effort: tell the peer why we stop, then close."""
        if not self._closed and self._error is None and self._wfd >= 0:
            try:
                self.send(Message("abort", step, t, meta={"error": error}), wait=False)
            except IpcError:
                pass
        self.close(flush_timeout=2.0)

    def _close_fds(self) -> None:
        for name in ("_wfd", "_rfd"):
            fd = getattr(self, name)
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
                setattr(self, name, -1)


class _Stopped(Exception):
    pass


class MemoryChannel(_Base):
    """In-process stand-in for the FIFO pair, same wire format (unit tests).

    Make a connected pair with :func:`memory_pair`; run each side's coupling
    loop in its own thread."""

    def __init__(
        self, role: str, timeouts: Timeouts | None = None, max_payload: int = wire.MAX_PAYLOAD
    ):
        super().__init__(role, timeouts)
        self.max_payload = max_payload
        self.other: MemoryChannel | None = None

    def open(self) -> MemoryChannel:
        return self

    def send(self, msg: Message, wait: bool = True) -> None:
        self.check()
        if self._closed or self.other is None:
            raise LostPeer(f"{self.role}: the {self.peer} side is closed")
        frame = wire.encode_bytes(msg)
        self.bytes_sent += len(frame)
        self.other._deliver(frame)

    def send_raw(self, frame: bytes) -> None:
        """Deliver arbitrary bytes as a frame (fault-injection tests)."""
        assert self.other is not None
        self.other._deliver(frame)

    def _deliver(self, frame: bytes) -> None:
        self.bytes_received += len(frame)
        try:
            msg = wire.decode_bytes(frame, self.max_payload)
        except IpcError as exc:
            self._fail(exc)
            return
        if msg.type != "heartbeat":
            self._incoming(msg)

    def wait_sent(self, target: int | None = None) -> None:
        self.check()

    def close(self, flush_timeout: float = 0.0) -> None:
        if self._closed:
            return
        self._closed = True
        if self.other is not None and not self.other._closed:
            self.other._fail(LostPeer(f"{self.other.role}: the {self.role} side closed"))

    def abort(self, error: str, step: int = -1, t: float = 0.0) -> None:
        if not self._closed and self.other is not None:
            try:
                self.send(Message("abort", step, t, meta={"error": error}))
            except IpcError:
                pass
        self.close()


def memory_pair(
    timeouts: Timeouts | None = None, max_payload: int = wire.MAX_PAYLOAD
) -> tuple[MemoryChannel, MemoryChannel]:
    """(mech side, flow side) of a connected in-memory channel."""
    a = MemoryChannel("mech", timeouts, max_payload)
    b = MemoryChannel("flow", timeouts, max_payload)
    a.other, b.other = b, a
    return a, b


__all__ = [
    "FifoChannel",
    "MemoryChannel",
    "memory_pair",
    "make_fifo_dir",
    "remove_fifo_dir",
    "fifo_paths",
    "peer_of",
    "PeerAborted",
]
