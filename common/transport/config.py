"""Zenoh session configuration from our own typed settings, or from a Zenoh JSON5 file."""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import zenoh

from common.errors import TandemError

if TYPE_CHECKING:
    from common.protocol.auth import RunAuth


class TransportError(TandemError):
    """A session could not be opened or used; says what to check."""


class Mode(enum.StrEnum):
    PEER = "peer"
    CLIENT = "client"
    ROUTER = "router"


def mode_in_file(path: str) -> Mode | None:
    """The `mode` a Zenoh JSON5 file sets, if it sets one (a missing file: None, and opening
    the session then says so)."""
    if not Path(path).is_file():
        return None
    try:
        text = zenoh.Config.from_file(path).get_json("mode")
    except zenoh.ZError as exc:
        raise TransportError(f"zenoh config file {path} is invalid: {exc}") from exc
    return Mode(json.loads(text)) if text and text != "null" else None


@dataclass(frozen=True)
class SessionConfig:
    """Mode, explicit endpoints, and multicast scouting (off by default: give endpoints).

    With `config_file` the file is the base and only the fields given here override it.
    With `tls_dir` the session uses mutual TLS with the role's certificate from that directory
    (and, in router mode, the access control of common/transport/security.py). With `auth`
    every message is tagged and verified (common/protocol/auth.py).
    Endpoints look like `tcp/127.0.0.1:7447` (`tls/HOST:PORT` with TLS).
    """

    mode: Mode = Mode.PEER
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    config_file: str | None = None
    tls_dir: str | None = None
    role: str = "tool"  # whose certificate, with tls_dir
    auth: RunAuth | None = None
    credentials: Path | None = None  # a TLS router's user:password file (with auth)

    def to_zenoh(self) -> zenoh.Config:
        if self.tls_dir is not None:
            return self._tls()
        if self.config_file is not None:
            path = Path(self.config_file)
            if not path.is_file():
                raise TransportError(f"zenoh config file {path} does not exist")
            try:
                config = zenoh.Config.from_file(str(path))
            except zenoh.ZError as exc:
                raise TransportError(f"zenoh config file {path} is invalid: {exc}") from exc
        else:
            config = zenoh.Config()
        config.insert_json5("mode", json.dumps(self.mode.value))
        if self.listen:
            config.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        if self.connect:
            config.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        config.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        return config

    def _tls(self) -> zenoh.Config:
        from common.transport.security import TlsFiles, tls_config

        if self.config_file is not None:
            raise TransportError("give either a TLS directory or a zenoh config file, not both")
        assert self.tls_dir is not None
        run_key = None if self.auth is None else self.auth.run_key
        document = tls_config(
            self.role,
            self.mode.value,
            self.listen,
            self.connect,
            TlsFiles(Path(self.tls_dir)),
            run_key=run_key,
            credentials=self.credentials,
        )
        try:
            return zenoh.Config.from_json5(json.dumps(document))
        except zenoh.ZError as exc:
            raise TransportError(f"the TLS config for the {self.role} is invalid: {exc}") from exc
