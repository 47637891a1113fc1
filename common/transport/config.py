"""Zenoh session configuration from our own typed settings, or from a Zenoh JSON5 file."""

from __future__ import annotations

import enum
import json
from dataclasses import dataclass
from pathlib import Path

import zenoh

from common.errors import TandemError


class TransportError(TandemError):
    """A session could not be opened or used; says what to check."""


class Mode(enum.StrEnum):
    PEER = "peer"
    CLIENT = "client"
    ROUTER = "router"


@dataclass(frozen=True)
class SessionConfig:
    """Mode, explicit endpoints, and multicast scouting (off by default: give endpoints).

    With `config_file` the file is the base and only the fields given here override it.
    Endpoints look like `tcp/127.0.0.1:7447`.
    """

    mode: Mode = Mode.PEER
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    config_file: str | None = None

    def to_zenoh(self) -> zenoh.Config:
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
