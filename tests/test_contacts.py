"""The world's contacts against Coulomb's law: a loaded box on the floor, with the world's own
contact settings (simhost/physics/model.py contact_physics), holds below its friction limit and
slides at (F − μ m g)/m above it."""

from __future__ import annotations

import pytest

mujoco = pytest.importorskip("mujoco")

from simhost.floor import MUJOCO_GRAVITY_MPS2  # noqa: E402
from simhost.physics.model import TIMESTEP_S, contact_physics  # noqa: E402

MASS_KG = 2.5  # about what one NAO sole carries in double support
FRICTION = 1.0


def _pushed_box(share_of_limit: float, seconds: float) -> float:
    """How far (m) a box standing on the floor moves under a horizontal force of
    `share_of_limit` × μ m g held for `seconds`, after settling."""
    xml = f"""<mujoco>{contact_physics((0.0, 0.0, -MUJOCO_GRAVITY_MPS2), FRICTION)}
  <worldbody><geom type="plane" size="1 1 0.1"/>
    <body pos="0 0 0.0101"><freejoint/>
      <geom type="box" size="0.08 0.045 0.01" mass="{MASS_KG}"/></body>
  </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for _ in range(round(0.5 / TIMESTEP_S)):
        mujoco.mj_step(model, data)
    start = float(data.qpos[0])
    data.xfrc_applied[1, 0] = share_of_limit * FRICTION * MASS_KG * MUJOCO_GRAVITY_MPS2
    for _ in range(round(seconds / TIMESTEP_S)):
        mujoco.mj_step(model, data)
    return float(data.qpos[0]) - start


@pytest.mark.parametrize("share", [0.1, 0.3, 0.6])
def test_a_sole_loaded_below_its_friction_limit_holds(share: float) -> None:
    """Coulomb: no motion below μN. MuJoCo's soft friction lets it creep at a speed
    proportional to the force; the world keeps that under 0.06 mm over 1 s at 0.6 μN (at
    MuJoCo's default impedance ratio of 1 it is 0.31 mm)."""
    assert abs(_pushed_box(share, 1.0)) < 0.1e-3 * share


def test_a_sole_pushed_beyond_its_friction_limit_slides_as_coulomb_says() -> None:
    """At 1.2 μN the box accelerates at 0.2 g: ½·0.2·g·t² over 0.2 s, within 2 %."""
    expected = 0.5 * 0.2 * MUJOCO_GRAVITY_MPS2 * 0.2**2
    assert _pushed_box(1.2, 0.2) == pytest.approx(expected, rel=0.02)
