"""`tandem demo`: the world, the leader and the follower (and a router) as separate processes.

Each is a real OS process speaking real Zenoh on loopback, exactly as on separate hosts
(docs/deploy.md); the demo only starts them, shows their progress, and gathers the run into
`runs/<id>/`: `run.rrd` (the processes' recordings merged), `metrics.json`, `report.md` with
figures, and each process's log. With `--rerun spawn` it starts one viewer (beside the
interpreter: common/viz/viewer.py) and every process streams to it live as well as saving its
file; a viewer that falls behind loses live samples, never the run's.
"""

from __future__ import annotations

import asyncio
import json
import logging
import secrets
import shlex
import signal
import sys
import time
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from common.errors import TandemError
from common.protocol.auth import write_run_key
from common.protocol.keys import RunKeys
from common.scenario import Scenario, load_scenario
from common.viz.recorder import merge_recordings, parse_target
from common.viz.viewer import spawn_viewer
from deploy.progress import ProgressView
from deploy.reports.report import format_table
from deploy.reports.run_report import exit_status, rewrite_report, run_metrics, write_report
from deploy.supervisor import Child, ChildError, free_port
from deploy.topology import ROBOTS, STOP_ORDER, RunSpec, processes, recording_parts

log = logging.getLogger("tandem.demo")

READY_TIMEOUT_S = 60.0
STOP_TIMEOUT_S = 4.0  # wall: every process stopped together, killed past this


class DemoError(TandemError):
    """The demo could not start or finish a run; says which process and why."""


@dataclass(frozen=True)
class DemoOptions:
    scenario: Path
    world: str = "mujoco"
    kind: str = "improved"
    follower: str = "predictive"
    link_args: tuple[str, ...] = ()  # --delay/--jitter/--loss/--seed for the follower
    real_time: bool = False
    pipelined: bool = False  # the world steps while the robots compute (--pipelined)
    rerun: str = "save"
    as_json: bool = False
    run: str | None = None
    runs_dir: Path = Path("runs")
    router: bool = False
    timeout_s: float = 900.0
    command: str = "tandem demo"
    figures: bool = False  # draw report.md's PNGs after the summary (`tandem figures` later)
    stabiliser: str | None = None  # on | off; None: on in MuJoCo, off in the LIPM world
    approach_seed: int | None = None  # start away from the grasp poses ([approach], this seed)


