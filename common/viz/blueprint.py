"""How the run's recording is laid out in the viewer: the 3D world over the event log on the
left; on the right a tab per topic — each robot's ZMP, both robots' CoM, the pair's errors (the
paper's Figs. 29–31), the stretcher (physics), the network. Every plot runs on `sim_time` (s), its
x axis linked to the others', its unit in its title. The world sends it (simhost/scene.py);
the entity paths are in docs/physics.md, Rerun."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

ROBOTS = ("leader", "follower")
LINKS = ("leader_to_follower", "follower_to_leader")
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class RunLayout:
    """What the layout depends on: the run (its name), whether the world is physical (the
    stretcher's tab), and the 3D camera (true frame, m) that frames both robots' walks."""

    run: str
    physical: bool
    eye_m: Vec3
    target_m: Vec3
    cameras: bool = False  # the robots' camera frames (`/camera/<robot>`) under the 3D world


def camera_for(points_xy: Any, height_m: float = 0.3) -> tuple[Vec3, Vec3]:
    """An eye and a target that frame everything in `points_xy` (n, 2; both robots' feet over
    the walk): looking across the walk from the right of the leader, from above."""
    import numpy as np

    points = np.asarray(points_xy, dtype=float)
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    span = float(max(high[0] - low[0], high[1] - low[1], 0.5))
    target = (float(centre[0]), float(centre[1]), height_m * 0.6)
    eye = (float(centre[0] - 0.1 * span), float(centre[1] - 0.95 * span), 0.5 * span)
    return eye, target


def events_view() -> Any:
    """The event log: sim time, level and the line (which names its process)."""
    import rerun.blueprint as rrb
    from rerun.blueprint.encodings import TextLogColumn, TimelineColumn

    columns = rrb.TextLogColumns(
        timeline_columns=[TimelineColumn("sim_time"), TimelineColumn("tick", visible=False)],
        text_log_columns=[
            TextLogColumn("EntityPath", visible=False),
            TextLogColumn("LogLevel"),
            TextLogColumn("Body"),
        ],
    )
    return rrb.TextLogView(name="events", origin="/events", columns=columns)


Plot = tuple[str, list[str]]  # a plot's title (its unit in it) and the entities it draws


def plot_tabs(physical: bool) -> list[tuple[str, list[Plot]]]:
    """The plots' tabs, in order: each tab's name and plots (at most four a tab, tall enough
    for their axes' labels)."""

    def zmp(role: str) -> list[Plot]:
        return [
            (f"{role}: ZMP x, measured and reference (mm, own frame)", [f"/{role}/zmp/x/**"]),
            (f"{role}: ZMP y, measured and reference (mm, own frame)", [f"/{role}/zmp/y/**"]),
            (f"{role}: ZMP error, measured − reference (mm)", [f"/{role}/zmp/error/**"]),
        ]

    com = [
        (f"{role}: CoM {axis}, estimate and true (mm, own frame)", [f"/{role}/com/{axis}/**"])
        for role in ROBOTS
        for axis in "xy"
    ]
    pair = [
        ("pair: CoM displacement error (mm; Fig. 29)", ["/pair/displacement_error/**"]),
        ("pair: CoM velocity error (mm/s; Fig. 30)", ["/pair/velocity_error/**"]),
        ("pair: CoM acceleration error (m/s²; Fig. 31)", ["/pair/acceleration_error/**"]),
    ]
    stretcher = [
        (
            "stretcher and torsos: tilt from the vertical (deg)",
            ["/stretcher/tilt_deg", *(f"/{r}/tilt_deg" for r in ROBOTS)],
        ),
        (
            "stretcher: internal force along the poles (N, > 0 compression)",
            ["/stretcher/internal_force_n"],
        ),
    ]
    network = [
        (
            "network: latency of each state received (ms, sim time)",
            [f"/network/{link}/latency_ms" for link in LINKS],
        ),
        (
            "network: states lost, injected or never received (count)",
            [f"/network/{link}/lost" for link in LINKS],
        ),
        (
            "follower: prediction horizon, its tick − the leader sample's (ms)",
            ["/network/follower/prediction_horizon_ms"],
        ),
    ]
    tabs = [("ZMP leader", zmp("leader")), ("ZMP follower", zmp("follower")), ("CoM", com)]
    tabs.append(("pair errors", pair))
    if physical:
        tabs.append(("stretcher", stretcher))
    return [*tabs, ("network", network)]


def run_blueprint(layout: RunLayout) -> Any:
    """The blueprint the world sends into the run's recording (a viewer opening any part of
    the run gets it)."""
    import rerun.blueprint as rrb
    from rerun.blueprint.components import LinkAxis

    linked = rrb.TimeAxis(link=LinkAxis.LinkToGlobal)
    legend = rrb.PlotLegend(corner=rrb.Corner2D.LeftTop)
    tabs = [
        rrb.Vertical(
            *(
                rrb.TimeSeriesView(name=title, contents=contents, axis_x=linked, plot_legend=legend)
                for title, contents in plots
            ),
            name=name,
        )
        for name, plots in plot_tabs(layout.physical)
    ]
    world = rrb.Spatial3DView(
        name="world (blue leader, grey follower)",
        origin="/",
        contents=["/world/**"],
        eye_controls=rrb.EyeControls3D(
            position=layout.eye_m, look_target=layout.target_m, eye_up=(0.0, 0.0, 1.0)
        ),
    )
    if layout.cameras:
        views = [rrb.Spatial2DView(name=f"{r} camera", origin=f"/camera/{r}") for r in ROBOTS]
        left = rrb.Vertical(world, rrb.Horizontal(*views), events_view(), row_shares=[4, 2, 1])
    else:
        left = rrb.Vertical(world, events_view(), row_shares=[4, 1])
    return rrb.Blueprint(
        rrb.Horizontal(
            left,
            rrb.Tabs(*tabs, name="plots"),
            column_shares=[3, 2],
            name=f"tandem {layout.run}",
        ),
        rrb.TimePanel(timeline="sim_time", state="collapsed"),
        collapse_panels=True,
    )
