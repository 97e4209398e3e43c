"""A helper thread of the loop: work done every few milliseconds while the loop runs (the compiled loop
releases the GIL): the log writer's drain, the excitation feeder's fill, the step record's drain."""

from __future__ import annotations

import contextlib
import threading


@contextlib.contextmanager
def periodic(work, period_s: float, name: str, wake: threading.Event | None = None):
    """Call ``work()`` every ``period_s`` (at once when ``wake`` is set) from a daemon thread while the body runs;
    a ``work`` that returns False is done. The caller does what is left after the body."""
    done, wake = threading.Event(), wake or threading.Event()

    def loop():
        while not done.is_set():
            wake.wait(period_s)
            wake.clear()
            if done.is_set() or work() is False:
                return
    thread = threading.Thread(target=loop, name=name, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        wake.set()
        thread.join()
