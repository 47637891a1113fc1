"""Running a process's main: SIGINT and SIGTERM stop it cleanly, sessions closed."""

from __future__ import annotations

import asyncio
import logging
import signal
from collections.abc import Awaitable, Callable
from types import FrameType

log = logging.getLogger("tandem.runtime")


def run_until_signalled(
    main: Callable[[], Awaitable[int]], name: str, interrupted_status: int = 0
) -> int:
    """asyncio.run(main()), cancelled by SIGINT or SIGTERM.

    Cancellation unwinds main's `async with` blocks, so Zenoh sessions close and the process
    exits (a zenoh-python process with an open session would not). Returns main's status, or
    `interrupted_status` after a signal that main let through cleanly.
    """

    async def runner() -> int:
        loop = asyncio.get_running_loop()
        task = asyncio.current_task()
        assert task is not None
        caught: list[str] = []

        def on_signal(sig: signal.Signals) -> None:
            if not caught:
                log.warning("%s: %s received, stopping", name, sig.name)
                caught.append(sig.name)
                task.cancel()

        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, on_signal, sig)
        try:
            return await main()
        except asyncio.CancelledError:
            if caught:
                return interrupted_status
            raise
        finally:
            for sig in (signal.SIGINT, signal.SIGTERM):
                loop.remove_signal_handler(sig)

    return asyncio.run(runner())


class InterruptError(BaseException):
    """SIGINT or SIGTERM arrived (raised in the main thread, wherever it waits).

    A BaseException, as KeyboardInterrupt is: a signal landing inside an `except Exception`
    (logging's own handlers have one around every write) must still unwind the process."""


def run_blocking_until_signalled(
    main: Callable[[], int], name: str, interrupted_status: int = 0
) -> int:
    """main() in this thread; SIGINT or SIGTERM raise InterruptError where it waits (every wait
    of the tick loops is interruptible), unwinding its `with` blocks so that sessions close.
    Returns main's status, or `interrupted_status` after a signal."""
    caught: list[str] = []

    def on_signal(number: int, frame: FrameType | None) -> None:
        if not caught:
            caught.append(signal.Signals(number).name)
            log.warning("%s: %s received, stopping", name, caught[0])
            raise InterruptError(caught[0])

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return main()
    except InterruptError:
        return interrupted_status
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
