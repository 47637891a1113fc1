"""Every message bound to its sender and its run (docs/protocol.md, Authentication).

A run has one secret, the run key (32 random bytes, `tandem keygen`), that every process of
the run holds and nobody else does. Each role's signing key is derived from it,
K_role = HMAC-SHA256(run key, "tandem/role-key/" + role), and every payload travels with a
tag in its Zenoh attachment:

    attachment = version (1 byte, 2) ‖ sender's role code (1 byte) ‖ tag (16 bytes)
    tag        = BLAKE2b(key = K_sender, digest size 16)(key expression ‖ 0x00 ‖ payload)

(keyed BLAKE2b is a MAC by design, RFC 7693; Python's own hashlib, where an HMAC through
OpenSSL costs a receiver's zenoh thread 2–3× as long per message). Each role's keyed state is
made once and copied per message: the key's block is not hashed again (≈ 1 µs a tag against
≈ 2.8 µs, the same tag).

The key expression names the run (`tandem/<run>/…`), so a message of another run, or moved to
another key, does not verify. A receiver knows from the key who may publish on it
(RunKeys.publisher_of): a tag by anyone else is refused, as is a missing, malformed or wrong
tag — before the payload is decoded. What the tag does not stop (a genuine message sent again)
the receivers' tick rules do: a tick already used is never replaced, and a tick outside the
receiver's window is refused.

The derived keys separate the roles' messages; they do not protect a run from one of its own
processes (each holds the run key): the threat is anyone else on the network
(docs/decisions/0007-message-authentication.md).
"""

from __future__ import annotations

import hashlib
import hmac
import os
import re
import secrets
from pathlib import Path

from common.errors import TandemError
from common.protocol.codec import ProtocolError
from common.protocol.keys import ROLES, RunKeys

TAG_VERSION = 2  # 2: the keyed BLAKE2b tag
TAG_BYTES = 16
ATTACHMENT_BYTES = 2 + TAG_BYTES
RUN_KEY_BYTES = 32
RUN_KEY_ENV = "TANDEM_RUN_KEY"  # the run key as 64 hex digits, instead of a key file
ROLE_CODES = {role: i + 1 for i, role in enumerate(ROLES)}
ROLE_OF_CODE = {code: role for role, code in ROLE_CODES.items()}
_HEX_KEY = re.compile(r"^[0-9a-fA-F]{64}$")


class RunKeyError(TandemError):
    """No usable run key: says where one is looked for and how to make one."""


def new_run_key() -> bytes:
    return secrets.token_bytes(RUN_KEY_BYTES)


def write_run_key(path: Path, key: bytes | None = None) -> bytes:
    """A new run key into `path` (64 hex digits, readable by its owner only); never over an
    existing file."""
    key = key or new_run_key()
    try:
        descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError as exc:
        raise RunKeyError(f"{path} exists already: a run key is never overwritten") from exc
    with os.fdopen(descriptor, "w") as handle:
        handle.write(key.hex() + "\n")
    return key


def parse_run_key(text: str, where: str) -> bytes:
    value = text.strip()
    if not _HEX_KEY.match(value):
        raise RunKeyError(f"{where} is not a run key: expected 64 hex digits (tandem keygen)")
    return bytes.fromhex(value)


def load_run_key(path: str | None, environ: dict[str, str] | None = None) -> bytes:
    """The run key from `path` (--key FILE), else from $TANDEM_RUN_KEY."""
    env = os.environ if environ is None else environ
    if path is not None:
        file = Path(path)
        if not file.is_file():
            raise RunKeyError(f"no run key file {file} (make one with `tandem keygen {file}`)")
        try:
            text = file.read_text()
        except UnicodeDecodeError:
            raise RunKeyError(f"{file} is not a run key: it is not text (tandem keygen)") from None
        return parse_run_key(text, str(file))
    if RUN_KEY_ENV in env:
        return parse_run_key(env[RUN_KEY_ENV], f"${RUN_KEY_ENV}")
    raise RunKeyError(
        "no run key: every process of a run needs the same one, as --key FILE or "
        f"${RUN_KEY_ENV} (make one with `tandem keygen FILE`; `tandem demo` makes its own)"
    )


class RunAuth:
    """This process's tags on what it publishes, and the checks of what it receives."""

    def __init__(self, run_key: bytes, run: str, role: str) -> None:
        if len(run_key) != RUN_KEY_BYTES:
            raise RunKeyError(f"a run key is {RUN_KEY_BYTES} bytes, not {len(run_key)}")
        if role not in ROLE_CODES:
            raise RunKeyError(f"unknown role {role!r}: expected one of {', '.join(ROLES)}")
        self.keys = RunKeys(run)
        self.role = role
        self.run_key = run_key  # a TLS session's login is derived from it too
        self._signing = {
            r: hmac.new(run_key, f"tandem/role-key/{r}".encode(), hashlib.sha256).digest()
            for r in ROLES
        }
        self._keyed = {  # each role's MAC with its key absorbed, copied per message
            r: hashlib.blake2b(key=signing, digest_size=TAG_BYTES)
            for r, signing in self._signing.items()
        }
        self._prefixes: dict[str, bytes] = {}  # key → its UTF-8 and the 0 byte
        self._owners: dict[str, str | None] = {}  # key → the role that publishes on it

    def _tag(self, role: str, key: str, payload: bytes) -> bytes:
        """Three C calls (copy, update, digest), as it runs on a receiver's zenoh thread per
        message."""
        prefix = self._prefixes.get(key)
        if prefix is None:
            prefix = self._prefixes[key] = key.encode() + b"\x00"
        mac = self._keyed[role].copy()
        mac.update(prefix + payload)
        return mac.digest()

    def attach(self, key: str, payload: bytes) -> bytes:
        """The attachment that goes with `payload` on `key`, signed as this process's role."""
        return bytes((TAG_VERSION, ROLE_CODES[self.role])) + self._tag(self.role, key, payload)

    def verify(self, key: str, payload: bytes, attachment: bytes | None) -> bytes:
        """The payload, when its tag is the key's publisher's; else ProtocolError naming why
        (counted per key and reason by the receiver)."""
        if attachment is None:
            raise ProtocolError(key, "unauthenticated: no tag", kind="no tag")
        if len(attachment) != ATTACHMENT_BYTES or attachment[0] != TAG_VERSION:
            raise ProtocolError(key, "malformed tag", kind="malformed tag")
        sender = ROLE_OF_CODE.get(attachment[1])
        if key not in self._owners:  # the keys a process subscribes to: a few
            self._owners[key] = self.keys.publisher_of(key)
        owner = self._owners[key]
        if sender is None or sender != owner:
            raise ProtocolError(
                key, f"tagged by {sender or 'nobody'}, but only the {owner} publishes here",
                kind="wrong sender",
            )  # fmt: skip
        if not hmac.compare_digest(attachment[2:], self._tag(sender, key, payload)):
            raise ProtocolError(key, "bad tag (another run's key, or altered)", kind="bad tag")
        return payload
