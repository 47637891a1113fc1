"""docs/protocol.md names every message, every field and every key kind."""

from __future__ import annotations

import msgspec

from common.protocol.keys import RunKeys
from common.protocol.messages import ALL_MESSAGES, PlanAction

from .conftest import ROOT


def test_protocol_doc_lists_every_message_and_field() -> None:
    text = (ROOT / "docs" / "protocol.md").read_text()
    for kind in (*ALL_MESSAGES, PlanAction):
        assert f"**{kind.__name__}**" in text, kind.__name__
        for name in msgspec.structs.fields(kind):
            assert f"`{name.name}`" in text, f"{kind.__name__}.{name.name}"


def test_protocol_doc_lists_every_key() -> None:
    text = (ROOT / "docs" / "protocol.md").read_text()
    keys = RunKeys("RUN")
    for key in (keys.plan(), keys.ack(), keys.state("leader")):
        assert key.replace("RUN", "<run>") in text
    for leaf in ("cmd", "sensors", "alive"):
        assert f"/{leaf}" in text
