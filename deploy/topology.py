"""A run's topology, declared once: which processes, with which arguments and endpoints, in
which order they start (each waiting for the one before to be ready) and stop. `tandem demo`,
the sweep, the integration tests and the compose file (`tandem topology --compose`) all take
their processes from here.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

ROBOTS = ("follower", "leader")  # the follower first: it must hear the leader's plan
STOP_ORDER = ("leader", "follower", "simhost", "router")


@dataclass(frozen=True)
class RunSpec:
    """What a local run is made of (the demo's options, as processes see them)."""

    scenario: str
    run: str
    endpoint: str  # e.g. tcp/127.0.0.1:7447: the world's (or the router's) listening endpoint
    world: str = "mujoco"  # mujoco | lipm
    kind: str = "improved"
    follower: str = "predictive"
    link_args: tuple[str, ...] = ()  # --delay/--jitter/--loss/--burst/--seed for the follower
    real_time: bool = False
    pipelined: bool = False
    rerun: str = "save"
    rerun_dir: str | None = None
    router: bool = False  # a router of its own, the others its clients
    stabiliser: str | None = None  # on | off; None: on in MuJoCo, off in the LIPM world
    metrics_out: str | None = None
    tls_dir: str | None = None
    key_file: str | None = None  # the run key (--key); None: $TANDEM_RUN_KEY
    extra: dict[str, tuple[str, ...]] = field(default_factory=dict)  # more arguments by process


@dataclass(frozen=True)
class Process:
    """One process of a run: its name (its role), its `tandem` arguments, and whether the next
    process waits for its `ready` event."""

    name: str
    args: tuple[str, ...]
    ready: bool

    def argv(self, python: str = sys.executable) -> list[str]:
        """The command line that starts it."""
        return [python, "-m", "deploy.cli", *self.args]


def processes(spec: RunSpec) -> list[Process]:
    """The run's processes in their start order: a router (when asked), the world, the
    follower, the leader."""
    common: tuple[str, ...] = ("--run", spec.run, "--rerun", spec.rerun)
    if spec.rerun_dir is not None:
        common += ("--rerun-dir", spec.rerun_dir)
    if spec.key_file is not None:
        common += ("--key", spec.key_file)
    tls = ("--tls", spec.tls_dir) if spec.tls_dir else ()
    out: list[Process] = []
    if spec.router:
        out.append(Process("router", ("router", "--listen", spec.endpoint, *tls), True))
        world_net: tuple[str, ...] = ("--mode", "client", "--connect", spec.endpoint)
    else:
        world_net = ("--listen", spec.endpoint)
    world = ["simhost", spec.scenario, "--world", spec.world, *common, *world_net, *tls]
    if spec.metrics_out is not None:
        world += ["--metrics-out", spec.metrics_out]
    if spec.real_time:
        world.append("--real-time")
    if spec.pipelined:
        world.append("--pipelined")
    out.append(Process("simhost", (*world, *spec.extra.get("simhost", ())), True))
    stabiliser = spec.stabiliser or ("on" if spec.world == "mujoco" else "off")
    robot = (spec.scenario, *common, "--connect", spec.endpoint, *tls, "--kind", spec.kind)
    robot += ("--stabiliser", stabiliser)
    follower = ("follower", *robot, "--follower", spec.follower, *spec.link_args)
    out.append(Process("follower", (*follower, *spec.extra.get("follower", ())), False))
    out.append(Process("leader", ("leader", *robot, *spec.extra.get("leader", ())), False))
    return out


COMPOSE_TLS_HEADER = [
    "# Mutual TLS and the router's access control on top of compose.yaml (`tandem topology",
    "# --compose --tls` writes it from deploy/topology.py; a test checks it):",
    "#   deploy/tls/make-test-certs.sh certs router  # once: a test CA, a certificate per role",
    "#   docker compose -f deploy/compose.yaml -f deploy/compose.tls.yaml up --build"
    " --abort-on-container-exit",
    "# Each container sees only the certificate directory; the role picks its own certificate.",
    "x-certs: &certs",
    '  volumes: ["../runs:/runs", "../certs:/etc/tandem/certs:ro"]',
    "",
    "services:",
]


def _compose_spec(tls: bool) -> RunSpec:
    return RunSpec(
        scenario="${SCENARIO:-scenarios/paper.toml}",
        run="${RUN:-compose}",
        world="${WORLD:-mujoco}",
        rerun="${RERUN:-save}",
        rerun_dir="/runs/${RUN:-compose}",
        router=True,
        stabiliser="${STABILISER:-on}",
        metrics_out="/runs/${RUN:-compose}/world.json",
        endpoint="tls/router:7447" if tls else "tcp/router:7447",
        tls_dir="/etc/tandem/certs" if tls else None,
    )


def _command(process: Process, tls: bool) -> str:
    args = list(process.args)
    if process.name == "router":
        certs = ["--tls", "/etc/tandem/certs"] if tls else []
        args = ["router", *certs, "--listen", "tls/0.0.0.0:7447" if tls else "tcp/0.0.0.0:7447"]
    return "    command: [" + ", ".join(f'"{a}"' for a in args) + "]"


def compose_tls_yaml() -> str:
    """deploy/compose.tls.yaml: the same processes with each role's certificate and the
    router's access control."""
    lines = list(COMPOSE_TLS_HEADER)
    for process in processes(_compose_spec(tls=True)):
        lines += [f"  {process.name}:", "    <<: *certs", _command(process, tls=True)]
    return "\n".join(lines) + "\n"


def compose_yaml() -> str:
    """deploy/compose.yaml: the same processes as four containers on one network, the router
    theirs (the run's settings from the environment)."""
    lines = [
        "# Router, world, follower and leader as four containers on one network (docs/deploy.md):",
        "# `tandem topology --compose` writes it from deploy/topology.py (a test checks it).",
        "#   export TANDEM_RUN_KEY=$(openssl rand -hex 32)  # the run key every process shares",
        "#   docker compose -f deploy/compose.yaml up --build --abort-on-container-exit",
        "# Recordings and metrics land in ./runs/$RUN/. Options: RUN, SCENARIO, WORLD (mujoco or",
        "# lipm: then STABILISER=off), RERUN; `--profile viewer` adds a web viewer on",
        "# http://localhost:9090 (set RERUN=connect=rerun+http://viewer:9876/proxy).",
        "# TLS and access control: add -f deploy/compose.tls.yaml.",
        "x-tandem: &tandem",
        "  image: tandem",
        "  build: { context: .., dockerfile: deploy/Dockerfile }",
        '  volumes: ["../runs:/runs"]',
        '  environment: { TANDEM_RUN_KEY: "${TANDEM_RUN_KEY:?the run key, 64 hex digits}" }',
        "  stop_signal: SIGINT",
        "  stop_grace_period: 10s",
        "",
        "services:",
    ]
    previous: str | None = None
    for process in processes(_compose_spec(tls=False)):
        lines += ["  " + process.name + ":", "    <<: *tandem"]
        if previous is not None:
            lines.append(f"    depends_on: [{previous}]")
        lines.append(_command(process, tls=False))
        if process.name == "router":
            lines.append('    ports: ["7447:7447"]')
        lines.append("")
        previous = process.name
    lines += [
        "  viewer:",
        "    <<: *tandem",
        "    profiles: [viewer]",
        '    entrypoint: ["rerun"]',
        '    command: ["--serve-web", "--bind", "0.0.0.0", "--port", "9876", '
        '"--web-viewer-port", "9090"]',
        '    ports: ["9090:9090", "9876:9876"]',
    ]
    return "\n".join(lines) + "\n"


def recording_parts(directory: Path) -> list[Path]:
    """The recordings a run's processes save, in the order they are merged."""
    return [directory / f"{name}.rrd" for name in ("simhost", *ROBOTS)]
