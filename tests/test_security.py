"""The access-control rules and TLS configs derived from the key table."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import zenoh

from common.protocol.keys import RunKeys
from common.transport.config import TransportError
from common.transport.security import TlsFiles, access_control, role_grants, tls_config

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "deploy" / "zenoh"
CERTS = TlsFiles(Path("/etc/tandem/certs"))


def test_each_key_has_one_publisher_and_the_plan_is_the_leaders() -> None:
    grants = role_grants(RunKeys("r1"))
    owners: dict[str, list[str]] = {}
    for role, g in grants.items():
        for key in g.publishes:
            owners.setdefault(key, []).append(role)
    assert all(len(roles) == 1 for roles in owners.values()), owners
    assert owners["tandem/r1/leader/plan"] == ["leader"]
    assert owners["tandem/r1/follower/ack"] == ["follower"]
    assert owners["tandem/r1/leader/sensors"] == ["simhost"]
    # whatever a role reads, another role publishes
    for role, g in grants.items():
        assert all(owners.get(key) not in (None, [role]) for key in g.subscribes), role


def test_the_router_config_is_default_deny_by_common_name_and_zenoh_accepts_it() -> None:
    config = tls_config("router", "router", ("tls/0.0.0.0:7447",), (), CERTS, check_files=False)
    acl = config["access_control"]
    assert acl["default_permission"] == "deny"
    assert {s["id"]: s["cert_common_names"] for s in acl["subjects"]} == {
        r: [r] for r in ("leader", "follower", "simhost")
    }
    assert config["transport"]["link"]["tls"]["enable_mtls"] is True
    zenoh.Config.from_json5(json.dumps(config))
    assert access_control()["rules"][0]["key_exprs"] == ["tandem/*/alive/**"]


@pytest.mark.parametrize("role", ["router", "leader", "follower", "simhost"])
def test_the_example_configs_in_deploy_are_what_the_code_makes(role: str) -> None:
    """deploy/zenoh/<role>-tls.json5 are `tandem zenoh-config` output: regenerate them with
    the command in docs/deploy.md when the keys or rules change."""
    mode, endpoints = ("router", "listen") if role == "router" else ("client", "connect")
    ends = ("tls/0.0.0.0:7447",) if role == "router" else ("tls/router:7447",)
    made = tls_config(
        role,
        mode,
        ends if endpoints == "listen" else (),
        ends if endpoints == "connect" else (),
        CERTS,
        check_files=False,
    )
    assert json.loads((EXAMPLES / f"{role}-tls.json5").read_text()) == made


@pytest.mark.parametrize(
    ("mode", "endpoint", "message"),
    [
        ("client", "tcp/10.0.0.1:7447", "every endpoint must be tls/"),
        ("peer", "tls/10.0.0.1:7447", "must be a client of the router"),
    ],
)
def test_tls_refuses_what_would_bypass_it(mode: str, endpoint: str, message: str) -> None:
    with pytest.raises(TransportError, match=message):
        tls_config("leader", mode, (), (endpoint,), CERTS, check_files=False)


def test_missing_certificate_files_are_named(tmp_path: Path) -> None:
    (tmp_path / "ca.pem").write_text("")
    with pytest.raises(TransportError, match=r"leader\.pem.*leader-key\.pem"):
        tls_config("leader", "client", (), ("tls/h:1",), TlsFiles(tmp_path))
