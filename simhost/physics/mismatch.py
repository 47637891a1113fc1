"""The world's bodies against the robots' own models: what `[world.<role>]` makes the world's
body differ in (its mass, its CoM's height and offset) while each robot keeps NAO's nominal
model (common/robot/model.py)."""

from __future__ import annotations

import mujoco
import numpy as np

from common.plant import NAO_MASS_KG
from common.scenario import Scenario
from simhost.world import ROLES


def apply_body_mismatch(model: mujoco.MjModel, scenario: Scenario) -> None:
    """`[world.<role>] mass_kg`: the body is that heavy (every link scaled, the CoM where
    it was) while the robot's own model keeps NAO's mass. `com_height_m`: the body's true
    CoM height when the robot puts its modelled CoM at the model's (`[model]
    com_height_m`): the whole body's CoM sits the difference higher (lower, < 0) than the
    robot's link table puts it — the torso's and the head's CoMs moved up by
    raise · M / (m_torso + m_head). `zmp_offset_m` (x, y, the robot's frame): the whole
    body's CoM sits that far from where the link table puts it, so that standing its ZMP
    does (the torso's and head's CoMs moved)."""
    m = model
    for role in ROLES:
        body = scenario.body_of(role)
        scale = body.mass_kg / NAO_MASS_KG
        ids = [b for b in range(m.nbody) if m.body(b).name.startswith(f"{role}_")]
        if abs(scale - 1.0) > 1e-9:
            m.body_mass[ids] *= scale
            m.body_inertia[ids] *= scale
        height = body.com_height_m
        raise_m = 0.0 if height is None else height - scenario.model.com_height_m
        shift = np.array([*body.zmp_offset_m, raise_m])
        if np.any(shift != 0.0):
            upper = [m.body(f"{role}_{name}").id for name in ("torso", "head")]
            share = m.body_mass[ids].sum() / m.body_mass[upper].sum()
            m.body_ipos[upper] += shift * share
    mujoco.mj_setConst(m, mujoco.MjData(m))
