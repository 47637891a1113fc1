"""Per-tick samples of a recording sent as columns (`send_columns`): one call per entity and
batch, on both timelines (`tick`, a sequence; `sim_time`, a duration in s). The file a process
saves at its end and the live stream to a viewer both go through here.

A sample is a tuple, its kind first:

- ("scalar", path, tick, value)
- ("pose", path, tick, translation (3,), quaternion xyzw (4,) or None)
- ("points", path, tick, positions (n, 3))
- ("strips", path, tick, [strip (m, 3), …])
- ("text", path, tick, message, level): a line of the text log
- ("static", path, None, kind, fields): `build(kind, fields)`, logged static
- ("logged", path, tick, kind, fields): `build(kind, fields)`, logged at the tick (a camera
  frame: an EncodedImage's JPEG bytes, its detections' boxes and points)

An archetype travels to another process as its kind and fields, never pickled: pickling loses
the non-null flags of its arrow types, and the viewer then refuses it.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

Sample = tuple[Any, ...]


def indexes(ticks: Any, ts_s: float) -> list[Any]:
    """The two timelines of a column of ticks."""
    import rerun as rr

    ticks = np.asarray(ticks, dtype=np.int64)
    return [
        rr.TimeColumn("tick", sequence=ticks),
        rr.TimeColumn("sim_time", duration=ticks * ts_s),
    ]


def send_scalars(stream: Any, path: str, ticks: Any, values: Any, ts_s: float) -> None:
    import rerun as rr

    rr.send_columns(
        path,
        indexes=indexes(ticks, ts_s),
        columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)),
        recording=stream,
    )


def send_poses(
    stream: Any, path: str, ticks: Any, translations: Any, quaternions_xyzw: Any, ts_s: float
) -> None:
    """Transform3D columns (quaternions None: translations only)."""
    import rerun as rr

    translations = np.asarray(translations, dtype=float)
    columns = (
        rr.Transform3D.columns(translation=translations)
        if quaternions_xyzw is None
        else rr.Transform3D.columns(
            translation=translations, quaternion=np.asarray(quaternions_xyzw, dtype=float)
        )
    )
    rr.send_columns(path, indexes=indexes(ticks, ts_s), columns=columns, recording=stream)


def send_points(stream: Any, path: str, ticks: Any, positions: Sequence[Any], ts_s: float) -> None:
    """Points3D positions, a batch (n_i, 3) per tick."""
    import rerun as rr

    rows = [np.asarray(p, dtype=float).reshape(-1, 3) for p in positions]
    flat = np.concatenate(rows) if rows else np.zeros((0, 3))
    columns = rr.Points3D.columns(positions=flat).partition([len(r) for r in rows])
    rr.send_columns(path, indexes=indexes(ticks, ts_s), columns=columns, recording=stream)


def send_strips(
    stream: Any, path: str, ticks: Any, strips: Sequence[Sequence[Any]], ts_s: float
) -> None:
    """LineStrips3D, a list of strips (m, 3) per tick."""
    import rerun as rr

    flat = [np.asarray(s, dtype=float).reshape(-1, 3) for row in strips for s in row]
    columns = rr.LineStrips3D.columns(strips=flat).partition([len(row) for row in strips])
    rr.send_columns(path, indexes=indexes(ticks, ts_s), columns=columns, recording=stream)


def build(kind: str, fields: dict[str, Any]) -> Any:
    """`rr.<kind>(**fields)`; a dotted kind reaches a constructor or constant beneath (e.g.
    `Points3D.from_fields`, `ViewCoordinates.RIGHT_HAND_Z_UP`, which takes no fields)."""
    import rerun as rr

    target: Any = rr
    for name in kind.split("."):
        target = getattr(target, name)
    return target(**fields) if callable(target) else target


def send_samples(stream: Any, samples: Iterable[Sample], ts_s: float) -> None:
    """Samples of any kinds: grouped by kind and entity (each group in order), one column call
    per group; "static" and "logged" samples logged one by one."""
    import rerun as rr

    groups: dict[tuple[str, str], list[Sample]] = defaultdict(list)
    for sample in samples:
        kind, path = sample[0], sample[1]
        if kind == "static":
            stream.log(path, build(sample[3], sample[4]), static=True)
        elif kind == "logged":
            stream.set_time("tick", sequence=sample[2])
            stream.set_time("sim_time", duration=sample[2] * ts_s)
            stream.log(path, build(sample[3], sample[4]))
        else:
            groups[(kind, path)].append(sample)
    for (kind, path), group in groups.items():
        ticks = [s[2] for s in group]
        if kind == "scalar":
            send_scalars(stream, path, ticks, [s[3] for s in group], ts_s)
        elif kind == "pose":
            quaternions = None if group[0][4] is None else [s[4] for s in group]
            send_poses(stream, path, ticks, [s[3] for s in group], quaternions, ts_s)
        elif kind == "points":
            send_points(stream, path, ticks, [s[3] for s in group], ts_s)
        elif kind == "strips":
            send_strips(stream, path, ticks, [s[3] for s in group], ts_s)
        elif kind == "text":
            columns = rr.TextLog.columns(text=[s[3] for s in group], level=[s[4] for s in group])
            rr.send_columns(path, indexes=indexes(ticks, ts_s), columns=columns, recording=stream)
        else:
            raise ValueError(f"unknown sample kind {kind!r} for {path}")
