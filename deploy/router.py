"""`tandem router`: a Zenoh router that the processes of separate hosts meet at.

zenoh-python's session in `router` mode is a real Zenoh router (routing, and with a config
file TLS and access control: deploy/zenoh/). It serves any number of runs; it holds no state of
its own and exits cleanly on SIGINT or SIGTERM.
"""

from __future__ import annotations

import asyncio
import json
import logging

import zenoh

from common.transport.config import SessionConfig, TransportError

log = logging.getLogger("tandem.router")


async def serve(session: SessionConfig) -> int:
    """Open the router session and hold it until cancelled (by a signal)."""
    try:
        router = zenoh.open(session.to_zenoh())
    except zenoh.ZError as exc:
        raise TransportError(
            f"cannot start the router on {', '.join(session.listen) or 'its config'}: {exc}"
        ) from exc
    with router:
        zid = str(router.zid())
        log.info("router %s listening on %s", zid, ", ".join(session.listen) or "its config")
        print(json.dumps({"event": "ready", "role": "router", "zid": zid}), flush=True)
        await asyncio.Event().wait()  # until a signal cancels us
    return 0
