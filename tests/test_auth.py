"""Message authentication (common/protocol/auth.py): each message bound to its sender's role
and its run by a keyed tag, checked before decoding; the run key's files."""

from __future__ import annotations

import hashlib
import hmac
import stat
from pathlib import Path

import pytest

from common.protocol.auth import (
    RUN_KEY_ENV,
    RunAuth,
    RunKeyError,
    load_run_key,
    new_run_key,
    write_run_key,
)
from common.protocol.codec import ProtocolError, encode
from common.protocol.keys import ROBOTS, RunKeys
from common.protocol.messages import JointCommand
from common.transport.local import LocalBus
from common.transport.security import role_grants

KEY = bytes(range(32))
RUN = "run1"
KEYS = RunKeys(RUN)
PAYLOAD = encode(JointCommand(sender="leader", seq=0, sent_ns=0, tick=3, positions=[0.0] * 22))


def _kind(auth: RunAuth, key: str, payload: bytes, attachment: bytes | None) -> str:
    with pytest.raises(ProtocolError) as caught:
        auth.verify(key, payload, attachment)
    return caught.value.kind


def test_the_tag_is_the_documented_mac() -> None:
    """attachment = 2 ‖ role code ‖ BLAKE2b(key = K_role, digest size 16)(key ‖ 0 ‖ payload), with
    K_role = HMAC-SHA256(run key, "tandem/role-key/<role>") (docs/protocol.md), computed here
    from hashlib alone."""
    key = KEYS.cmd("leader")
    role_key = hmac.new(KEY, b"tandem/role-key/leader", hashlib.sha256).digest()
    tag = hashlib.blake2b(key.encode() + b"\x00" + PAYLOAD, key=role_key, digest_size=16).digest()
    assert RunAuth(KEY, RUN, "leader").attach(key, PAYLOAD) == bytes((2, 1)) + tag


def test_a_genuine_message_verifies_and_every_forgery_is_refused_with_its_reason() -> None:
    leader, simhost = RunAuth(KEY, RUN, "leader"), RunAuth(KEY, RUN, "simhost")
    key = KEYS.cmd("leader")
    attachment = leader.attach(key, PAYLOAD)
    assert simhost.verify(key, PAYLOAD, attachment) == PAYLOAD
    assert _kind(simhost, key, PAYLOAD, None) == "no tag"
    assert _kind(simhost, key, PAYLOAD, attachment[:-1]) == "malformed tag"
    assert _kind(simhost, key, PAYLOAD + b"\x00", attachment) == "bad tag"  # altered
    # the follower's genuine tag on the leader's key: only the leader publishes there
    follower_tag = RunAuth(KEY, RUN, "follower").attach(key, PAYLOAD)
    assert _kind(simhost, key, PAYLOAD, follower_tag) == "wrong sender"
    # a stranger with another key, or the right key but another run's keys
    stranger = RunAuth(new_run_key(), RUN, "leader").attach(key, PAYLOAD)
    assert _kind(simhost, key, PAYLOAD, stranger) == "bad tag"
    other_run = RunAuth(KEY, "run2", "leader").attach(RunKeys("run2").cmd("leader"), PAYLOAD)
    assert _kind(simhost, key, PAYLOAD, other_run) == "bad tag"
    # a genuine message moved to another key of the same publisher
    assert _kind(simhost, KEYS.state("leader"), PAYLOAD, attachment) == "bad tag"


def test_who_publishes_each_key_is_what_the_access_control_grants() -> None:
    """RunKeys.publisher_of agrees with the router's grants (common/transport/security.py)
    for every data key of a run, and knows no key outside the run."""
    grants = role_grants(KEYS)
    for key in KEYS.data_keys():
        owners = [role for role, g in grants.items() if key in g.publishes]
        assert owners == [KEYS.publisher_of(key)], key
    assert KEYS.publisher_of(RunKeys("other").cmd("leader")) is None
    assert KEYS.publisher_of(f"tandem/{RUN}/follower/plan") is None
    assert KEYS.publisher_of(f"tandem/{RUN}/leader/ack") is None
    assert {KEYS.publisher_of(KEYS.sensors(r)) for r in ROBOTS} == {"simhost"}


def test_the_bus_tags_what_it_sends_and_counts_what_it_refuses() -> None:
    """Over the in-process bus as over Zenoh: a session with the run's key is heard; one
    without a key, or with another, is refused and counted per key and reason."""
    bus = LocalBus()
    world = bus.session(RunAuth(KEY, RUN, "simhost"))
    inbox = world.inbox(KEYS.cmd("leader"), JointCommand)
    message = JointCommand(sender="leader", seq=0, sent_ns=0, tick=1, positions=[0.0] * 22)
    bus.session(RunAuth(KEY, RUN, "leader")).publisher(KEYS.cmd("leader")).put(message)
    bus.session().publisher(KEYS.cmd("leader")).put(message)
    bus.session(RunAuth(new_run_key(), RUN, "leader")).publisher(KEYS.cmd("leader")).put(message)
    assert inbox.take_all() == [message]
    assert world.rejections.as_dict() == {KEYS.cmd("leader"): {"bad tag": 1, "no tag": 1}}


def test_run_key_files(tmp_path: Path) -> None:
    """keygen writes 64 hex digits readable by the owner only and never overwrites; the key
    is read from the file or $TANDEM_RUN_KEY; anything else is a clear error."""
    path = tmp_path / "run.key"
    key = write_run_key(path)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_run_key(str(path), {}) == key
    with pytest.raises(RunKeyError, match="never overwritten"):
        write_run_key(path)
    assert load_run_key(None, {RUN_KEY_ENV: key.hex()}) == key
    with pytest.raises(RunKeyError, match="no run key"):
        load_run_key(None, {})
    with pytest.raises(RunKeyError, match="no run key file"):
        load_run_key(str(tmp_path / "missing"), {})
    (tmp_path / "short").write_text("abc\n")
    with pytest.raises(RunKeyError, match="64 hex digits"):
        load_run_key(str(tmp_path / "short"), {})
