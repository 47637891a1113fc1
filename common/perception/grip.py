"""What the robots look for: each stretcher handle carries a grip sleeve of one saturated
colour that nothing else in the scene wears, a capsule around the pole. simhost builds its
handles' grips from these facts; the colour detector looks for them."""

from __future__ import annotations

GRIP_RGB = (1.0, 0.42, 0.0)  # safety orange
GRIP_RADIUS_M = 0.022  # a foam sleeve, well proud of the pole (0.012) that runs through it
GRIP_HALF_LENGTH_M = 0.04  # along the pole, either side of the handle's centre

POLE_RADIUS_M = 0.012  # the stretcher's poles (simhost/physics/model.py)
POLE_OVERHANG_M = 0.135  # the pole runs on this far past a grip's outer end (the paper task's)

HANDLE_CLASS = "handle"
CLASS_NAMES = (HANDLE_CLASS,)  # the data set's and the detectors' classes, by id