@dataclass
class DemoRun:
    """One demo's processes and where its files go."""

    options: DemoOptions
    scenario: Scenario
    run: str
    directory: Path
    view: ProgressView
    rerun: str | None = None  # what the processes are told, if not --rerun (spawn: its URL)
    children: dict[str, Child] = field(default_factory=dict)
    endpoint: str = ""

    def spec(self, endpoint: str) -> RunSpec:
        o = self.options
        return RunSpec(
            scenario=str(o.scenario),
            run=self.run,
            endpoint=endpoint,
            world=o.world,
            kind=o.kind,
            follower=o.follower,
            link_args=o.link_args,
            real_time=o.real_time,
            pipelined=o.pipelined,
            rerun=self.rerun or o.rerun,
            rerun_dir=str(self.directory),
            router=o.router,
            stabiliser=o.stabiliser,
            metrics_out=str(self.directory / "world.json"),
            key_file=str(self.directory / "run.key"),
        )

    async def start(self) -> None:
        """Every process of the run's topology, in order, each waiting for the last to be
        ready where the topology says so."""
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        for process in processes(self.spec(self.endpoint)):
            child = Child(
                process.name,
                process.argv(),
                log_path=self.directory / f"{process.name}.log",
                on_event=self.view.on_event,
                own_session=True,  # Ctrl-C reaches the demo, which stops them in order
            )
            self.children[process.name] = child
            await child.start()
            if process.ready:
                try:
                    await child.wait_for("ready", READY_TIMEOUT_S)
                except (ChildError, TimeoutError) as exc:
                    raise DemoError(
                        f"the {child.name} did not come up ({exc}); its log "
                        f"{child.log_path}:\n{child.log_tail()}"
                    ) from exc

    async def wait(self) -> dict[str, int]:
        """Every process but the router, to its end; then the router is stopped."""
        names = [n for n in self.children if n != "router"]
        async with asyncio.timeout(self.options.timeout_s):
            codes = await asyncio.gather(*(self.children[n].wait() for n in names))
        if "router" in self.children:
            await self.children["router"].stop(signal.SIGINT, STOP_TIMEOUT_S)
        return dict(zip(names, codes, strict=True))

    async def stop_all(self) -> None:
        """SIGINT to whatever still runs, in the stop order (robots, the world, the router)
        without waiting between them; each is killed STOP_TIMEOUT_S later if still there."""
        running = [
            self.children[name]
            for name in STOP_ORDER
            if name in self.children and self.children[name].process is not None
        ]
        results = await asyncio.gather(
            *(child.stop(signal.SIGINT, STOP_TIMEOUT_S) for child in running),
            return_exceptions=True,
        )
        for child, result in zip(running, results, strict=True):
            if not isinstance(result, BaseException):
                continue
            assert child.process is not None  # stopping one must not leave others
            if child.process.returncode is None:
                child.process.kill()
                log.error("stopping the %s failed (%r): killed", child.name, result)
            elif not isinstance(result, asyncio.CancelledError):  # a stop cut short, yet done
                log.error("stopping the %s failed: %r", child.name, result)

    def merge(self) -> Path | None:
        if parse_target(self.options.rerun).kind == "off":
            return None
        parts = recording_parts(self.directory)
        try:
            return merge_recordings(parts, self.directory / "run.rrd")
        except (TandemError, OSError) as exc:
            log.error("could not merge the recordings: %s", exc)
            return None

    def summary(self, name: str) -> dict[str, Any] | None:
        events = self.children[name].of_kind("summary") if name in self.children else []
        return events[-1] if events else None

    def results(self, codes: dict[str, int]) -> dict[str, Any]:
        world_file = self.directory / "world.json"
        if not world_file.exists():
            raise DemoError(
                f"the world wrote no metrics ({world_file}):\n{_explain(codes, self)}\n"
                f"its log:\n{self.children['simhost'].log_tail()}"
            )
        world = json.loads(world_file.read_text())
        metrics = run_metrics(
            self.run,
            self.options.world,
            self.options.kind,
            world,
            {r: self.summary(r) for r in ROBOTS},
            codes,
        )
        metrics["command"] = self.options.command
        metrics["scenario_file"] = str(self.options.scenario.resolve())
        (self.directory / "metrics.json").write_text(json.dumps(metrics, indent=2))
        write_report(metrics, [], self.options.command, self.directory / "report.md")
        return metrics


def _new_run_id() -> str:
    return time.strftime("demo-%Y%m%d-%H%M%S-", time.gmtime()) + secrets.token_hex(2)


def _explain(codes: dict[str, int], run: DemoRun) -> str:
    lines = []
    for name, code in codes.items():
        if code != 0:
            summary = run.summary(name) or {}
            reason = summary.get("reason") or "see its log"
            status = exit_status(None, code)
            lines.append(f"{name} exited {status}: {reason} ({run.directory / (name + '.log')})")
    return "\n".join(lines)


@dataclass(frozen=True)
class RunOutcome:
    """What one run left: each process's exit status, the metrics, why it failed (if so)."""

    run: str
    directory: Path
    codes: dict[str, int]
    metrics: dict[str, Any]
    merged: Path | None
    failures: str  # "" when every process finished the task

    @property
    def ok(self) -> bool:
        return not self.failures


async def run_once(options: DemoOptions, view: ProgressView) -> RunOutcome:
    """Start the run's processes, wait for their end, gather `runs/<id>/`."""
    scenario = load_scenario(options.scenario)  # a bad file stops here, before any process
    target = parse_target(options.rerun)
    run_id = options.run or _new_run_id()
    RunKeys(run_id)  # a run id its processes refuse (`../x`, say) makes no directory either
    directory = options.runs_dir / run_id
    if directory.exists():
        raise DemoError(f"{directory} exists already: give another --run")
    viewer = None  # a viewer that does not start stops the demo here, before any file
    if target.kind == "spawn":
        viewer = f"connect={await asyncio.to_thread(spawn_viewer, target.port)}"
    directory.mkdir(parents=True)
    if options.approach_seed is not None:
        options = replace(options, scenario=_with_approach(options, directory, scenario))
        scenario = load_scenario(options.scenario)
    write_run_key(directory / "run.key")  # this run's own: its processes tag every message
    run = DemoRun(options, scenario, run_id, directory, view, rerun=viewer)
    try:
        await run.start()
        key = shlex.quote(str(directory / "run.key"))
        view.note(f"inspect it live: tandem topics --connect {run.endpoint} --key {key}")
        codes = await run.wait()
    except TimeoutError as exc:
        await run.stop_all()
        raise DemoError(f"the run took longer than {options.timeout_s:.0f} s (wall)") from exc
    except asyncio.CancelledError:
        await run.stop_all()
        merged = run.merge()
        view.interrupted(directory, merged)
        raise
    finally:
        await run.stop_all()
    merged = run.merge()
    metrics = run.results(codes)
    return RunOutcome(run_id, directory, codes, metrics, merged, _explain(codes, run))


