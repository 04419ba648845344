"""SIGINT and SIGTERM turned into one exception, so that the loop unwinds and sends STOP.

The first signal raises :class:`StopRequested` in the main thread wherever it is (a select on
the serial port returns at once), so STOP can go out within a few milliseconds instead of at the
next cycle.  Further signals are only recorded until the block ends, so they cannot interrupt
the STOP that is being sent.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

#: The signals that end a run.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequested(BaseException):
    """A stop signal arrived.  A BaseException, so that no ``except Exception`` swallows it."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def stop_signals_raise() -> Iterator[None]:
    """Within the block, the first SIGINT/SIGTERM raises StopRequested; later ones are held."""
    raised = False

    def handler(signum: int, frame: FrameType | None) -> None:
        nonlocal raised
        if not raised:
            raised = True
            raise StopRequested(signum)

    previous = {signum: signal.signal(signum, handler) for signum in STOP_SIGNALS}
    try:
        yield
    finally:
        for signum, old_handler in previous.items():
            signal.signal(signum, old_handler)
