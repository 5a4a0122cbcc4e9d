"""A wall-clock budget for a whole verification (`cdmp verify --timeout`).

`within(seconds)` arms it: Python code is interrupted by SIGALRM (main thread,
POSIX) with `TimeExpired`, and every solver call asks `remaining()` for its own
time limit, so a long Clarabel solve stops too. `TimeExpired` derives from
BaseException on purpose: the broad ``except Exception`` that turns a failed
optional attempt into a note must not turn a timeout into "not certified for
another reason".
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading
import time

_deadline: float | None = None


class TimeExpired(BaseException):
    """The verification's time budget is spent."""


def remaining() -> float | None:
    """Seconds left (at least a millisecond), or None when no budget is set."""
    if _deadline is None:
        return None
    left = _deadline - time.monotonic()
    if left <= 0:
        raise TimeExpired("the time budget is spent")
    return max(left, 1e-3)


def solver_options() -> dict:
    """Clarabel options that keep one solve within the budget."""
    left = remaining()
    return {} if left is None else {"time_limit": left}


def _timed_out(err: BaseException) -> bool:
    """Whether `err`'s chain of causes holds a TimeExpired."""
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, TimeExpired):
            return True
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return False


@contextlib.contextmanager
def within(seconds: float | None):
    """Run the block with a budget of `seconds` (None: no budget)."""
    global _deadline
    if seconds is None:
        yield
        return
    if not (seconds > 0 and math.isfinite(seconds)):
        raise ValueError(f"a time budget must be a positive number, got {seconds}")
    _deadline = time.monotonic() + seconds
    use_alarm = hasattr(signal, "setitimer") and \
        threading.current_thread() is threading.main_thread()
    if use_alarm:
        def _expire(signum, frame):
            raise TimeExpired(f"the time budget of {seconds:g} s is spent")

        def _unraisable(info, previous=sys.unraisablehook):
            # an alarm that lands in a callback (an import lock's, a __del__) is swallowed
            # by Python, which would print a traceback: say nothing, the alarm repeats
            if not isinstance(info.exc_value, TimeExpired):
                previous(info)

        old = signal.signal(signal.SIGALRM, _expire)
        old_hook, sys.unraisablehook = sys.unraisablehook, _unraisable
        # repeating: if one raise is swallowed, the next lands in ordinary code
        signal.setitimer(signal.ITIMER_REAL, seconds, 0.25)
    try:
        yield
    except TimeExpired:
        raise
    except BaseException as err:
        # an alarm raised inside a Python function that C code called (numpy asking
        # casadi's __array__) comes back as that C code's own error, e.g. SystemError
        # "returned a result with an exception set", with the TimeExpired as its cause
        if _timed_out(err):
            raise TimeExpired(f"the time budget of {seconds:g} s is spent") from err
        raise
    finally:
        _deadline = None
        if use_alarm:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
            sys.unraisablehook = old_hook
