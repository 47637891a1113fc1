"""Mutual TLS and access control for a deployment through one router (docs/deploy.md).

Every process holds a certificate whose common name is its role (`leader`, `follower`,
`simhost`, `router`), all signed by the deployment's CA. The router is where Zenoh enforces
access control, so with TLS every other process is a *client* of it (two peers linked directly
would bypass it). Its rules are derived here from the key table (common/protocol/keys.py):
each role may put only the keys it owns and subscribe only to the keys it reads; anything else
is dropped, silently, by the router (Zenoh reports no error to the sender).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import ssl
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.protocol.keys import ANY_RUN, ROBOTS, RunKeys
from common.transport.config import TransportError

SECURE_ROLES = ("leader", "follower", "simhost")  # who may speak once authenticated


@dataclass(frozen=True)
class Grants:
    """What one role may do: put these keys, subscribe to those, hold its liveliness token."""

    publishes: tuple[str, ...]
    subscribes: tuple[str, ...]
    token: str


def role_grants(keys: RunKeys | None = None) -> dict[str, Grants]:
    """Each role's grants; by default for every run (`tandem/*/…`)."""
    k = keys or RunKeys(ANY_RUN)
    return {
        "leader": Grants(
            publishes=(k.plan("leader"), k.state("leader"), k.cmd("leader")),
            subscribes=(
                k.ack("follower"),
                k.ready("follower"),
                k.state("follower"),
                k.sensors("leader"),
                k.camera("leader"),
            ),
            token=k.alive("leader"),
        ),
        "follower": Grants(
            publishes=(
                k.ack("follower"),
                k.ready("follower"),
                k.state("follower"),
                k.cmd("follower"),
            ),
            subscribes=(
                k.plan("leader"),
                k.state("leader"),
                k.sensors("follower"),
                k.camera("follower"),
            ),
            token=k.alive("follower"),
        ),
        "simhost": Grants(
            publishes=(*(k.sensors(r) for r in ROBOTS), *(k.camera(r) for r in ROBOTS)),
            subscribes=(*(k.cmd(r) for r in ROBOTS), *(k.state(r) for r in ROBOTS)),
            token=k.alive("simhost"),
        ),
    }


def _rule(rule_id: str, flows: list[str], messages: list[str], keys: tuple[str, ...]) -> Any:
    return {
        "id": rule_id,
        "permission": "allow",
        "flows": flows,
        "messages": messages,
        "key_exprs": list(keys),
    }


def access_control(keys: RunKeys | None = None, logins: bool = False) -> dict[str, Any]:
    """The router's `access_control` section: default deny, one policy per role by its
    certificate's common name (and, with `logins`, its user name too)."""
    k = keys or RunKeys(ANY_RUN)
    alive = (f"{k.root}/alive/**",)
    rules = [
        # watching who is alive, and seeing the tokens of the others
        _rule(
            "alive-watch",
            ["ingress"],
            ["declare_liveliness_subscriber", "liveliness_query"],
            alive,
        ),
        _rule("alive-see", ["egress"], ["liveliness_token"], alive),
    ]
    policies = []
    for role, grants in role_grants(k).items():
        rules += [
            _rule(f"{role}-put", ["ingress"], ["put", "delete"], grants.publishes),
            # the router tells a publisher of matching subscribers (else it sends nothing)
            _rule(f"{role}-put-match", ["egress"], ["declare_subscriber"], grants.publishes),
            _rule(f"{role}-subscribe", ["ingress"], ["declare_subscriber"], grants.subscribes),
            _rule(f"{role}-receive", ["egress"], ["put", "delete"], grants.subscribes),
            _rule(f"{role}-token", ["ingress"], ["liveliness_token"], (grants.token,)),
        ]
        own = ["put", "put-match", "subscribe", "receive", "token"]
        policies.append(
            {
                "id": f"{role}-policy",
                "subjects": [role],
                "rules": [f"{role}-{r}" for r in own] + ["alive-watch", "alive-see"],
            }
        )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [
            {"id": role, "cert_common_names": [role], **({"usernames": [role]} if logins else {})}
            for role in SECURE_ROLES
        ],
        "policies": policies,
    }


