"""Screenshots of a run as the viewer shows it, made headless: the native viewer (the `rerun`
beside this interpreter) started without a window under Rerun's viewer control, the run's
recording opened, the time cursor put at a moment of the walk, one PNG per tab of the run's
layout (common/viz/blueprint.py).

Needs a graphics stack the viewer can draw with; on a machine without a GPU, Mesa's software
Vulkan (Debian: mesa-vulkan-drivers) under a virtual display (xvfb):

    xvfb-run -a -s "-screen 0 1600x1000x24" python bench/viewer_screenshots.py runs/<id> \\
        --out /tmp/shots --at 9.0

Without a run directory it makes one first (`tandem demo`, MuJoCo world, into a temporary
folder). docs/images/viewer-*.png were made so (docs/physics.md); other runs' PNGs are
generated output: keep them out of the repository.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from common.viz.viewer import rerun_binary  # noqa: E402
from deploy.supervisor import free_port  # noqa: E402

LOAD_WAIT_S = 20.0  # wall: a software-rendered viewer loading a 6 MB recording


def make_run(world: str) -> Path:
    """A fresh run of the paper's scenario (its directory)."""
    runs = Path(tempfile.mkdtemp(prefix="tandem-shots-"))
    command = [sys.executable, "-m", "deploy.cli", "demo", "--world", world]
    subprocess.run([*command, "--runs-dir", str(runs), "--run", "shots"], cwd=ROOT, check=True)
    return runs / "shots"


def tabs_of(blueprint: dict[str, Any]) -> tuple[str, list[tuple[str, str]]]:
    """The layout's tab container and its tabs (entity path, name), in order."""
    for path, parts in blueprint.items():
        container = parts.get("ContainerBlueprint", {})
        if container.get("container_kind") == "Tabs":
            names = [
                blueprint[c]["ContainerBlueprint"].get("display_name", c)
                for c in container["contents"]
            ]
            return path, list(zip(container["contents"], names, strict=True))
    raise SystemExit("the recording's layout has no tabs: is it a Tandem run?")


def wait_loaded(viewer: Any, timeout_s: float = LOAD_WAIT_S) -> None:
    """Until the viewer has loaded everything it was asked to open."""
    give_up = time.monotonic() + timeout_s
    while viewer.get_state().loading:
        if time.monotonic() > give_up:
            raise SystemExit(f"the viewer was still loading after {timeout_s} s")
        time.sleep(0.5)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", nargs="?", help="a run's directory (default: make one)")
    parser.add_argument("--world", default="mujoco", choices=["mujoco", "lipm"])
    parser.add_argument("--out", default="/tmp/tandem-shots", help="where the PNGs go")
    parser.add_argument("--at", type=float, default=9.0, help="sim time of the shots (s)")
    args = parser.parse_args()

    import rerun as rr

    run_dir = Path(args.run_dir) if args.run_dir else make_run(args.world)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    viewer = rr.Viewer.spawn(
        headless=True,
        port=free_port(),
        executable_path=rerun_binary(),
        hide_welcome_screen=True,
        detach_process=False,
    )
    try:
        viewer.open(str((run_dir / "run.rrd").resolve()))
        wait_loaded(viewer)
        viewer.set_time("sim_time", duration=args.at, play_state="paused")
        container, tabs = tabs_of(viewer.get_blueprint(of="recording").blueprint)
        for tab, name in tabs:
            update = {container: {"ContainerBlueprint": {"active_tab": tab}}}
            viewer.set_blueprint(update, of="recording", mode="partial")
            time.sleep(1.0)
            shot = out / f"{run_dir.name}-{name.replace(' ', '_')}.png"
            viewer.save_screenshot(str(shot))
            print(shot)
    finally:
        viewer.quit()
    return 0


if __name__ == "__main__":
    sys.exit(main())
