"""The swing between footholds at different heights (terrain_swing_pose): lift above the
higher foothold, move, descend; it reaches both footholds exactly."""

from __future__ import annotations

import numpy as np
import pytest

from cp_walking.core.control.swing import (
    DESCENT_START,
    LIFT_END,
    MOVE_END,
    MOVE_START,
    terrain_swing_pose,
)


@pytest.mark.parametrize("az, bz", [(0.0, 0.3), (0.3, 0.0), (0.1, 0.1)])
def test_terrain_swing_shape(az: float, bz: float) -> None:
    a, b, h = (0.0, -0.1, az, 0.0), (0.6, -0.1, bz, 0.2), 0.05
    assert terrain_swing_pose(*a[:3], a[3], *b[:3], b[3], 0.0, h) == pytest.approx(a)
    assert terrain_swing_pose(*a[:3], a[3], *b[:3], b[3], 1.0, h) == pytest.approx(b)
    top = max(az, bz) + h
    for s in np.linspace(0.0, 1.0, 201):
        x, y, z, yaw = terrain_swing_pose(*a[:3], a[3], *b[:3], b[3], float(s), h)
        assert min(az, bz) - 1e-12 <= z <= top + 1e-12
        if LIFT_END <= s <= DESCENT_START:
            assert z == top  # over the edge between the footholds at full height
        if s <= MOVE_START:
            assert (x, yaw) == (0.0, 0.0)
        if s >= MOVE_END:
            assert x == pytest.approx(0.6) and yaw == pytest.approx(0.2)