@dataclass(frozen=True)
class TlsFiles:
    """A certificate directory: `ca.pem`, and `<role>.pem` with `<role>-key.pem` (PKCS#8 or
    SEC1 PEM), as deploy/tls/make-test-certs.sh writes them."""

    directory: Path

    def ca(self) -> Path:
        return self.directory / "ca.pem"

    def certificate(self, role: str) -> Path:
        return self.directory / f"{role}.pem"

    def private_key(self, role: str) -> Path:
        return self.directory / f"{role}-key.pem"

    def check(self, role: str) -> None:
        missing = [
            str(p)
            for p in (self.ca(), self.certificate(role), self.private_key(role))
            if not p.is_file()
        ]
        if missing:
            raise TransportError(
                f"TLS for the {role}: missing {', '.join(missing)} "
                "(deploy/tls/make-test-certs.sh makes a test set)"
            )


def certificate_names(path: Path) -> list[str]:
    """The common names in a PEM certificate's subject, in order."""
    try:
        decoded = ssl._ssl._test_decode_cert(str(path))  # type: ignore[attr-defined]
    except (OSError, ssl.SSLError) as exc:
        raise TransportError(f"cannot read the certificate {path}: {exc}") from exc
    return [
        value for rdn in decoded.get("subject", ()) for name, value in rdn if name == "commonName"
    ]


def check_role_certificate(path: Path, role: str) -> None:
    """A role's certificate names exactly that role, once: Zenoh's access control reads a
    certificate's first common name only, so one that carries two (`leader`, then another)
    would pass as the first."""
    names = certificate_names(path)
    if names != [role]:
        raise TransportError(
            f"the {role}'s certificate {path} must carry exactly one common name, {role!r}; "
            f"it carries {names}"
        )


def role_password(run_key: bytes, role: str) -> str:
    """The role's Zenoh user/password credential, derived from the run key: with TLS the
    router admits a session only with its certificate's role and that role's password, so a
    certificate alone (a CA-signed one naming a role, or two) opens nothing."""
    return hmac.new(run_key, f"tandem/usrpwd/{role}".encode(), hashlib.sha256).hexdigest()


def write_credentials(run_key: bytes, path: Path) -> Path:
    """The router's user:password dictionary for the run's roles (readable by its owner)."""
    lines = "".join(f"{role}:{role_password(run_key, role)}\n" for role in SECURE_ROLES)
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w") as handle:
        handle.write(lines)
    return path


def tls_config(
    role: str,
    mode: str,
    listen: tuple[str, ...],
    connect: tuple[str, ...],
    files: TlsFiles,
    check_files: bool = True,
    run_key: bytes | None = None,
    credentials: Path | None = None,
) -> dict[str, Any]:
    """A whole Zenoh config for one role: mutual TLS; at the router, access control too.
    With the run key, each role also logs in as itself (user/password derived from the key;
    the router's dictionary is `credentials`) and the router's subjects require both.

    `check_files=False` writes a config for another machine (the files need not exist here).
    """
    if check_files:
        files.check(role)
        check_role_certificate(files.certificate(role), role)
    endpoints = (*listen, *connect)
    plain = [e for e in endpoints if not e.startswith("tls/")]
    if plain:
        raise TransportError(f"with TLS every endpoint must be tls/HOST:PORT, not {plain}")
    if mode == "peer":
        raise TransportError(
            f"with TLS the {role} must be a client of the router (--mode client): "
            "peers linked directly would bypass the router's access control"
        )
    tls: dict[str, Any] = {
        "root_ca_certificate": str(files.ca()),
        "enable_mtls": True,  # both ends present certificates; the router reads the CN
    }
    side = "listen" if mode == "router" else "connect"
    tls[f"{side}_certificate"] = str(files.certificate(role))
    tls[f"{side}_private_key"] = str(files.private_key(role))
    if mode == "router":
        tls["close_link_on_expiration"] = True
    else:
        tls["verify_name_on_connect"] = True  # the router's certificate names its host
    config: dict[str, Any] = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {"link": {"protocols": ["tls"], "tls": tls}},
    }
    if listen:
        config["listen"] = {"endpoints": list(listen)}
    if connect:
        config["connect"] = {"endpoints": list(connect)}
    if mode == "router":
        config["access_control"] = access_control(logins=run_key is not None)
    if run_key is not None:
        login: dict[str, Any] = {"user": role, "password": role_password(run_key, role)}
        if mode == "router":
            if credentials is None:
                raise TransportError("a router that checks logins needs its credentials file")
            login["dictionary_file"] = str(credentials)
        config["transport"]["auth"] = {"usrpwd": login}
    return config
