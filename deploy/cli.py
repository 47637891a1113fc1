"""The `tandem` command."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from common.errors import TandemError

if TYPE_CHECKING:
    from common.scenario import Scenario
    from common.transport.config import SessionConfig


def _add_offline(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "offline",
        help="run a scenario's leader and follower controllers against cart-table plants",
        description="Baseline and improved controllers side by side on one scenario, no network.",
    )
    p.add_argument("scenario", help="scenario TOML file (see docs/scenarios.md)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON on stdout")
    p.add_argument("--plots", metavar="DIR", help="write the paper's Figs. 11-31 as PNGs here")
    p.add_argument("--loop", choices=["open", "closed"], help="override the scenario's loop mode")


def _add_gains(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "gains",
        help="print preview gains Gi, Gx, Gp of Eq. 13",
        description="Preview gains from the DARE of the augmented system (Katayama 1985).",
    )
    p.add_argument("--ts", type=_seconds, default=0.01, help="sampling period Ts [s]")
    p.add_argument("--zc", type=_metres, default=0.26, help="CoM height zc [m]")
    p.add_argument("--preview", type=_seconds, default=1.6, help="preview horizon [s]")
    p.add_argument("--qe", type=float, default=1.0, help="weight on the ZMP error")
    p.add_argument("--qx", type=float, default=0.0, help="weight on the state increment (× I₃)")
    p.add_argument("--r", type=float, default=1e-6, help="weight on the input increment")
    p.add_argument(
        "--g", type=_number("m/s²", 0.0, above=True), help="gravity [m/s²] (default 9.80665)"
    )
    p.add_argument(
        "--kind", choices=["improved", "baseline"], default="improved", help="which controller"
    )
    p.add_argument("--json", action="store_true", help="print JSON")


def _add_process_options(p: argparse.ArgumentParser, default_mode: str = "peer") -> None:
    p.add_argument("scenario", help="scenario TOML file (see docs/scenarios.md)")
    p.add_argument("--run", default="tandem", help="run id: the key space of this run")
    p.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable)",
    )
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="Zenoh endpoint to connect to, e.g. tcp/10.0.0.2:7447 (repeatable)",
    )
    p.add_argument(
        "--mode",
        choices=["peer", "client", "router"],
        default=None,
        help=f"Zenoh session mode (default {default_mode}; client with --tls)",
    )
    p.set_defaults(default_mode=default_mode)
    p.add_argument("--zenoh-config", metavar="FILE", help="a Zenoh JSON5 config as the base")
    _add_tls(p)
    p.add_argument(
        "--key",
        metavar="FILE",
        help="the run key every process of the run shares (tandem keygen FILE; else "
        "$TANDEM_RUN_KEY): every message is tagged with it and checked (docs/protocol.md)",
    )
    _add_rerun(
        p,
        "save runs/<run>/<role>.rrd (default); spawn or connect=URL: also stream it live to a "
        "viewer (spawned beside this interpreter, port 9876 unless =PORT)",
    )
    p.add_argument("--rerun-dir", metavar="DIR", help="where --rerun save writes (runs/<run>)")


def _add_pipelined(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--pipelined",
        action="store_true",
        help="a tick's commands answer the previous tick's sensors (NAO's DCM applies a "
        "cycle's commands at the next cycle): the world steps while the robots compute, a "
        "faster run with a tick more delay in every feedback (MuJoCo only; docs/decisions)",
    )


def _add_link_impairments(p: argparse.ArgumentParser) -> None:
    """The leader → follower link's injected impairments (the scenario's, overridden)."""
    p.add_argument("--delay", type=_delay, help="leader→follower one-way delay [s]")
    p.add_argument("--jitter", type=_delay, help="leader→follower jitter, uniform ± [s]")
    p.add_argument("--loss", type=_probability, help="leader→follower Bernoulli loss [0-1]")
    p.add_argument(
        "--burst",
        type=_number("messages", 1.0),
        metavar="MESSAGES",
        help="lose --loss of the messages in bursts this long on average (Gilbert-Elliott)",
    )
    p.add_argument("--seed", type=int, help="seed of the impairments")


def _add_rerun(p: argparse.ArgumentParser, help_text: str) -> None:
    p.add_argument(
        "--rerun", default="save", metavar="save|spawn[=PORT]|connect=URL|off", help=help_text
    )


def _add_tls(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--tls",
        metavar="DIR",
        help="mutual TLS with this role's certificate from DIR (ca.pem, ROLE.pem, "
        "ROLE-key.pem; docs/deploy.md); endpoints are then tls/HOST:PORT",
    )


def _number(
    what: str, low: float, high: float = math.inf, above: bool = False
) -> Callable[[str], float]:
    """argparse's type for a finite number in [low, high] (`above`: low itself refused): a
    clear error and exit status 2 for anything else, nan and inf included."""
    bounds = f"> {low:g}" if above else f">= {low:g}"
    bounds += f" and <= {high:g}" if math.isfinite(high) else ""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
        inside = (value > low if above else value >= low) and value <= high
        if not (math.isfinite(value) and inside):
            raise argparse.ArgumentTypeError(f"expected {what} {bounds}, got {text}")
        return value

    return parse


def _messages(text: str) -> int:
    """argparse's type for a count of messages, at least one."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a count of messages >= 1, got {text!r}")
    return int(text)


_seconds = _number("seconds", 0.0, above=True)  # a wall-time window
_metres = _number("metres", 0.0, above=True)
_delay = _number("seconds", 0.0)
_probability = _number("a probability", 0.0, 1.0)


def _add_robot(sub: argparse._SubParsersAction[argparse.ArgumentParser], role: str) -> None:
    p = sub.add_parser(role, help=f"run the {role} robot's process (sim time, lockstep)")
    _add_process_options(p)
    p.add_argument(
        "--plan-wait",
        type=_seconds,
        default=5.0,
        metavar="S",
        help="wall time to agree the plan: the leader sends it for S s until the follower acks "
        "it, the follower waits S + 5 s for it (default 5; start the two within that)",
    )
    p.add_argument(
        "--kind",
        choices=["improved", "baseline"],
        default="improved",
        help="controller: with or without the cumulative error",
    )
    p.add_argument(
        "--stabiliser",
        choices=["on", "off"],
        help="the sole-sensor stabiliser (default: the scenario's [stabiliser] enabled)",
    )
    if role == "follower":
        p.add_argument(
            "--follower",
            choices=["predictive", "naive"],
            default="predictive",
            help="use tick stamps and the plan to predict the leader, or the latest state as-is",
        )
        _add_link_impairments(p)


def _add_simhost(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "simhost",
        help="run the world: both robots' hardware (MuJoCo physics, or the kinematic LIPM world)",
    )
    _add_process_options(p, default_mode="router")  # it routes between the robots
    p.add_argument(
        "--world",
        choices=["mujoco", "lipm"],
        default="mujoco",
        help="MuJoCo physics with the stretcher (default), or the fast kinematic LIPM world",
    )
    p.add_argument("--metrics-out", metavar="FILE", help="write the run's metrics (JSON)")
    p.add_argument("--max-sim-s", type=_seconds, help="stop after this much sim time")
    p.add_argument(
        "--grasp",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="the hands hold the stretcher from the grasp to the release (default; "
        "--no-grasp leaves it on its stands)",
    )
    p.add_argument(
        "--friction",
        type=_number("a friction coefficient", 0.0, above=True),
        help="floor friction coefficient (default: the scenario's)",
    )
    p.add_argument("--real-time", action="store_true", help="pace the ticks to the wall clock")
    _add_pipelined(p)
    p.add_argument(
        "--start-wait",
        type=_seconds,
        default=30.0,
        metavar="S",
        help="wall time the first tick waits for both robots' commands (default 30: start "
        "the robots within it)",
    )
    p.add_argument(
        "--command-timeout-s",
        type=_seconds,
        help="wall time to wait for a robot's command before holding its last "
        "(default: the scenario's safety.command_timeout_s)",
    )


def _add_router(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "router",
        help="run a Zenoh router for processes on separate hosts (docs/deploy.md)",
        description="A Zenoh router: robots and the world connect to it as clients or peers.",
    )
    p.add_argument(
        "--listen",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="endpoint to listen on (repeatable; default tcp/0.0.0.0:7447 unless --zenoh-config)",
    )
    p.add_argument(
        "--connect", action="append", default=[], metavar="ENDPOINT", help="another router"
    )
    p.add_argument("--zenoh-config", metavar="FILE", help="a Zenoh JSON5 config as the base")
    _add_tls(p)
    p.add_argument(
        "--key",
        metavar="FILE",
        help="with --tls: the run key (else $TANDEM_RUN_KEY); each role logs in with a "
        "password derived from it, so a certificate alone opens no session",
    )


