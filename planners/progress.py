"""A line on stderr that says what long work is doing and counts its seconds."""

from __future__ import annotations

import sys
import threading


class ticking:
    """A context that shows ``message`` and the seconds spent (a tqdm line on stderr) while it lasts.

    The line appears once the work has run ``delay`` seconds (default 2), so that quick work
    stays quiet. ``REGRASP_GYM_QUIET=1`` silences it.
    """

    def __init__(self, message: str, delay: float = 2.0):
        self.message, self.delay = message, delay

    def __enter__(self) -> ticking:
        import os

        from tqdm import tqdm

        self._bar = tqdm(desc=self.message, bar_format="{desc}: {elapsed}", file=sys.stderr, leave=True,
                         disable=bool(os.environ.get("REGRASP_GYM_QUIET")), delay=self.delay)
        self._stop = threading.Event()

        def tick():
            while not self._stop.wait(1.0):
                self._bar.refresh()

        self._thread = threading.Thread(target=tick, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self._bar.refresh()
        self._bar.close()
