"""Mutual TLS, the roles' logins and the router's access control (common/transport/security.py),
against a real `tandem router --tls` process — docs/deploy.md's matrix: who may open a
session, who may put a plan, who reads state."""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
from collections.abc import AsyncIterator
from pathlib import Path

import pytest
import zenoh

from common.clock import SimClock
from common.protocol.auth import RunAuth, write_run_key
from common.protocol.codec import Stamper
from common.protocol.keys import RunKeys
from common.protocol.messages import Plan
from common.protocol.plan import build_plan
from common.scenario import load_scenario
from common.transport.config import Mode, SessionConfig, TransportError
from common.transport.node import ZenohNode
from common.transport.security import TlsFiles, tls_config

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


@pytest.fixture(scope="module")
def run_key(certs: Path) -> bytes:
    return write_run_key(certs / "run.key")


@pytest.fixture
async def router(certs: Path, run_key: bytes) -> AsyncIterator[str]:
    endpoint = f"tls/127.0.0.1:{free_port()}"
    key = str(certs / "run.key")
    args = ("router", "--tls", str(certs), "--listen", endpoint, "--key", key)
    async with PeerProcess("deploy.cli", *args) as r:
        await r.wait_for("ready", 30)
        yield endpoint


def client(endpoint: str, certs: Path, role: str, run_key: bytes | None) -> ZenohNode:
    """A session holding `role`'s certificate (`certs/<role>.pem`) and, with the run key, that
    role's login and message tags."""
    auth = None if run_key is None else RunAuth(run_key, "secure", role)
    config = SessionConfig(
        Mode.CLIENT, connect=(endpoint,), tls_dir=str(certs), role=role, auth=auth
    )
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
    router: str, certs: Path, tmp_path: Path, role: str, run_key: bytes
) -> None:
    """A certificate of another CA, or none at all (only the CA, to check the router's):
    the TLS handshake fails, so nothing is published or read."""
    if role == "nobody":  # a directory with the CA and an empty client certificate
        shutil.copy(certs / "ca.pem", tmp_path / "ca.pem")
        (tmp_path / "nobody.pem").write_text("")
        (tmp_path / "nobody-key.pem").write_text("")
        certs = tmp_path
    with pytest.raises(TransportError, match=r"cannot open a zenoh session|cannot read"):
        async with client(router, certs, role, None):
            pass


async def test_a_plain_tcp_client_cannot_reach_the_tls_router(router: str) -> None:
    config = SessionConfig(Mode.CLIENT, connect=(router.replace("tls/", "tcp/"),))
    with pytest.raises(TransportError):
        async with ZenohNode(config, SimClock()):
            pass


@pytest.mark.parametrize("role", ["leader", "stranger", "twocn"])
async def test_a_certificate_alone_opens_no_session(router: str, certs: Path, role: str) -> None:
    """Without the role's login (derived from the run key) the router refuses the session,
    whatever the certificate: a role's own, a CA-signed one naming no role, or one naming the
    leader first and another name after it (Zenoh's access control would read it as the
    leader's)."""
    directory = certs
    if role == "twocn":  # the two-name certificate where the leader's would be
        directory = certs / "twocn-as-leader"
        directory.mkdir(exist_ok=True)
        shutil.copy(certs / "ca.pem", directory / "ca.pem")
        shutil.copy(certs / "twocn.pem", directory / "leader.pem")
        shutil.copy(certs / "twocn-key.pem", directory / "leader-key.pem")
    name = "leader" if role == "twocn" else role
    # a third party's session: the config our code makes, opened without our checks
    document = tls_config(name, "client", (), (router,), TlsFiles(directory), check_files=False)
    with pytest.raises(zenoh.ZError):
        zenoh.open(zenoh.Config.from_json5(json.dumps(document))).close()


async def test_the_two_name_certificate_is_refused_even_with_the_run_key(
    router: str, certs: Path, run_key: bytes, tmp_path: Path
) -> None:
    """Our own processes check their certificate: one carrying two common names is refused
    before any session opens, even with the run key."""
    shutil.copy(certs / "ca.pem", tmp_path / "ca.pem")
    shutil.copy(certs / "twocn.pem", tmp_path / "leader.pem")
    shutil.copy(certs / "twocn-key.pem", tmp_path / "leader-key.pem")
    with pytest.raises(TransportError, match="exactly one common name"):
        async with client(router, tmp_path, "leader", run_key):
            pass


async def test_only_the_leaders_certificate_may_put_a_plan(
    router: str, certs: Path, run_key: bytes
) -> None:
    """The follower's session puts a plan on the leader's key: the router drops it; the
    leader's own plan arrives."""
    keys = RunKeys("secure")
    async with (
        client(router, certs, "follower", run_key) as follower,
        client(router, certs, "follower", run_key) as impostor,
        client(router, certs, "leader", run_key) as leader,
    ):
        plans = follower.subscribe(keys.plan("leader"), Plan)
        await asyncio.sleep(0.3)  # the subscription reaches the router
        impostor.publisher(keys.plan("leader")).put(a_plan("follower"))
        assert await delivered(plans) == []
        leader.publisher(keys.plan("leader")).put(a_plan("leader"))
        arrived = await delivered(plans)
        assert [plan.sender for plan in arrived] == ["leader"]  # type: ignore[attr-defined]


async def test_a_role_reads_only_what_it_is_granted(
    router: str, certs: Path, run_key: bytes
) -> None:
    """The simhost's session may not subscribe to the leader's plan: it receives nothing of
    it; the follower, whose the plan is to read, does."""
    keys = RunKeys("secure")
    async with (
        client(router, certs, "simhost", run_key) as world,
        client(router, certs, "follower", run_key) as follower,
        client(router, certs, "leader", run_key) as leader,
    ):
        stolen = world.subscribe(keys.plan("leader"), Plan)
        received = follower.subscribe(keys.plan("leader"), Plan)
        await asyncio.sleep(0.3)
        leader.publisher(keys.plan("leader")).put(a_plan("leader"))
        assert len(await delivered(received)) == 1
        assert await delivered(stolen) == []