def _add_demo(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "demo",
        help="run a scenario with the world, leader and follower as separate processes",
        description="Starts simhost, leader and follower (and a router with --router) on this "
        "machine, runs the scenario in sim time, writes runs/<id>/ (run.rrd, metrics.json, "
        "report.md), prints a summary table. Exit status 0 when both robots finished the task.",
    )
    p.add_argument("--scenario", default="scenarios/paper.toml", help="scenario TOML file")
    p.add_argument(
        "--world",
        choices=["mujoco", "lipm"],
        default="mujoco",
        help="MuJoCo physics with the stretcher (default; docs/physics.md) or the fast "
        "kinematic LIPM world",
    )
    p.add_argument("--kind", choices=["improved", "baseline"], default="improved")
    p.add_argument("--follower", choices=["predictive", "naive"], default="predictive")
    _add_link_impairments(p)
    p.add_argument(
        "--stabiliser",
        choices=["on", "off"],
        help="the robots' sole-sensor stabiliser (default: on in MuJoCo, else the scenario's)",
    )
    p.add_argument("--real-time", action="store_true", help="pace the world to the wall clock")
    _add_pipelined(p)
    _add_rerun(
        p,
        "save runs/<id>/run.rrd (default); spawn: also open a viewer (beside this interpreter, "
        "port 9876 unless =PORT) and watch the run live; connect=URL: stream to a running one",
    )
    p.add_argument("--json", action="store_true", help="print the metrics as JSON on stdout")
    p.add_argument(
        "--figures",
        action="store_true",
        help="draw report.md's figures after the summary (else later: tandem figures RUN_DIR)",
    )
    p.add_argument(
        "--approach",
        action="store_true",
        help="each robot starts away from its grasp pose and walks there by its camera first "
        "([approach], seed 0; MuJoCo)",
    )
    p.add_argument("--approach-seed", type=int, help="--approach with this seed of the starts")
    p.add_argument("--run", help="run id (default demo-<UTC time>-<random>)")
    p.add_argument("--runs-dir", default="runs", help="where runs/<id>/ goes")
    p.add_argument("--router", action="store_true", help="route through a separate router")
    p.add_argument(
        "--timeout-s", type=_seconds, default=900.0, help="wall-time limit of the whole run"
    )


def _add_keygen(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "keygen",
        help="write a new run key: every process of a run needs the same one (--key FILE)",
        description="32 random bytes as 64 hex digits, readable by you only; never overwrites. "
        "Copy it to each host of the run (or give it as $TANDEM_RUN_KEY); `tandem demo` "
        "makes one per run by itself.",
    )
    p.add_argument("file", help="where to write it")


def _add_figures(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "figures",
        help="draw a finished run's figures into its directory (listed in its report.md)",
        description="The paper's figures for one run (ZMP tracking, ZMP error, the pair's "
        "errors, the links' latency), from runs/<id>/world.trace.npz and metrics.json.",
    )
    p.add_argument("run_dir", help="the run's directory (runs/<id>)")


def _add_view(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "view",
        help="open a saved run's recording in the Rerun viewer",
        description="RUN is a run id (under --runs-dir), a run's directory or an .rrd file; a "
        "run whose processes' recordings were never merged is merged first.",
    )
    p.add_argument("run", metavar="RUN", help="run id, run directory or .rrd file")
    p.add_argument("--runs-dir", default="runs", help="where run ids are looked up")
    p.add_argument("--web", action="store_true", help="the web viewer, served locally")


def _add_inspect_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--run", help="only this run's keys (default: every run)")
    p.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="the run's router: its world's --listen endpoint, or tandem router's "
        "(default tcp/127.0.0.1:7447; repeatable)",
    )
    p.add_argument("--mode", choices=["client", "peer"], default="client")
    p.add_argument("--zenoh-config", metavar="FILE", help="a Zenoh JSON5 config as the base")
    p.add_argument(
        "--key",
        metavar="FILE",
        help="the run key (runs/<id>/run.key; else $TANDEM_RUN_KEY if set): check each "
        "message's tag as its receivers do",
    )
    p.add_argument("--json", action="store_true", help="JSON lines on stdout")


