"""The live stream of a process's recording to a viewer, from a child process of its own.

A viewer that is slow, gone, or that accepts a connection and never reads must not slow the
robots. Rerun's gRPC sink buffers without bound and its `disconnect` (and the SDK's exit hook)
waits for the viewer to take everything (measured: a sink that never reads keeps a process from
exiting for ever). So a process never streams itself: it hands each tick's samples
(common/viz/columns.py) to a bounded queue, without waiting — a full queue drops the batch and
counts it — and a child process takes them from the queue and streams them, batched into
columns every STREAM_PERIOD_S. At the end the child gets CLOSE_WAIT_S to pass on what it holds
and is killed past it. The process's own file (`<role>.rrd`) is written apart from all this
and stays whole.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import queue
import time
from pathlib import Path
from typing import Any

from common.viz.blueprint import run_blueprint
from common.viz.columns import Sample, send_samples

log = logging.getLogger("tandem.viz")

QUEUE_BATCHES = 2000  # ≈ 20 s of ticks waiting for a slow viewer
STREAM_PERIOD_S = 0.05  # wall: the child sends what it holds this often
CLOSE_WAIT_S = 1.0  # wall: what the child may take at the end before it is killed
APPLICATION_ID = "tandem"


class LiveRelay:
    """A child process streaming this process's samples to the viewer at `url`."""

    def __init__(
        self, url: str, run: str, role: str, ts_s: float, log_path: Path | None = None
    ) -> None:
        self.url = url
        context = multiprocessing.get_context("spawn")  # no fork of a process with threads
        self._queue: Any = context.Queue(QUEUE_BATCHES)
        self._process = context.Process(
            target=relay_main,
            args=(url, run, ts_s, self._queue, os.getpid(), log_path),
            name=f"{role}-viewer-relay",
            daemon=True,
        )
        self._process.start()
        self.sent = 0  # batches handed to the child
        self.dropped = 0  # batches dropped: the queue was full (a slow or stuck viewer)
        self.closed = False

    def put(self, batch: list[Sample] | tuple[str, Any]) -> None:
        """A batch of samples (or a control item), never waiting."""
        if self.closed:
            return
        try:
            self._queue.put_nowait(batch)
            self.sent += 1
        except queue.Full:
            self.dropped += 1
            if self.dropped == 1 or self.dropped % 500 == 0:
                log.warning(
                    "live viewer at %s is not keeping up: %d batches dropped (the saved "
                    "recording is whole)",
                    self.url,
                    self.dropped,
                )

    def close(self, wait_s: float = CLOSE_WAIT_S) -> None:
        """Tell the child to finish; kill it past `wait_s`. Never waits longer."""
        if self.closed:
            return
        self.closed = True
        with contextlib.suppress(queue.Full):  # full: the child is stuck, and will be killed
            self._queue.put_nowait(None)
        self._process.join(wait_s)
        if self._process.is_alive():
            log.warning("live viewer at %s: the relay did not finish in %.1f s", self.url, wait_s)
            self._process.kill()
            self._process.join(1.0)
        self._queue.cancel_join_thread()  # what is still queued is dropped, not waited for
        self._queue.close()


def relay_main(
    url: str, run: str, ts_s: float, source: Any, parent: int, log_path: Path | None
) -> None:
    """The child: stream every batch from `source` to the viewer until None comes (or its
    parent is gone); then flush for at most CLOSE_WAIT_S and leave without the SDK's blocking
    disconnect. Its standard streams go to `log_path` (or nowhere), never its parent's: a
    supervisor reading those must see them end when the parent ends."""
    sink = os.open(str(log_path) if log_path else os.devnull, os.O_WRONLY | os.O_CREAT, 0o644)
    for fd in (1, 2):
        os.dup2(sink, fd)
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s relay %(levelname)s %(message)s")
    try:
        _stream(url, run, ts_s, source, parent)
    except Exception:
        log.exception("the live stream to %s failed", url)
    os._exit(0)  # the SDK's exit hook would wait for a viewer that may never read


def _stream(url: str, run: str, ts_s: float, source: Any, parent: int) -> None:
    import rerun as rr

    stream = rr.RecordingStream(APPLICATION_ID, recording_id=run)
    stream.connect_grpc(url)
    log.info("streaming %s to %s", run, url)
    pending: list[Sample] = []
    last_send = time.monotonic()
    done = False
    while not done:
        try:
            item = source.get(timeout=STREAM_PERIOD_S)
        except queue.Empty:
            item = [] if os.getppid() == parent else None
        if item is None:
            done = True
        elif isinstance(item, tuple) and item and item[0] == "blueprint":
            stream.send_blueprint(run_blueprint(item[1]))
        elif isinstance(item, tuple) and item and item[0] == "name":
            stream.send_recording_name(item[1])
        else:
            pending.extend(item)
        if pending and (done or time.monotonic() - last_send >= STREAM_PERIOD_S):
            send_samples(stream, pending, ts_s)
            pending = []
            last_send = time.monotonic()
    with contextlib.suppress(RuntimeError):  # what the viewer did not take is left behind
        stream.flush(timeout_sec=CLOSE_WAIT_S / 2)
    log.info("done")
