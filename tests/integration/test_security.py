"""Mutual TLS and the router's access control (common/transport/security.py), against a real
`tandem router --tls` process: who may open a session, who may put a plan, who reads state."""

from __future__ import annotations

import asyncio
import shutil
import subprocess
from collections.abc import AsyncIterator
from pathlib import Path

import pytest

from common.clock import SimClock
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import Plan, RobotState
from common.protocol.plan import build_plan
from common.scenario import load_scenario
from common.transport.config import Mode, SessionConfig, TransportError
from common.transport.node import ZenohNode

from .harness import ROOT, PeerProcess, free_port

PAPER = ROOT / "scenarios" / "paper.toml"
MAKE_CERTS = ROOT / "deploy" / "tls" / "make-test-certs.sh"
QUIET_S = 1.0  # long enough for a delivered message to arrive on loopback (they take < 5 ms)
pytestmark = pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl not installed")


def make_certs(directory: Path, *router_names: str) -> Path:
    subprocess.run(["bash", str(MAKE_CERTS), str(directory), *router_names], check=True)
    return directory


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_certs(tmp_path_factory.mktemp("certs"))


@pytest.fixture
async def router(certs: Path) -> AsyncIterator[str]:
    endpoint = f"tls/127.0.0.1:{free_port()}"
    async with PeerProcess("deploy.cli", "router", "--tls", str(certs), "--listen", endpoint) as r:
        await r.wait_for("ready", 30)
        yield endpoint


def client(endpoint: str, certs: Path, role: str) -> ZenohNode:
    """A session holding `role`'s certificate (`certs/<role>.pem`)."""
    config = SessionConfig(Mode.CLIENT, connect=(endpoint,), tls_dir=str(certs), role=role)
    return ZenohNode(config, SimClock())


def a_plan(sender: str) -> Plan:
    scenario = load_scenario(PAPER)
    actions = scenario.task_actions(0)
    return build_plan(Stamper(sender, lambda: 0), "forged", actions)


async def delivered(subscription: object) -> list[object]:
    await asyncio.sleep(QUIET_S)
    return subscription.take_all()  # type: ignore[attr-defined, no-any-return]


@pytest.mark.parametrize("role", ["intruder", "nobody"], ids=["other-CA", "no-certificate"])
async def test_without_a_valid_certificate_no_session_opens(
    router: str, certs: Path, tmp_path: Path, role: str
) -> None:
    """A certificate of another CA, or none at all (only the CA, to check the router's):
    the TLS handshake fails, so nothing is published or read."""
    if role == "nobody":  # a directory with the CA and an empty client certificate
        shutil.copy(certs / "ca.pem", tmp_path / "ca.pem")
        (tmp_path / "nobody.pem").write_text("")
        (tmp_path / "nobody-key.pem").write_text("")
        certs = tmp_path
    with pytest.raises(TransportError, match="cannot open a zenoh session"):
        async with client(router, certs, role):
            pass


async def test_a_plain_tcp_client_cannot_reach_the_tls_router(router: str) -> None:
    config = SessionConfig(Mode.CLIENT, connect=(router.replace("tls/", "tcp/"),))
    with pytest.raises(TransportError):
        async with ZenohNode(config, SimClock()):
            pass


async def test_only_the_leaders_certificate_may_put_a_plan(router: str, certs: Path) -> None:
    """The follower's certificate (or a CA-signed one that is no role) puts a plan on the
    leader's key: the router drops it; the leader's own plan arrives."""
    keys = RunKeys("secure")
    async with (
        client(router, certs, "follower") as follower,
        client(router, certs, "follower") as impostor,
        client(router, certs, "stranger") as stranger,
        client(router, certs, "leader") as leader,
    ):
        plans = follower.subscribe(keys.plan("leader"), Plan)
        await asyncio.sleep(0.3)  # the subscription reaches the router
        impostor.publisher(keys.plan("leader")).put(a_plan("follower"))
        stranger.publisher(keys.plan("leader")).put(a_plan("stranger"))
        assert await delivered(plans) == []
        leader.publisher(keys.plan("leader")).put(a_plan("leader"))
        arrived = await delivered(plans)
        assert [plan.sender for plan in arrived] == ["leader"]  # type: ignore[attr-defined]


async def test_a_stranger_reads_no_state(router: str, certs: Path) -> None:
    """A CA-signed certificate whose name is no role opens a session but receives nothing the
    robots publish; the follower, holding its own certificate, does."""
    keys = RunKeys("secure")
    state = RobotState(
        sender="leader",
        seq=0,
        sent_ns=0,
        tick=0,
        com_x=(0.0, 0.0, 0.0),
        com_y=(0.0, 0.0, 0.0),
        zmp_measured=(0.0, 0.0),
        zmp_reference=(0.0, 0.0),
        support="double",
    )
    async with (
        client(router, certs, "stranger") as stranger,
        client(router, certs, "follower") as follower,
        client(router, certs, "leader") as leader,
    ):
        stolen = stranger.subscribe(keys.state("leader"), RobotState)
        received = follower.subscribe(keys.state("leader"), RobotState)
        await asyncio.sleep(0.3)
        leader.publisher(keys.state("leader")).put(state)
        assert len(await delivered(received)) == 1
        assert await delivered(stolen) == []