def _add_topics(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "topics",
        help="a run's keys live: message types, senders, rates, sizes, processes alive",
        description="Like ros2 topic list and hz: taps every key of the run through its router "
        "and decodes each message with the wire's codec; redraws every 2 s until Ctrl-C, or "
        "prints once after --duration.",
    )
    _add_inspect_options(p)
    p.add_argument("--duration", type=_seconds, metavar="S", help="watch S seconds, print, exit")


def _add_echo(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "echo",
        help="print each decoded message on a key as it comes",
        description="Like ros2 topic echo. KEY is a key expression; one that does not start "
        "with tandem/ is taken within --run (e.g. leader/state, */cmd).",
    )
    p.add_argument("key_expr", metavar="KEY")
    _add_inspect_options(p)
    p.add_argument("--count", type=_messages, metavar="N", help="stop after N messages")
    p.add_argument(
        "--timeout", type=_seconds, metavar="S", help="exit 1 when nothing comes within S seconds"
    )


def _add_zenoh_config(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "zenoh-config",
        help="print a role's Zenoh config with mutual TLS (the router's with access control)",
        description="The JSON5 config `--tls` builds, for a router of your own (zenohd) or to "
        "read what the access control allows. Certificate paths are written as given.",
    )
    p.add_argument("role", choices=["router", "leader", "follower", "simhost"])
    p.add_argument("--tls", metavar="DIR", required=True, help="certificate directory")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT")
    p.add_argument(
        "--key",
        metavar="FILE",
        help="add the role's login derived from this run key (the router's: with "
        "--credentials, where its user:password file is written)",
    )
    p.add_argument("--credentials", metavar="FILE", help="router: write its logins here")


def _add_topology(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "topology",
        help="print a run's processes and their command lines (deploy/topology.py)",
        description="The processes `tandem demo` starts, in order; --compose prints the compose "
        "file of the same topology (deploy/compose.yaml).",
    )
    p.add_argument("scenario", nargs="?", default="scenarios/paper.toml")
    p.add_argument("--world", choices=["mujoco", "lipm"], default="mujoco")
    p.add_argument("--run", default="tandem")
    p.add_argument("--endpoint", default="tcp/127.0.0.1:7447")
    p.add_argument("--router", action="store_true", help="with a router of its own")
    p.add_argument("--compose", action="store_true", help="print deploy/compose.yaml")
    p.add_argument("--tls", action="store_true", help="with --compose: deploy/compose.tls.yaml")


def _run_topology(args: argparse.Namespace) -> int:
    import shlex

    from deploy.topology import RunSpec, compose_tls_yaml, compose_yaml, processes

    if args.compose:
        sys.stdout.write(compose_tls_yaml() if args.tls else compose_yaml())
        return 0
    spec = RunSpec(args.scenario, args.run, args.endpoint, world=args.world, router=args.router)
    for process in processes(spec):
        print(f"{process.name:9s} tandem {shlex.join(process.args)}")
    return 0


def _add_sweep(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "sweep",
        help="latency-injection experiments: a grid of impairments x designs x seeds",
        description="Each cell is a full distributed run (world, leader, follower over Zenoh). "
        "results.csv gets one row per run as it ends; a killed sweep resumes from it. "
        "report.md and figures at the end (docs/experiments.md).",
    )
    p.add_argument("grid", help="grid file (TOML [sweep] table; deploy/sweeps/)")
    p.add_argument("--out", required=True, help="the sweep's folder (results.csv, report.md)")
    p.add_argument("--jobs", type=int, help="runs at a time (default: half the cores, at least 1)")
    p.add_argument("--timeout-s", type=_seconds, default=600.0, help="wall-time limit per run")


