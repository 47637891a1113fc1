"""Shared fixtures: the paper's model and scenario, and a seeded RNG that prints its seed."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

# The cameras render offscreen: MuJoCo takes its OpenGL platform when first imported, and a
# test module may import it before simhost does (simhost/__init__.py)
os.environ.setdefault("MUJOCO_GL", "egl")

from common.control.gains import PreviewWeights
from common.control.lipm import CartTableModel
from common.scenario import Scenario, load_scenario
from common.scenario.load import gait_timing
from common.scenario.schema import GaitSettings

ROOT = Path(__file__).resolve().parent.parent
PAPER_SCENARIO = ROOT / "scenarios" / "paper.toml"
PAPER_FOOTSTEPS = [
    (0.08, 0.03),
    (0.16, -0.03),
    (0.24, 0.03),
    (0.32, -0.03),
    (0.40, 0.03),
    (0.48, -0.03),
]
"""The ZMP reference of section 4.3 after the standing point (0, 0)."""
DEFAULT_TIMING = gait_timing(GaitSettings())
"""A walk's timing with `[gait]`'s defaults (the paper's: 0.8 s steps, 25 % double support)."""


@pytest.fixture
def nao_model() -> CartTableModel:
    """The paper's cart-table: Ts = 10 ms, NAO walking CoM height 0.26 m."""
    return CartTableModel(ts_s=0.01, com_height_m=0.26)


@pytest.fixture
def weights() -> PreviewWeights:
    """Kajita et al. (2003) weights: Qe = 1, Qx = 0, R = 1e-6."""
    return PreviewWeights(qe=1.0, qx=0.0, r=1e-6)


@pytest.fixture
def paper() -> Scenario:
    return load_scenario(PAPER_SCENARIO)


@pytest.fixture
def rng(request: pytest.FixtureRequest) -> np.random.Generator:
    """A generator whose seed is printed (shown by pytest when the test fails)."""
    seed = int(os.environ.get("TANDEM_TEST_SEED", "20240530"))
    print(f"{request.node.nodeid}: TANDEM_TEST_SEED={seed}")
    return np.random.default_rng(seed)