def _with_approach(options: DemoOptions, directory: Path, scenario: Scenario) -> Path:
    """The run's scenario file: the one given with `[approach]` on at the seed asked for (and
    the cameras at 4 Hz unless it says otherwise), written into the run's directory."""
    path = directory / "scenario.toml"
    camera = "" if scenario.world.camera_hz > 0 else "\n[world]\ncamera_hz = 4.0\n"
    path.write_text(
        f"[scenario]\nextends = {json.dumps(str(options.scenario.resolve()))}\n"
        f"{camera}\n[approach]\nenabled = true\nseed = {options.approach_seed}\n"
    )
    return path


async def run_demo(options: DemoOptions) -> int:
    """Run one scenario across separate processes; 0 when every process finished the task."""
    view = ProgressView(sys.stderr)
    where = options.runs_dir / (options.run or "<id>")
    print(f"tandem demo: {options.world} world, files into {where}/", file=sys.stderr)
    outcome = await run_once(options, view)
    view.finish()
    metrics, directory = outcome.metrics, outcome.directory
    if options.as_json:
        print(json.dumps(metrics, indent=2))
    else:
        if metrics["results"]:
            print(format_table(metrics))
        print(f"\nfiles: {directory}/metrics.json, {directory}/report.md")
        if outcome.merged is not None:
            print(f"open the recording: tandem view {shlex.quote(str(directory))}")
        if not options.figures:
            print(f"draw the figures: tandem figures {directory}")
    if options.figures:
        written = draw_figures(directory)
        print(f"{len(written)} figures in {directory}/", file=sys.stderr)
    if not outcome.ok:
        print(f"tandem demo: the run did not finish:\n{outcome.failures}", file=sys.stderr)
        return 1
    return 0


def recording_of(run: str, runs_dir: Path) -> Path:
    """`tandem view RUN`: the recording of a run given as an .rrd, a run's directory or a run
    id under runs_dir; a run whose processes' files were never merged is merged first."""
    given = Path(run)
    if given.suffix == ".rrd":
        if not given.is_file():
            raise DemoError(f"no recording {given}")
        return given
    directory = given if given.is_dir() else runs_dir / run
    if not directory.is_dir():
        raise DemoError(f"no run {run}: not an .rrd, a run's directory, nor a run in {runs_dir}/")
    merged = directory / "run.rrd"
    if not merged.exists():
        merge_recordings(recording_parts(directory), merged)
    return merged


def draw_figures(directory: Path) -> list[Path]:
    """`tandem figures RUN_DIR`: a finished run's figures (deploy/reports/run_figures.py),
    listed in its report.md."""
    metrics_file = directory / "metrics.json"
    if not metrics_file.exists():
        raise DemoError(f"{directory} holds no metrics.json: is it a run directory?")
    from deploy.reports.run_figures import write_all_figures

    try:
        metrics = json.loads(metrics_file.read_text())
    except json.JSONDecodeError as exc:
        raise DemoError(f"{metrics_file} is not whole JSON ({exc}): did the run end?") from None
    scenario_file = Path(metrics.get("scenario_file", ""))
    if not scenario_file.is_file():
        raise DemoError(f"the run's scenario {scenario_file} is gone: its figures need it")
    scenario = load_scenario(scenario_file)
    try:
        figures = write_all_figures(directory, scenario.model.ts_s, scenario.formation, metrics)
    except KeyError as exc:
        raise DemoError(f"{metrics_file} has no {exc}: not a finished run's metrics") from None
    except zipfile.BadZipFile as exc:
        trace = directory / "world.trace.npz"
        raise DemoError(f"{trace} is not whole ({exc}): did the run end?") from None
    rewrite_report(directory, figures)
    return figures
