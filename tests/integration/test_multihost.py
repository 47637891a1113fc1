"""The scenario across four "hosts": router, world, leader and follower each in its own network
namespace with its own IP, talking only through the router (needs root; skipped otherwise)."""

from __future__ import annotations

import asyncio
import json
import shutil
import subprocess
import sys
import uuid
from collections.abc import AsyncIterator, Iterator
from contextlib import asynccontextmanager
from pathlib import Path

import pytest

from common.protocol.auth import write_run_key
from deploy.supervisor import Child

from .harness import ROOT
from .netns import Hosts, why_not

PAPER = ROOT / "scenarios" / "paper.toml"
MAKE_CERTS = ROOT / "deploy" / "tls" / "make-test-certs.sh"
ROUTER_PORT = 7447
REASON = why_not()
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(REASON is not None, reason=f"no network namespaces: {REASON}"),
]


def tandem(*args: str) -> list[str]:
    return [sys.executable, "-m", "deploy.cli", *args]


@asynccontextmanager
async def started(hosts: Hosts, name: str, argv: list[str], logs: Path) -> AsyncIterator[Child]:
    child = Child(name, hosts.argv(name, argv), cwd=ROOT, log_path=logs / f"{name}.log")
    await child.start()
    try:
        yield child
    finally:
        await child.stop()


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    with Hosts(("router", "simhost", "leader", "follower")) as made:
        yield made


@pytest.mark.parametrize("secure", [False, True], ids=["tcp", "tls-acl"])
async def test_each_process_on_its_own_host_through_the_router(
    hosts: Hosts, tmp_path: Path, secure: bool
) -> None:
    """World, leader and follower as clients of a router on another host: the whole task runs,
    every process exits 0, and the pair stays within 4 mm; also with mutual TLS and the
    router's access control on (each process holding its role's certificate and logging in
    with the run key)."""
    if secure and shutil.which("openssl") is None:
        pytest.skip("openssl not installed: no test certificates")
    scheme = "tls" if secure else "tcp"
    router = f"{scheme}/{hosts.ip('router')}:{ROUTER_PORT}"
    run = f"m{uuid.uuid4().hex[:8]}"
    metrics = tmp_path / "world.json"
    tls: tuple[str, ...] = ()
    if secure:
        certs = tmp_path / "certs"
        subprocess.run(["bash", str(MAKE_CERTS), str(certs), hosts.ip("router")], check=True)
        tls = ("--tls", str(certs))
    key = ("--key", str(tmp_path / "run.key"))
    write_run_key(tmp_path / "run.key")
    client = ("--run", run, "--rerun", "off", "--mode", "client", "--connect", router, *tls, *key)
    robot = (*client, "--stabiliser", "off")  # the LIPM world's body is ideal
    router_argv = tandem("router", "--listen", router, *tls, *(key if secure else ()))
    async with started(hosts, "router", router_argv, tmp_path) as r:
        await r.wait_for("ready", 30)
        world_argv = tandem(
            "simhost", str(PAPER), "--world", "lipm", *client, "--metrics-out", str(metrics)
        )
        async with started(hosts, "simhost", world_argv, tmp_path) as world:
            await world.wait_for("ready", 30)
            async with (
                started(
                    hosts, "follower", tandem("follower", str(PAPER), *robot), tmp_path
                ) as follower,
                started(hosts, "leader", tandem("leader", str(PAPER), *robot), tmp_path) as leader,
            ):
                async with asyncio.timeout(120):
                    codes = [await c.wait() for c in (leader, follower, world)]
    assert codes == [0, 0, 0], (leader.log_tail(), follower.log_tail(), world.log_tail())
    pair = json.loads(metrics.read_text())["pair"]["displacement_error_max_m"]
    warnings = [
        line
        for name in ("simhost", "leader", "follower")
        for line in (tmp_path / f"{name}.log").read_text().splitlines()
        if " WARNING " in line or " ERROR " in line
    ]
    assert pair["x"] <= 0.004 and pair["y"] <= 0.004, warnings
