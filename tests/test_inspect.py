"""What `tandem topics` and `tandem echo` make of samples off the wire: decoded by the wire's
codec, their tags checked as the receivers check them, counted per key."""

from __future__ import annotations

from common.protocol.auth import RunAuth, new_run_key
from common.protocol.codec import Stamper, encode
from common.protocol.messages import JointCommand
from common.transport.tap import RawSample
from deploy.inspect import KeyStats, TagCheck, decode, run_key

KEY = "tandem/r1/leader/cmd"


def _sample(key: str, payload: bytes, attachment: bytes | None, at_ns: int = 0) -> RawSample:
    return RawSample(key, payload, attachment, at_ns)


def _command(sender: str = "leader") -> bytes:
    return encode(JointCommand(**Stamper(sender, lambda: 0).header(), tick=3, positions=[0.1]))


def test_a_sample_decodes_to_its_message_and_garbage_says_why() -> None:
    message = decode(_sample(KEY, _command(), None))
    assert isinstance(message, JointCommand) and message.tick == 3
    assert isinstance(decode(_sample(KEY, b"\x01\x02", None)), str)


def test_tags_are_checked_as_the_receivers_check_them() -> None:
    """With the run key: the publisher's tag verifies; another run key's, another role's, or
    none at all are refused, each with its reason; without the key nothing is checked."""
    key, payload = new_run_key(), _command()
    leader, follower = RunAuth(key, "r1", "leader"), RunAuth(key, "r1", "follower")
    check = TagCheck(key)
    assert check(_sample(KEY, payload, leader.attach(KEY, payload))) is None
    stranger = RunAuth(new_run_key(), "r1", "leader").attach(KEY, payload)
    assert "bad tag" in str(check(_sample(KEY, payload, stranger)))
    assert "only the leader" in str(check(_sample(KEY, payload, follower.attach(KEY, payload))))
    assert "no tag" in str(check(_sample(KEY, payload, None)))
    assert TagCheck(None)(_sample(KEY, payload, None)) == "unchecked"


def test_a_key_counts_types_senders_sizes_refusals_and_its_rate() -> None:
    """100 commands 10 ms apart, the last 10 with no tag: a rate of 100 Hz over the window,
    one type and sender, their mean size, 10 refused as untagged."""
    key, payload = new_run_key(), _command()
    auth, check, stats = RunAuth(key, "r1", "leader"), TagCheck(key), KeyStats(KEY)
    for i in range(100):
        sample = _sample(KEY, payload, auth.attach(KEY, payload) if i < 90 else None, i * 10**7)
        stats.add(sample, decode(sample), check(sample))
    row = stats.row(99 * 10**7)
    assert row["rate_hz"] == 100.0 and row["count"] == 100
    assert row["type"] == "JointCommand" and row["senders"] == ["leader"]
    assert row["mean_bytes"] == len(payload) and row["tagged"] == 90
    assert row["tag_refused"] == {"unauthenticated: no tag": 10}
    assert stats.row(10 * 10**9)["rate_hz"] == 0.0  # quiet for longer than the window took


def test_keys_are_taken_within_a_run() -> None:
    assert run_key("r1") == "tandem/r1/**"
    assert run_key(None, "leader/state") == "tandem/*/leader/state"
    assert run_key("r1", "tandem/r2/leader/state") == "tandem/r2/leader/state"
