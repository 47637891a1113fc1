"""The `tandem` command."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from common.errors import TandemError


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
    p.add_argument("--ts", type=float, default=0.01, help="sampling period Ts [s]")
    p.add_argument("--zc", type=float, default=0.26, help="CoM height zc [m]")
    p.add_argument("--preview", type=float, default=1.6, help="preview horizon [s]")
    p.add_argument("--qe", type=float, default=1.0, help="weight on the ZMP error")
    p.add_argument("--qx", type=float, default=0.0, help="weight on the state increment (× I₃)")
    p.add_argument("--r", type=float, default=1e-6, help="weight on the input increment")
    p.add_argument("--g", type=float, default=None, help="gravity [m/s²] (default 9.80665)")
    p.add_argument(
        "--kind", choices=["improved", "baseline"], default="improved", help="which controller"
    )
    p.add_argument("--json", action="store_true", help="print JSON")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tandem", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_offline(sub)
    _add_gains(sub)
    return parser


def _run_offline(args: argparse.Namespace) -> int:
    from common.control.preview import LoopMode
    from common.offline import offline_report, run_offline
    from common.report import format_table
    from common.scenario import load_scenario

    scenario = load_scenario(args.scenario)
    loop = LoopMode(args.loop) if args.loop else None
    report = offline_report(scenario, loop)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_table(report))
    if args.plots:
        from common.control.gains import ControllerKind
        from common.plots import write_paper_figures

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
    args = build_parser().parse_args(argv)
    handlers = {"offline": _run_offline, "gains": _run_gains}
    try:
        return handlers[args.command](args)
    except TandemError as exc:
        print(f"tandem {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