def _add_suite(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "suite",
        help="every scenario of a folder, the improved and the baseline law side by side",
        description="Each scenario x law is a full distributed run (world, leader, follower "
        "over Zenoh). results.csv gets one row per run as it ends; a killed suite resumes from "
        "it. report.md has a table per scenario with pass/fail on each threshold "
        "(docs/experiments.md). Exit status 0 when the improved law passes every check.",
    )
    p.add_argument("directory", nargs="?", default="scenarios/suite", help="the scenarios' folder")
    p.add_argument("--world", choices=["mujoco", "lipm"], default="mujoco")
    p.add_argument(
        "--kind", choices=["improved", "baseline", "both"], default="both", help="which laws"
    )
    p.add_argument("--jobs", type=int, default=1, help="runs at a time (each is three processes)")
    p.add_argument("--out", help="the suite's folder (default runs/suite-<world>)")
    p.add_argument("--timeout-s", type=_seconds, default=600.0, help="wall-time limit per run")
    p.add_argument(
        "--figures", action="store_true", help="draw the worst runs' figures into report.md"
    )


def _add_dataset(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "dataset",
        help="render randomised camera scenes of the stretcher as a YOLO data set",
        description="The leader's bottom camera in the MuJoCo world, posed about its handles "
        "with random lighting, head aim and distractor boxes: images/, labels/ (class cx cy w "
        "h, normalised), data.yaml, scenes.jsonl (docs/perception.md).",
    )
    p.add_argument("out", help="a new folder for the data set")
    p.add_argument("--count", type=int, default=500, help="images to render")
    p.add_argument("--seed", type=int, default=0, help="seed of the scenes")
    p.add_argument("--size", default="320x240", metavar="WxH", help="image size in pixels")
    p.add_argument("--scenario", default="scenarios/paper.toml", help="scenario TOML file")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tandem", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_offline(sub)
    _add_gains(sub)
    _add_robot(sub, "leader")
    _add_robot(sub, "follower")
    _add_simhost(sub)
    _add_router(sub)
    _add_demo(sub)
    _add_figures(sub)
    _add_keygen(sub)
    _add_view(sub)
    _add_topics(sub)
    _add_echo(sub)
    _add_zenoh_config(sub)
    _add_topology(sub)
    _add_sweep(sub)
    _add_suite(sub)
    _add_dataset(sub)
    return parser


def _session(args: argparse.Namespace) -> SessionConfig:
    from common.transport.config import Mode, SessionConfig, mode_in_file

    role = args.command
    mode = args.mode or ("client" if args.tls else None)
    if mode is None and args.zenoh_config:
        mode = mode_in_file(args.zenoh_config)  # the file's, unless --mode says otherwise
    mode = mode or args.default_mode
    auth = None
    if hasattr(args, "key"):  # a process of a run: its messages are tagged and checked
        from common.protocol.auth import RunAuth, load_run_key

        auth = RunAuth(load_run_key(args.key), args.run, role)
    return SessionConfig(
        Mode(mode),
        tuple(args.listen),
        tuple(args.connect),
        config_file=args.zenoh_config,
        tls_dir=args.tls,
        role=role,
        auth=auth,
    )


def _with_link_overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    import dataclasses

    from common.transport.impairment import Jitter, JitterKind, Loss

    base = scenario.link("leader_to_follower")
    if all(v is None for v in (args.delay, args.jitter, args.loss, args.burst, args.seed)):
        return scenario
    loss = base.loss
    if args.burst is not None:
        loss = Loss.in_bursts(base.loss.rate if args.loss is None else args.loss, args.burst)
    elif args.loss is not None:
        loss = Loss(rate=args.loss)
    link = dataclasses.replace(
        base,
        delay_s=base.delay_s if args.delay is None else args.delay,
        jitter=base.jitter if args.jitter is None else Jitter(JitterKind.UNIFORM, args.jitter),
        loss=loss,
        seed=base.seed if args.seed is None else args.seed,
    )
    return dataclasses.replace(scenario, links={**scenario.links, "leader_to_follower": link})


def _logging(role: str) -> None:
    import logging

    logging.basicConfig(
        level=logging.INFO,
        stream=sys.stderr,
        format=f"%(asctime)s {role} %(levelname)s %(name)s: %(message)s",
    )


