"""``render_mode="rgb_array"``: the field drawn as an image (numpy only, so rendering costs no plotting library)."""

from __future__ import annotations

import numpy as np

from social_foraging.core.scenario import Scenario

PIXELS_PER_M = 20
BACKGROUND = (245, 245, 240)
HOME = (200, 220, 255)
ENTITY_COLOURS = ((40, 160, 60), (240, 140, 20), (150, 60, 180), (180, 180, 180))   # by entity state
ROBOT_COLOURS = {"P2": (30, 80, 200), "S_P1": (200, 40, 40)}
OTHER_ROBOT = (60, 60, 60)


def _disc(image: np.ndarray, scenario: Scenario, x: float, y: float, radius_m: float, colour) -> None:
    """Fill a disc given in map coordinates (y up) into the image (row 0 at the top)."""
    height, width, _ = image.shape
    cx = (x + scenario.field.width / 2.0) * PIXELS_PER_M
    cy = (scenario.field.height / 2.0 - y) * PIXELS_PER_M
    r = max(radius_m * PIXELS_PER_M, 1.5)
    x0, x1 = max(int(cx - r), 0), min(int(cx + r) + 1, width)
    y0, y1 = max(int(cy - r), 0), min(int(cy + r) + 1, height)
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    inside = (xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 <= r * r
    image[y0:y1, x0:x1][inside] = colour


def draw_field(scenario: Scenario, robots_xy: np.ndarray, entities_xy: np.ndarray,
               entity_state: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 image: the home disc, entities coloured by state (delivered ones left out), robots by type."""
    f = scenario.field
    image = np.empty((int(round(f.height * PIXELS_PER_M)), int(round(f.width * PIXELS_PER_M)), 3), dtype=np.uint8)
    image[:] = BACKGROUND
    _disc(image, scenario, f.home_x, f.home_y, f.home_radius, HOME)
    for (x, y), state in zip(entities_xy, entity_state):
        if state != 3:
            _disc(image, scenario, x, y, scenario.entities.radius * 2.0, ENTITY_COLOURS[int(state)])
    for i, (x, y) in enumerate(robots_xy):
        kind = scenario.robot_type(i)
        _disc(image, scenario, x, y, kind.radius, ROBOT_COLOURS.get(kind.name, OTHER_ROBOT))
    return image
