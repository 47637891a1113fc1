"""How the run looks in the viewer: each robot's colour, the scene's, and every plotted series'
name and colour, written once for every process that logs them.

The robots' colours are the paper's (Wen, Shi & Li 2024, Fig. 10: "the blue NAO robot acts as the
leader, while the grey NAO robot is the follower"). In the plots a measured series takes its
robot's colour and its reference is orange; an x component is red and a y component green, as
the 3D axes are drawn.
"""

from __future__ import annotations

from dataclasses import dataclass

Rgb = tuple[int, int, int]
Rgba = tuple[int, int, int, int]

ROBOT_COLOURS: dict[str, Rgb] = {"leader": (52, 120, 214), "follower": (168, 170, 174)}
STRETCHER_COLOUR: Rgb = (196, 138, 66)
STAND_COLOUR: Rgb = (110, 92, 70)
FLOOR_COLOUR: Rgb = (58, 61, 66)
REFERENCE_COLOUR: Rgb = (245, 166, 35)
COM_COLOUR: Rgb = (250, 226, 80)
AXIS_COLOURS: dict[str, Rgb] = {"x": (231, 76, 60), "y": (46, 204, 113)}
LINK_COLOURS: dict[str, Rgb] = {
    "leader_to_follower": ROBOT_COLOURS["leader"],
    "follower_to_leader": ROBOT_COLOURS["follower"],
}


def lighter(colour: Rgb, share: float = 0.45) -> Rgb:
    """A colour moved `share` of the way to white (planned things, outlines)."""
    r, g, b = (round(c + (255 - c) * share) for c in colour)
    return (r, g, b)


BODY_ALPHA = 200  # the bodies a little see-through: the ZMP and support under a sole show


def body_colour(body_name: str) -> Rgba:
    """The colour of one of the world's bodies, by its name's prefix (a robot's links, the
    stretcher and its handles, the stands)."""
    colour = STAND_COLOUR
    for role, own in ROBOT_COLOURS.items():
        if body_name.startswith(f"{role}_"):
            colour = own
    if body_name.startswith("stretcher"):
        colour = STRETCHER_COLOUR
    return (*colour, BODY_ALPHA)


@dataclass(frozen=True)
class SeriesStyle:
    """A plotted series' legend name, colour and line width (px; a measured series drawn
    wider than its reference shows on both sides of it)."""

    name: str
    colour: Rgb
    width: float = 1.5


def robot_series(role: str) -> dict[str, SeriesStyle]:
    """A robot's own series (entity path → style): its ZMP (mm, own frame), measured against
    the reference of its tick, the error of each axis, and its CoM estimate."""
    own = ROBOT_COLOURS[role]
    styles: dict[str, SeriesStyle] = {}
    for axis in "xy":
        styles[f"{role}/zmp/{axis}/measured"] = SeriesStyle(f"measured {axis}", own, 3.0)
        styles[f"{role}/zmp/{axis}/reference"] = SeriesStyle(f"reference {axis}", REFERENCE_COLOUR)
        styles[f"{role}/zmp/error/{axis}"] = SeriesStyle(f"error {axis}", AXIS_COLOURS[axis])
        styles[f"{role}/com/{axis}/estimate"] = SeriesStyle(f"estimate {axis}", own, 3.0)
    peer = "leader" if role == "follower" else "follower"
    link = f"{peer}_to_{role}"
    styles[f"network/{link}/latency_ms"] = SeriesStyle(link, LINK_COLOURS[link])
    styles[f"network/{link}/lost"] = SeriesStyle(link, LINK_COLOURS[link])
    styles[f"network/{link}/age_ms"] = SeriesStyle(link, LINK_COLOURS[link])
    if role == "follower":
        styles["network/follower/prediction_horizon_ms"] = SeriesStyle("horizon", own)
    return styles


def world_series(physical: bool) -> dict[str, SeriesStyle]:
    """The world's series: each robot's true CoM (mm, own frame), the pair's errors (Figs.
    29–31: displacement mm, velocity mm/s, acceleration m/s²) and, in physics, the bodies' and
    the stretcher's tilt (deg) and the stretcher's internal force (N)."""
    styles: dict[str, SeriesStyle] = {}
    for role in ROBOT_COLOURS:
        for axis in "xy":
            styles[f"{role}/com/{axis}/true"] = SeriesStyle(f"true {axis}", REFERENCE_COLOUR)
        if physical:
            styles[f"{role}/tilt_deg"] = SeriesStyle(role, ROBOT_COLOURS[role])
    for quantity in ("displacement", "velocity", "acceleration"):
        for axis in "xy":
            styles[f"pair/{quantity}_error/{axis}"] = SeriesStyle(axis, AXIS_COLOURS[axis])
    if physical:
        styles["stretcher/tilt_deg"] = SeriesStyle("stretcher", STRETCHER_COLOUR)
        styles["stretcher/internal_force_n"] = SeriesStyle("along the poles", STRETCHER_COLOUR)
    return styles
