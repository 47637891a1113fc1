"""Sweep grids and their results file."""

from __future__ import annotations

from pathlib import Path

import pytest

from common.protocol.keys import RunKeys
from deploy.sweep import COLUMNS, Grid, SweepError, load_grid, read_results


def test_the_grid_is_the_product_of_its_axes_and_each_cell_has_its_own_key() -> None:
    grid = Grid(
        Path("s.toml"),
        delays_s=(0.0, 0.1),
        losses=(0.0, 0.1),
        bursts=(0.0, 5.0),
        followers=("naive", "predictive"),
        seeds=(1, 2, 3),
    )
    cells = grid.cells()
    assert len(cells) == 2 * 2 * 2 * 2 * 3
    assert len({c.key for c in cells}) == len(cells)
    for cell in cells:  # a key is the cell's run id: it must be a valid one
        RunKeys(cell.key)
    assert cells[-1].key == "d100ms-j0ms-l10pc-b5-predictive-improved-s3"
    burst = next(c for c in cells if c.burst == 5.0 and c.loss == 0.1)
    assert burst.link_args()[-2:] == ("--burst", "5.0")


def test_a_bad_grid_names_every_field_at_fault(tmp_path: Path) -> None:
    path = tmp_path / "grid.toml"
    path.write_text(
        "[sweep]\nscenario = 3\ndelays_s = [0.0, -1]\nfollowers = ['psychic']\n"
        "bursts = [0.5]\nseeds = []\ncolour = 'red'\n[extra]\n"
    )
    with pytest.raises(SweepError) as caught:
        load_grid(path)
    message = str(caught.value)
    for field in (
        "sweep.scenario",
        "sweep.delays_s",
        "sweep.followers",
        "sweep.bursts",
        "sweep.seeds",
        "sweep.colour: unknown field",
        "extra: unknown table",
    ):
        assert field in message, field


def test_results_keep_finished_rows_and_drop_a_half_written_last_line(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    header = ",".join(COLUMNS)
    done = "a," + ",".join(["0"] * 7) + ",ok," + ",".join([""] * (len(COLUMNS) - 9))
    failed = "b," + ",".join(["0"] * 7) + ",error," + ",".join([""] * (len(COLUMNS) - 9))
    path.write_text(f"{header}\n{done}\n{failed}\nc,0.1,0.0,0.")
    assert set(read_results(path)) == {"a"}  # errors are run again, the torn line is gone
    path.write_text("cell,other\nx,1\n")
    with pytest.raises(SweepError, match="columns differ"):
        read_results(path)
