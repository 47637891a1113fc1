"""docs/protocol.md is complete and true: a whole run's traffic, heard by a third party's
client, decodes with a schema built from the doc's tables alone, and every sample carries the
tag the doc describes, computed from the run key with hashlib alone."""

from __future__ import annotations

from pathlib import Path

import pytest

from .attack import wire
from .attack.doc_schema import Schema
from .harness import ROOT, started_run

pytestmark = pytest.mark.slow  # whole runs: outside the fast set

SCENARIO = ROOT / "scenarios" / "sweep-10s.toml"
MESSAGES = {  # the key table: key → its messages
    "plan": ("Plan",),
    "ack": ("PlanAck", "PlanNack"),
    "leader/state": ("RobotState",),
    "follower/state": ("RobotState",),
    "leader/cmd": ("JointCommand",),
    "follower/cmd": ("JointCommand",),
    "leader/sensors": ("Sensors",),
    "follower/sensors": ("Sensors",),
}
PUBLISHER = {"plan": "leader", "ack": "follower", "leader/sensors": "simhost"}


async def test_a_runs_traffic_decodes_with_the_docs_schema_and_tags(tmp_path: Path) -> None:
    schema = Schema(ROOT / "docs" / "protocol.md")
    heard: dict[str, wire.Client] = {}

    def listen(run: str, endpoint: str) -> None:
        client = wire.Client(endpoint)
        for key in wire.keys_of(run).values():
            client.record(key)
        heard["client"] = client

    # through a router: it routes the listener's subscriptions to every publisher from the start
    async with started_run(
        tmp_path, SCENARIO, world="lipm", router=True, on_world_ready=listen
    ) as run:
        codes = await run.wait_all(180)
        run_key = bytes.fromhex(run.key_file.read_text().strip())
        keys = wire.keys_of(run.run)
    client = heard["client"]
    try:
        assert set(codes.values()) == {0}
        for name, kinds in MESSAGES.items():
            samples = client.taken(keys[name])
            assert samples, f"nothing heard on {keys[name]}"
            decoder = schema.decoder(*kinds)
            publisher = PUBLISHER.get(
                name, "simhost" if name.endswith("sensors") else name.split("/")[0]
            )
            for payload, attachment in samples:
                decoder.decode(payload)  # raises on anything the doc does not allow
                assert attachment == wire.tag(run_key, publisher, keys[name], payload), name
    finally:
        client.close()