def _run_robot(args: argparse.Namespace) -> int:
    from common.control.gains import ControllerKind
    from common.robot.loop import EXIT_INTERRUPTED, RobotOptions
    from common.robot.process import run_robot
    from common.robot.role import Role
    from common.scenario import load_scenario
    from deploy.runtime import run_blocking_until_signalled

    _logging(args.command)
    scenario = load_scenario(args.scenario)
    role: Role
    if args.command == "follower":
        from follower.role import FollowerRole

        scenario = _with_link_overrides(scenario, args)
        role = FollowerRole(naive=args.follower == "naive")
    else:
        from leader.role import LeaderRole

        role = LeaderRole()
    options = RobotOptions(
        run=args.run,
        kind=ControllerKind(args.kind),
        naive=getattr(args, "follower", "predictive") == "naive",
        rerun=args.rerun,
        rerun_dir=args.rerun_dir,
        stabiliser=None if args.stabiliser is None else args.stabiliser == "on",
        plan_deadline_s=args.plan_wait,
    )
    session = _session(args)
    return run_blocking_until_signalled(
        lambda: run_robot(role, scenario, options, session), args.command, EXIT_INTERRUPTED
    )


def _run_simhost(args: argparse.Namespace) -> int:
    from pathlib import Path

    from common.scenario import load_scenario
    from common.viz.recorder import RunRecorder
    from deploy.runtime import run_blocking_until_signalled
    from simhost.lockstep import LockstepOptions
    from simhost.process import WorldOptions, run_simhost

    _logging("simhost")
    scenario = load_scenario(args.scenario)
    directory = Path(args.rerun_dir or f"runs/{args.run}")
    recorder = RunRecorder(args.run, "simhost", args.rerun, directory, scenario.model.ts_s)
    world = WorldOptions(args.world, args.grasp, args.friction, drawn=recorder.enabled)
    options = LockstepOptions(
        run=args.run,
        command_timeout_s=args.command_timeout_s,
        max_sim_s=args.max_sim_s,
        metrics_out=Path(args.metrics_out) if args.metrics_out else None,
        real_time=args.real_time,
        start_wait_s=args.start_wait,
        pipelined=args.pipelined,
    )
    session = _session(args)
    return run_blocking_until_signalled(
        lambda: run_simhost(scenario, world, options, session, recorder), "simhost", 130
    )


def _run_router(args: argparse.Namespace) -> int:
    from common.transport.config import Mode, SessionConfig
    from deploy.router import serve
    from deploy.runtime import run_until_signalled

    _logging("router")
    default = "tls/0.0.0.0:7447" if args.tls else "tcp/0.0.0.0:7447"
    listen = tuple(args.listen) or (() if args.zenoh_config else (default,))
    auth, credentials = None, None
    if args.tls:  # the run's roles log in: the router checks them against the run key
        import tempfile
        from pathlib import Path

        from common.protocol.auth import RunAuth, load_run_key
        from common.protocol.keys import ANY_RUN
        from common.transport.security import write_credentials

        run_key = load_run_key(args.key)
        auth = RunAuth(run_key, ANY_RUN, "router")
        directory = tempfile.TemporaryDirectory(prefix="tandem-router-")
        credentials = write_credentials(run_key, Path(directory.name) / "logins")
    session = SessionConfig(
        Mode.ROUTER,
        listen,
        tuple(args.connect),
        config_file=args.zenoh_config,
        tls_dir=args.tls,
        role="router",
        auth=auth,
        credentials=credentials,
    )
    return run_until_signalled(lambda: serve(session), "router", interrupted_status=0)


def _run_demo(args: argparse.Namespace) -> int:
    import shlex
    from pathlib import Path

    from deploy.demo import DemoOptions, run_demo
    from deploy.runtime import run_until_signalled

    _logging("demo")
    link_args: list[str] = []
    for flag in ("delay", "jitter", "loss", "burst", "seed"):
        value = getattr(args, flag)
        if value is not None:
            link_args += [f"--{flag}", str(value)]
    options = DemoOptions(
        scenario=Path(args.scenario),
        world=args.world,
        kind=args.kind,
        follower=args.follower,
        link_args=tuple(link_args),
        real_time=args.real_time,
        pipelined=args.pipelined,
        rerun=args.rerun,
        as_json=args.json,
        run=args.run,
        runs_dir=Path(args.runs_dir),
        router=args.router,
        timeout_s=args.timeout_s,
        stabiliser=args.stabiliser,
        figures=args.figures,
        approach_seed=0 if args.approach and args.approach_seed is None else args.approach_seed,
        command=shlex.join(["tandem", *sys.argv[1:]]),
    )
    return run_until_signalled(lambda: run_demo(options), "demo", interrupted_status=130)


