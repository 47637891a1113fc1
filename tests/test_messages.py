"""Wire messages round-trip, and strict decoding rejects everything that is not a message."""

from __future__ import annotations

import contextlib
import math

import msgspec
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.protocol.codec import Codec, ProtocolError, Rejections, Stamper, encode
from common.protocol.keys import KeyExprError, RunKeys
from common.protocol.messages import ALL_MESSAGES, SCHEMA_VERSION, JointCommand, Message, RobotState

from .strategies import messages


@pytest.mark.parametrize("kind", ALL_MESSAGES, ids=lambda k: k.__name__)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_every_message_round_trips(kind: type[Message], data: st.DataObject) -> None:
    message = data.draw(messages(kind))
    decoded = Codec(kind).decode("k", encode(message))
    assert decoded == message
    assert decoded.schema == SCHEMA_VERSION


def _state(**overrides: object) -> dict[str, object]:
    fields: dict[str, object] = {
        "type": "RobotState",
        "sender": "leader",
        "seq": 3,
        "sent_ns": 10,
        "tick": 3,
        "com_x": [0.0, 0.1, 0.0],
        "com_y": [0.0, 0.0, 0.0],
        "zmp_measured": [0.0, 0.0],
        "zmp_reference": [0.0, 0.0],
        "support": "double",
    }
    fields.update(overrides)
    return fields


def test_the_hand_built_state_is_valid() -> None:
    """The baseline for the rejections below decodes."""
    Codec(RobotState).decode("k", msgspec.msgpack.encode(_state()))


@pytest.mark.parametrize(
    ("overrides", "reason"),
    [
        ({"com_x": [math.nan, 0.0, 0.0]}, "Expected `float`"),
        ({"com_x": [math.inf, 0.0, 0.0]}, "Expected `float`"),
        ({"zmp_measured": [1e9, 0.0]}, "<= 1000.0"),
        ({"tick": -1}, ">= 0"),
        ({"tick": "3"}, "Expected `int`"),
        ({"support": "hopping"}, "Invalid enum value 'hopping'"),
        ({"extra": 1}, "unknown field `extra`"),
        ({"schema": 2}, "Invalid enum value 2"),
        ({"type": "JointCommand"}, "Invalid value 'JointCommand'"),
        ({"sender": "a b"}, "sender"),
    ],
)
def test_invalid_fields_are_rejected_with_the_field_named(
    overrides: dict[str, object], reason: str
) -> None:
    with pytest.raises(ProtocolError) as caught:
        Codec(RobotState).decode(
            "tandem/r/leader/state", msgspec.msgpack.encode(_state(**overrides))
        )
    assert reason in str(caught.value)
    assert "tandem/r/leader/state" in str(caught.value)


@given(st.binary(max_size=200))
def test_garbage_bytes_never_escape_as_anything_but_protocol_errors(payload: bytes) -> None:
    with contextlib.suppress(ProtocolError):
        Codec(RobotState).decode("k", payload)


def test_naive_datetimes_are_rejected() -> None:
    from datetime import datetime

    from common.protocol.messages import PlanAction

    raw = msgspec.msgpack.encode({"command": "stand", "execute_at": datetime(2030, 1, 1)})
    with pytest.raises(msgspec.ValidationError, match="timezone"):
        msgspec.msgpack.decode(raw, type=PlanAction)


def test_rejections_are_counted_per_key() -> None:
    rejections = Rejections()
    codec = Codec(JointCommand)
    for payload in (b"\x01", b"\xc1"):
        with pytest.raises(ProtocolError) as caught:
            codec.decode("a", payload)
        rejections.record(caught.value)
    assert rejections.counts["a"] == 2 and rejections.total == 2


def test_stamper_numbers_messages_in_order() -> None:
    stamper = Stamper("leader", lambda: 42)
    assert [stamper.header()["seq"] for _ in range(3)] == [0, 1, 2]
    assert stamper.header()["sent_ns"] == 42


def test_run_keys() -> None:
    keys = RunKeys("run-1")
    assert keys.plan() == "tandem/run-1/leader/plan"
    assert keys.state("follower") == "tandem/run-1/follower/state"
    assert keys.sensors("leader") == "tandem/run-1/leader/sensors"
    assert keys.alive("simhost") == "tandem/run-1/alive/simhost"
    with pytest.raises(KeyExprError, match="run id"):
        RunKeys("a/b")
    with pytest.raises(KeyExprError, match="unknown robot"):
        keys.state("simhost")
