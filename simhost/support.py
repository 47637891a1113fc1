"""The support polygon's convex hull and margin, from common.control.support (the robot side
needs them too)."""

from common.control.support import convex_hull, margin_inside

__all__ = ["convex_hull", "margin_inside"]
