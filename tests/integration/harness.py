"""Starting real peer processes for integration tests and reading their JSON-line reports."""

from __future__ import annotations

import sys
from pathlib import Path
from types import TracebackType

from deploy.supervisor import Child, free_port

ROOT = Path(__file__).resolve().parents[2]

__all__ = ["ROOT", "PeerProcess", "free_port"]


class PeerProcess(Child):
    """`python -m MODULE ARGS` from the repository root, as an async context manager."""

    def __init__(self, module: str, *args: str) -> None:
        super().__init__(module, [sys.executable, "-m", module, *args], cwd=ROOT)

    async def __aenter__(self) -> PeerProcess:
        await self.start()
        return self

    async def __aexit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.stop()
