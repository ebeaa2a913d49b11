"""A time limit for one point of a sweep: :func:`deadline`.

The point runs in the calling thread (the serial loop, or a Dask worker's task thread);
a timer thread raises :class:`PointTimeout` in it when the time is up, through CPython's
asynchronous exceptions (``PyThreadState_SetAsyncExc``). Such an exception is delivered
at the thread's next Python instruction: at once in Python code (the smooth laws' SciPy
integrators, the Newton loops, the reference simulator), and when the call returns from
compiled code (numba kernels, whose loops are bounded by their step limits). Nothing is
paid where no point runs out of time but one timer per point (~0.1 ms, against 10 ms to
1 s per point).
"""

from __future__ import annotations

import contextlib
import ctypes
import threading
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


@contextlib.contextmanager
def deadline(seconds: float | None) -> Iterator[None]:
    """Raise :class:`PointTimeout` in this thread if the block runs ``seconds`` or longer.

    ``None`` or 0: no limit. The exception never escapes past the block: a timer that
    fires as the block ends either raises inside it or is withdrawn before it is
    delivered (one lock orders the two).
    """
    if not seconds:
        yield
        return
    target = threading.get_ident()
    lock = threading.Lock()
    state = {"armed": True, "fired": False}

    def fire() -> None:
        with lock:
            if state["armed"]:
                state["fired"] = True
                _raise_in(target, PointTimeout)

    timer = threading.Timer(seconds, fire)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        with lock:
            state["armed"] = False
            if state["fired"]:  # raised but perhaps not delivered yet: withdraw it
                _raise_in(target, None)
        timer.cancel()
