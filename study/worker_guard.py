"""A pool worker that exits as soon as the process that started it is gone (even after kill -9).

This module imports nothing heavy on purpose: a spawned worker imports it to run its initializer
before anything else (torch, the environments), so the watch starts within moments of the worker's
start instead of after seconds of imports during which a killed parent would leave it running.
"""

from __future__ import annotations

import os
import threading
import time

POLL_SECONDS = 0.1


def exit_with_parent(parent: int) -> None:
    """Pool initializer: exit the worker once its parent ``parent`` is gone; its unfinished episode is
    resumed by the next run, so nothing half-done is written by an orphan."""
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(POLL_SECONDS)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()
