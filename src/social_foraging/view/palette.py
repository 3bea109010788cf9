"""The team's colours, shared by every drawing of it (the scene, the world's markers, the video).

Plain constants, so world_sim imports them without the rest of the view.
"""

from __future__ import annotations

from social_foraging.world.entity_view import CARRIED, CLUSTERED, SINGLE

RGBA = tuple[float, float, float, float]

# Matplotlib's tab10 hues, so the analysis's role plots (tab:blue, tab:orange) agree with the scene.
ROLE_COLORS: dict[str, RGBA] = {"picker": (0.12, 0.47, 0.71, 1.0), "sweeper": (1.0, 0.50, 0.05, 1.0)}
NO_ROLE_COLOR: RGBA = (0.62, 0.62, 0.62, 1.0)          # before a robot's first role choice
STOPPED_COLOR: RGBA = (0.30, 0.30, 0.30, 1.0)          # a robot the world stopped (silent, crashed)
ENTITY_COLORS: dict[int, RGBA] = {SINGLE: (0.17, 0.63, 0.17, 1.0), CLUSTERED: (0.84, 0.15, 0.16, 1.0),
                                  CARRIED: (0.58, 0.40, 0.74, 1.0)}
AFFILIATION_COLORS: dict[str, RGBA] = {"blue": (0.2, 0.4, 1.0, 1.0), "red": (1.0, 0.25, 0.2, 1.0),
                                       "yellow": (1.0, 0.85, 0.1, 1.0), "green": (0.2, 0.8, 0.3, 1.0)}
FIELD_COLOR: RGBA = (0.55, 0.55, 0.55, 1.0)
HOME_COLOR: RGBA = (0.9, 0.9, 0.6, 0.45)
PARKING_COLOR: RGBA = (0.55, 0.55, 0.55, 0.6)
TEXT_COLOR: RGBA = (0.95, 0.95, 0.95, 1.0)
BACKGROUND: RGBA = (0.12, 0.12, 0.14, 1.0)             # Foxglove's dark 3D panel; the video's too