def _run_keygen(args: argparse.Namespace) -> int:
    from pathlib import Path

    from common.protocol.auth import write_run_key

    write_run_key(Path(args.file))
    print(f"wrote a run key to {args.file}: give it to every process of the run (--key)")
    return 0


def _run_figures(args: argparse.Namespace) -> int:
    from pathlib import Path

    from deploy.demo import draw_figures

    directory = Path(args.run_dir)
    written = draw_figures(directory)
    print(f"{len(written)} figures in {directory}/ (report.md lists them)", file=sys.stderr)
    return 0


def _run_view(args: argparse.Namespace) -> int:
    from pathlib import Path

    from common.viz.viewer import open_recording
    from deploy.demo import recording_of

    return open_recording(recording_of(args.run, Path(args.runs_dir)), web=args.web)


def _inspect_session(args: argparse.Namespace) -> SessionConfig:
    from common.transport.config import Mode, SessionConfig

    connect = tuple(args.connect) or (() if args.zenoh_config else ("tcp/127.0.0.1:7447",))
    return SessionConfig(Mode(args.mode), (), connect, config_file=args.zenoh_config)


def _inspect_run_key(args: argparse.Namespace) -> bytes | None:
    """The run key to check tags with: --key FILE, else $TANDEM_RUN_KEY, else none."""
    import os

    from common.protocol.auth import RUN_KEY_ENV, load_run_key

    if args.key is None and RUN_KEY_ENV not in os.environ:
        return None
    return load_run_key(args.key)


def _run_topics(args: argparse.Namespace) -> int:
    from deploy.inspect import run_key, run_topics
    from deploy.runtime import run_blocking_until_signalled

    config, secret = _inspect_session(args), _inspect_run_key(args)
    key = run_key(args.run)
    return run_blocking_until_signalled(
        lambda: run_topics(config, key, args.duration, args.json, secret), "topics", 0
    )


def _run_echo(args: argparse.Namespace) -> int:
    from deploy.inspect import run_echo, run_key
    from deploy.runtime import run_blocking_until_signalled

    config, secret = _inspect_session(args), _inspect_run_key(args)
    key = run_key(args.run, args.key_expr)
    return run_blocking_until_signalled(
        lambda: run_echo(config, key, args.count, args.timeout, args.json, secret), "echo", 0
    )


def _run_zenoh_config(args: argparse.Namespace) -> int:
    from pathlib import Path

    from common.transport.security import TlsFiles, tls_config, write_credentials

    mode = "router" if args.role == "router" else "client"
    run_key, credentials = None, None
    if args.key is not None:
        from common.protocol.auth import load_run_key

        run_key = load_run_key(args.key)
        if mode == "router":
            if args.credentials is None:
                raise TandemError("a router's logins need --credentials FILE to be written to")
            credentials = write_credentials(run_key, Path(args.credentials))
    document = tls_config(
        args.role,
        mode,
        tuple(args.listen),
        tuple(args.connect),
        TlsFiles(Path(args.tls)),
        check_files=False,
        run_key=run_key,
        credentials=credentials,
    )
    print(json.dumps(document, indent=2))
    return 0


def _run_sweep(args: argparse.Namespace) -> int:
    from pathlib import Path

    from deploy.runtime import run_until_signalled
    from deploy.sweep import SweepOptions, run_sweep

    _logging("sweep")
    options = SweepOptions(Path(args.grid), Path(args.out), timeout_s=args.timeout_s)
    if args.jobs is not None:
        if args.jobs < 1:
            print("tandem sweep: --jobs must be at least 1", file=sys.stderr)
            return 2
        options = SweepOptions(options.grid, options.out, args.jobs, args.timeout_s)
    return run_until_signalled(lambda: run_sweep(options), "sweep", interrupted_status=130)


def _run_suite(args: argparse.Namespace) -> int:
    from pathlib import Path

    from deploy.runtime import run_until_signalled
    from deploy.suite.runner import KINDS, SuiteOptions, run_suite

    _logging("suite")
    if args.jobs < 1:
        print("tandem suite: --jobs must be at least 1", file=sys.stderr)
        return 2
    options = SuiteOptions(
        directory=Path(args.directory),
        out=Path(args.out or f"runs/suite-{args.world}"),
        world=args.world,
        kinds=KINDS if args.kind == "both" else (args.kind,),
        jobs=args.jobs,
        timeout_s=args.timeout_s,
        figures=args.figures,
    )
    return run_until_signalled(lambda: run_suite(options), "suite", interrupted_status=130)


