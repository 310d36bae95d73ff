"""Ctrl-C held back while a store write is in progress, so the write completes.

No units.  Standard library only.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator


@contextlib.contextmanager
def defer_sigint() -> Iterator[None]:
    """Hold Ctrl-C until the block ends, then raise :class:`KeyboardInterrupt` (main thread only).

    A write of several arrays (a batch of points: data first, status last) is never cut in the
    middle; the interrupt arrives right after it, as the handler that was installed would have
    had it: Python's default raises :class:`KeyboardInterrupt`, a caller's own handler is called,
    and a process that ignores SIGINT (``nohup``, a background job ``cmd &`` of a
    non-interactive shell) keeps ignoring it.  In another thread signals cannot be handled, and
    the block runs as it is.

    Examples
    --------
    >>> with defer_sigint():  # a Ctrl-C in here waits for the block's end
    ...     pass
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        yield  # ignored before the block, ignored in it
        return
    caught: list = []
    old = signal.signal(signal.SIGINT, lambda *a: caught.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if caught:
            if callable(old) and old is not signal.default_int_handler:
                old(*caught[0])
            else:
                raise KeyboardInterrupt
