"""A time limit for one point of a sweep: :func:`deadline`.

The point runs in the calling thread (the serial loop, or a Dask worker's task thread);
a timer thread raises :class:`PointTimeout` in it when the time is up, through CPython's
asynchronous exceptions (``PyThreadState_SetAsyncExc``). Such an exception is delivered
at the thread's next Python instruction: at once in Python code (the smooth laws' SciPy
integrators, the Newton loops, the reference simulator), and when the call returns from
compiled code (numba kernels, whose loops are bounded by their step limits). One
watchdog thread per process keeps the deadlines; a point pays arming and disarming it
(microseconds, against 10 ms to 1 s per point).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import threading
import time
from collections.abc import Iterator


class PointTimeout(BaseException):
    """Raised in a point's thread when its time is up.

    A BaseException, so that no ``except Exception`` of the simulator (a fallback to
    another method) takes it for a failure of one method and goes on.
    """


def _raise_in(thread_id: int, exc: type[BaseException] | None) -> None:
    """Deliver ``exc`` to the thread (None: withdraw one not delivered yet)."""
    ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread_id),
                                               ctypes.py_object(exc) if exc else None)


class _Watchdog:
    """One daemon thread per process that raises :class:`PointTimeout` in the threads
    whose deadline has passed (a thread per point would cost ~0.3 ms of CPU each)."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.armed: dict[int, list] = {}  # token -> [deadline, thread id, fired]
        self.thread: threading.Thread | None = None
        self.next_token = 0

    def token(self) -> int:
        with self.cond:
            self.next_token += 1
            return self.next_token

    def arm(self, token: int, seconds: float) -> None:
        with self.cond:
            if self.thread is None or not self.thread.is_alive():
                self.thread = threading.Thread(target=self._run, name="fdlab-point-deadline",
                                               daemon=True)
                self.thread.start()
            self.armed[token] = [time.monotonic() + seconds, threading.get_ident(), False]
            self.cond.notify()

    def disarm(self, token: int) -> None:
        with self.cond:
            entry = self.armed.pop(token, None)
            if entry is not None and entry[2]:  # raised, perhaps not delivered: withdraw it
                _raise_in(entry[1], None)

    def _run(self) -> None:
        with self.cond:
            while True:
                now = time.monotonic()
                waits = []
                for entry in self.armed.values():
                    if entry[2]:
                        continue
                    if entry[0] <= now:
                        entry[2] = True
                        _raise_in(entry[1], PointTimeout)
                    else:
                        waits.append(entry[0] - now)
                self.cond.wait(min(waits) if waits else None)


_watchdog = _Watchdog()


def _after_fork() -> None:  # a forked worker: no watchdog thread, and a lock never held
    global _watchdog
    _watchdog = _Watchdog()


os.register_at_fork(after_in_child=_after_fork)


@contextlib.contextmanager
def deadline(seconds: float | None) -> Iterator[None]:
    """Raise :class:`PointTimeout` in this thread if the block runs ``seconds`` or longer.

    ``None`` or 0: no limit. The exception never escapes past the block: a deadline that
    passes as the block ends either raises inside it or is withdrawn before it is
    delivered (the watchdog's lock orders the two).
    """
    if not seconds:
        yield
        return
    watchdog = _watchdog
    token = watchdog.token()
    try:
        watchdog.arm(token, seconds)
        yield
    finally:
        try:
            watchdog.disarm(token)
        except PointTimeout:  # delivered in there, before the entry was removed
            watchdog.disarm(token)  # (it fires once: this one cannot be interrupted)
            raise