def _image_size(text: str) -> tuple[int, int]:
    width, sep, height = text.lower().partition("x")
    if not sep or not width.isdigit() or not height.isdigit() or "0" in (width, height):
        raise TandemError(f"--size must be WIDTHxHEIGHT in pixels, e.g. 320x240, got {text!r}")
    return int(width), int(height)


def _run_dataset(args: argparse.Namespace) -> int:
    from pathlib import Path

    from common.scenario import load_scenario
    from simhost.perception.dataset import write_dataset

    size = _image_size(args.size)
    summary = write_dataset(
        Path(args.out), load_scenario(args.scenario), args.count, args.seed, size
    )
    print(
        f"wrote {summary.images} images with {summary.labels} handles "
        f"({summary.empty_images} with none) to {args.out}",
        file=sys.stderr,
    )
    return 0


def _run_offline(args: argparse.Namespace) -> int:
    from common.control.preview import LoopMode
    from common.scenario import load_scenario
    from deploy.offline import offline_report, run_offline, unplayed
    from deploy.reports.report import format_table

    scenario = load_scenario(args.scenario)
    loop = LoopMode(args.loop) if args.loop else None
    missing = unplayed(scenario)
    if missing:
        print(
            "tandem offline: the control core on cart-table plants does not play "
            f"{', '.join(missing)} (run it in a world: tandem demo)",
            file=sys.stderr,
        )
    report = offline_report(scenario, loop)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_table(report))
    if args.plots:
        from common.control.gains import ControllerKind
        from deploy.reports.plots import write_paper_figures

        runs = {kind: run_offline(scenario, kind, loop) for kind in ControllerKind}
        written = write_paper_figures(scenario, runs, args.plots)
        print(f"wrote {len(written)} figures to {args.plots}", file=sys.stderr)
    return 0


def _run_gains(args: argparse.Namespace) -> int:
    from common.control.gains import ControllerKind, PreviewWeights, gains_for, preview_steps
    from common.control.lipm import STANDARD_GRAVITY_MPS2, CartTableModel

    model = CartTableModel(args.ts, args.zc, args.g or STANDARD_GRAVITY_MPS2)
    weights = PreviewWeights(args.qe, args.qx, args.r)
    gains = gains_for(
        ControllerKind(args.kind), model, weights, preview_steps(args.preview, args.ts)
    )
    document = {"Gi": gains.gi, "Gx": gains.gx.tolist(), "Gp": gains.gp.tolist()}
    if args.json:
        print(json.dumps(document))
    else:
        print(f"Gi = {gains.gi:.6g}")
        print("Gx = [" + ", ".join(f"{v:.6g}" for v in gains.gx) + "]")
        print(
            f"Gp = {gains.preview_steps} values, Gp(1) = {gains.gp[0]:.6g}, "
            f"Gp(N_L) = {gains.gp[-1]:.6g}, ΣGp = {gains.gp.sum():.6g}"
        )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (2 for bad input, with one clear message)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "pipelined", False) and args.world == "lipm":
        parser.error(
            "--pipelined needs --world mujoco: the kinematic LIPM world is ideal hardware, "
            "and the paper's law alone does not survive a tick's delay "
            "(docs/decisions/0013-pipelined-lockstep.md)"
        )
    handlers = {
        "offline": _run_offline,
        "gains": _run_gains,
        "leader": _run_robot,
        "follower": _run_robot,
        "simhost": _run_simhost,
        "router": _run_router,
        "demo": _run_demo,
        "figures": _run_figures,
        "keygen": _run_keygen,
        "view": _run_view,
        "topics": _run_topics,
        "echo": _run_echo,
        "zenoh-config": _run_zenoh_config,
        "topology": _run_topology,
        "sweep": _run_sweep,
        "suite": _run_suite,
        "dataset": _run_dataset,
    }
    try:
        return handlers[args.command](args)
    except TandemError as exc:
        print(f"tandem {args.command}: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a path given that cannot be used: a file where a folder goes, …
        if exc.filename is None:
            raise
        print(f"tandem {args.command}: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
