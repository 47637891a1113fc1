"""How the run's recording is laid out in the viewer: the 3D world beside the ZMP of both
robots (X and Y), the pair's errors and the network (issue 5's views)."""

from __future__ import annotations

from typing import Any

ROBOTS = ("leader", "follower")


def run_blueprint(cameras: bool = False) -> Any:
    """The blueprint the world sends into the run's recording (a viewer opening any part of
    the run gets it; the processes' entity paths are in docs/physics.md, Rerun); with
    `cameras`, each robot's camera (`/camera/<robot>`) under the 3D world."""
    import rerun.blueprint as rrb

    def zmp(axis: str) -> Any:
        return rrb.TimeSeriesView(
            name=f"ZMP {axis.upper()} (own frames)",
            contents=[
                f"/{r}/zmp/{kind}/{axis}" for r in ROBOTS for kind in ("measured", "reference")
            ],
        )

    world: Any = rrb.Spatial3DView(name="world", origin="/world")
    if cameras:
        views = [rrb.Spatial2DView(name=f"{r} camera", origin=f"/camera/{r}") for r in ROBOTS]
        world = rrb.Vertical(world, rrb.Horizontal(*views), row_shares=[2, 1])
    return rrb.Blueprint(
        rrb.Horizontal(
            world,
            rrb.Vertical(
                zmp("x"),
                zmp("y"),
                rrb.TimeSeriesView(
                    name="ZMP errors", contents=[f"/{r}/zmp/error/**" for r in ROBOTS]
                ),
                rrb.TimeSeriesView(name="pair displacement error", origin="/pair"),
                rrb.TimeSeriesView(name="network: age of the peer's state", origin="/network"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )
