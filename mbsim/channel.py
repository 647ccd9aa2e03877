"""Messages between a process and a process it forks, through two pipes.

:class:`Link` is one end: it sends pickled messages on one pipe and receives them from the
other. A message's arrays travel out of band (pickle protocol 5): the sending thread pickles
only their layout, and a writer thread writes them from their own memory, so sending never
waits for the other end. Received bytes go into one buffer that is reused, and each message is
unpickled from it.

Why not ``multiprocessing.Queue``: its feeder thread pickles the arrays into the message (about
1 ms for a message of eight step records, 1.3 MB, against 0.19 ms out of band), holding the
interpreter lock that the process's own compiled kernels hold most of the time, and its
receiving side allocates a new buffer for every read of the pipe: for the sensitivities' step
records (200 MB on the 90 km/h ride) the receiving process spent 3-4 ms of CPU a message, where
reading the pipe itself takes 0.4 ms (2.7 GB/s here).
"""

from __future__ import annotations

import os
import pickle
import queue
import select
import struct
import threading

try:
    import fcntl
except ImportError:                     # no fcntl (nor fork, :func:`mbsim.sensitivity_runs.helper_wanted`)
    fcntl = None

HEADER = struct.Struct("<QQ")
"""A message's pickle length in bytes and its number of out-of-band buffers (each buffer's
length follows, :data:`LENGTH`, then the pickle, then the buffers)."""
LENGTH = struct.Struct("<Q")
PIPE_CAPACITY = 1 << 20
"""Bytes a pipe holds (Linux's default limit for raising it, ``/proc/sys/fs/pipe-max-size``;
where it cannot be raised the pipe keeps its own, 64 kB)."""


class Closed(Exception):
    """The other end is gone: its pipe ended."""


class Link:
    """One end of a pair of pipes created before a fork (:func:`pair`): after the fork each
    process keeps its end and closes the other (:meth:`keep`)."""

    def __init__(self, read_fd: int, write_fd: int, unused: tuple[int, int]):
        self._read_fd, self._write_fd, self._unused = read_fd, write_fd, unused
        self._outgoing: queue.SimpleQueue = queue.SimpleQueue()
        self._writer: threading.Thread | None = None
        self._buffer = bytearray(1 << 16)
        self._have = 0                  # bytes received, not yet unpickled

    def keep(self):
        """In the process that uses this end: close the other end's descriptors and start the
        writer thread."""
        for fd in self._unused:
            os.close(fd)
        self._unused = ()
        self._writer = threading.Thread(target=self._write, name="mbsim-link-writer", daemon=True)
        self._writer.start()

    def close(self):
        """Stop the writer and close the descriptors, once the other end is gone (a write it
        has not taken would otherwise keep the writer waiting)."""
        self.finish_sending()
        for fd in (self._read_fd, self._write_fd) + tuple(self._unused):
            try:
                os.close(fd)
            except OSError:
                pass
        self._unused = ()

    # -- sending -------------------------------------------------------------------------------
    def put(self, message):
        """Send ``message``. Its contiguous arrays go out of band, written later from their
        own memory: they must not change until sent (a step record's never do)."""
        buffers = []
        data = pickle.dumps(message, protocol=5, buffer_callback=buffers.append)
        raws = [b.raw() for b in buffers]
        head = HEADER.pack(len(data), len(raws)) + b"".join(LENGTH.pack(r.nbytes) for r in raws)
        self._outgoing.put([memoryview(head), memoryview(data)] + raws)

    def finish_sending(self):
        """Wait until every message sent has been written (the other end has read all but a
        pipe's worth of them, or is gone)."""
        if self._writer is not None:
            self._outgoing.put(None)
            self._writer.join()
            self._writer = None

    def _write(self):
        """The writer thread: each message's parts in turn, blocking on the pipe (without the
        interpreter lock); after the other end is gone, the rest is dropped."""
        gone = False
        while True:
            parts = self._outgoing.get()
            if parts is None:
                return
            for part in parts:
                while part and not gone:
                    try:
                        part = part[os.write(self._write_fd, part):]
                    except OSError:                   # the other end is gone (or closed here)
                        gone = True

    # -- receiving -----------------------------------------------------------------------------
    def poll(self):
        """The messages that have come, without waiting."""
        out = []
        while True:
            message = self._next()
            if message is not None:
                out.append(message)
                continue
            if not select.select([self._read_fd], [], [], 0)[0]:
                return out
            self._fill()

    def get(self, timeout: float | None = None):
        """The next message, waiting at most ``timeout`` s (None: as long as it takes); None if
        none came in that time. :class:`Closed` when the other end has ended its pipe."""
        while True:
            message = self._next()
            if message is not None:
                return message
            if not select.select([self._read_fd], [], [], timeout)[0]:
                return None
            self._fill()

    def _fill(self):
        """Read what the pipe holds into the buffer's free part (growing it for a message
        longer than the buffer)."""
        if self._have == len(self._buffer):
            self._buffer.extend(bytes(len(self._buffer)))
        n = os.readv(self._read_fd, [memoryview(self._buffer)[self._have:]])
        if n == 0:
            raise Closed("the other end of the pipe is closed")
        self._have += n

    def _next(self):
        """The first complete message in the buffer, removed from it, or None (its out-of-band
        buffers copied out of the buffer, which is reused)."""
        if self._have < HEADER.size:
            return None
        size, count = HEADER.unpack_from(self._buffer)
        start = HEADER.size + count * LENGTH.size
        if self._have < start:
            return None
        lengths = [LENGTH.unpack_from(self._buffer, HEADER.size + i * LENGTH.size)[0] for i in range(count)]
        end = start + size + sum(lengths)
        if end > len(self._buffer):
            self._buffer.extend(bytes(end - len(self._buffer)))
        if self._have < end:
            return None
        with memoryview(self._buffer) as view:
            buffers, at = [], start + size
            for n in lengths:
                buffers.append(bytearray(view[at:at + n]))
                at += n
            message = pickle.loads(view[start:start + size], buffers=buffers)
        rest = self._have - end
        if rest:
            self._buffer[:rest] = self._buffer[end:self._have]        # (copied before it is moved)
        self._have = rest
        return message


def pair() -> tuple[Link, Link]:
    """Two pipes and an end for each process: ``(parent, child)``; call it before the fork and
    :meth:`Link.keep` in each process after it."""
    down_read, down_write = os.pipe()       # parent → child
    up_read, up_write = os.pipe()           # child → parent
    for fd in (down_write, up_write):
        try:
            fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, PIPE_CAPACITY)
        except (AttributeError, OSError):   # not Linux, or not allowed: the pipe keeps its size
            pass
    parent = Link(up_read, down_write, unused=(down_read, up_write))
    child = Link(down_read, up_write, unused=(up_read, down_write))
    return parent, child
