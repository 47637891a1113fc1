"""deploy/runtime.py: a signal stops a blocking main with the interrupted status."""

from __future__ import annotations

import os
import signal
import time

from deploy.runtime import run_blocking_until_signalled


def test_a_signal_inside_an_except_exception_still_interrupts() -> None:
    """SIGTERM delivered inside `try: ... except Exception` (as logging's handlers wrap every
    write) is not swallowed: main unwinds and the status is the interrupted one, not main's."""

    def main() -> int:
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5.0)  # the handler runs here, in the main thread
        except Exception:
            pass
        return 0

    assert run_blocking_until_signalled(main, "test", interrupted_status=130) == 130


def test_the_previous_handlers_come_back() -> None:
    before = signal.getsignal(signal.SIGINT)
    assert run_blocking_until_signalled(lambda: 7, "test", interrupted_status=130) == 7
    assert signal.getsignal(signal.SIGINT) is before
