"""The OBC process's loop around its core: how it stops."""

from __future__ import annotations

import os
import signal
import threading
import time

from obc.config import ObcConfig
from obc.process import IDLE_WAIT_S, ObcEndpoints, ObcProcess


def test_sigterm_ends_an_idle_obc_at_once_not_after_its_poll_timeout() -> None:
    """A signal handler runs between poll's retries (PEP 475): without a descriptor that wakes
    the poll, an OBC told to stop would sleep out its idle wait first, and every run's stop
    would wait that long for its OBCs."""
    local = ("127.0.0.1", 0)
    proc = ObcProcess(ObcConfig(1, 1), ObcEndpoints(sim=("127.0.0.1", 9), hil_bind=local,
                                                    gcs_bind=local), None, None)
    previous = signal.signal(signal.SIGTERM, proc.stop)
    sent: list[float] = []

    def terminate() -> None:
        time.sleep(0.1)  # the loop is in its idle wait by then
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGTERM)

    killer = threading.Thread(target=terminate)
    try:
        killer.start()
        proc.run()
        took_s = time.monotonic() - sent[0]
    finally:
        killer.join()
        signal.signal(signal.SIGTERM, previous)
    assert took_s < IDLE_WAIT_S / 2, f"the loop ended {took_s:.3f} s after SIGTERM"
