"""The Rerun viewer: found beside the interpreter that runs Tandem (the venv's `bin/`, whether or
not the venv is activated), started detached on a port, reached by its gRPC URL.

A viewer started here never shares a pipe with the process that started it (its output goes to
/dev/null, it runs in a session of its own): a supervisor reading that process's stdout sees the
end of it when the process ends, whatever the viewer does.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

from common.errors import TandemError

DEFAULT_PORT = 9876  # Rerun's own default
START_TIMEOUT_S = 20.0  # wall: a software-rendered viewer takes a few seconds to listen


class ViewerError(TandemError):
    """No viewer to be found or started; says what to check."""


def rerun_binary() -> str:
    """The `rerun` command of the installed rerun-sdk: beside this interpreter first (a venv's
    bin/, activated or not), else on PATH."""
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError(
            f"no rerun command beside {sys.executable} nor on PATH: install rerun-sdk "
            "into the interpreter that runs tandem (pip install rerun-sdk)"
        )
    return found


def grpc_url(port: int, host: str = "127.0.0.1") -> str:
    """The URL an SDK streams to a viewer listening on `port`."""
    return f"rerun+http://{host}:{port}/proxy"


def listening(port: int, host: str = "127.0.0.1") -> bool:
    """Whether something accepts TCP connections on host:port."""
    with socket.socket() as probe:
        probe.settimeout(0.2)
        return probe.connect_ex((host, port)) == 0


def spawn_viewer(port: int = DEFAULT_PORT, timeout_s: float = START_TIMEOUT_S) -> str:
    """A viewer listening on `port`: the one already there, or a new one started detached
    (rerun_binary). Its gRPC URL; ViewerError when it does not listen within timeout_s."""
    url = grpc_url(port)
    if listening(port):
        return url
    argv = [rerun_binary(), "--port", str(port), "--expect-data-soon", "--hide-welcome-screen"]
    try:
        process = subprocess.Popen(
            argv,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError as exc:
        raise ViewerError(f"cannot start the viewer ({argv[0]}): {exc}") from exc
    give_up = time.monotonic() + timeout_s
    while not listening(port):
        status = process.poll()
        if status is not None:
            raise ViewerError(
                f"the viewer ({argv[0]}) exited with status {status} before listening on port "
                f"{port}: is there a display (DISPLAY or WAYLAND_DISPLAY)? Else stream to a "
                "viewer elsewhere (--rerun connect=URL) or save and open later (tandem view)"
            )
        if time.monotonic() > give_up:
            raise ViewerError(f"the viewer did not listen on port {port} within {timeout_s} s")
        time.sleep(0.1)
    return url


def open_recording(path: Path, web: bool = False) -> int:
    """Open a saved recording in the viewer (native, or the web viewer served locally); its
    exit status when it is closed."""
    if not path.is_file():
        raise ViewerError(f"no recording at {path}")
    argv = [rerun_binary(), *(["--web-viewer"] if web else []), str(path)]
    return subprocess.run(argv, check=False).returncode
