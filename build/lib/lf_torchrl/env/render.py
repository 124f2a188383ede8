"""Headless frames of one game: discs rasterised with numpy, no display or GL needed."""

from __future__ import annotations

import numpy as np

LEADER = (128, 0, 160)  # purple
PREY = (40, 170, 60)  # green
FOLLOWER_SEES = (215, 40, 40)  # red
FOLLOWER_BLIND = (20, 20, 20)  # black
OBSTACLE = (120, 120, 120)
VIEW = (235, 170, 170)
FIELD = (200, 200, 200)
CAMERA = 1.3  # the frame shows [-CAMERA, CAMERA]^2


def draw_frame(
    leader: np.ndarray,
    followers: np.ndarray,
    follower_sees: np.ndarray,
    prey: np.ndarray,
    obstacles: np.ndarray,
    sizes: np.ndarray,
    view_radius: float,
    bound: float,
    size: int = 400,
) -> np.ndarray:
    """RGB uint8 [size, size, 3]: field bound, follower view circles, obstacles, followers, leader, prey."""
    frame = np.full((size, size, 3), 255, dtype=np.uint8)
    axis = (np.arange(size) + 0.5) / size * 2 * CAMERA - CAMERA
    x, y = np.meshgrid(axis, axis[::-1])  # image row 0 is the top (+y)
    px = 2 * CAMERA / size

    def ring(center: np.ndarray, radius: float, color: tuple[int, int, int], width: float = 1.5) -> None:
        d = np.hypot(x - center[0], y - center[1])
        frame[np.abs(d - radius) < width * px / 2] = color

    def disc(center: np.ndarray, radius: float, color: tuple[int, int, int]) -> None:
        frame[np.hypot(x - center[0], y - center[1]) < max(radius, px)] = color

    edge = (np.abs(np.abs(x) - bound) < px / 2) & (np.abs(y) <= bound) | (np.abs(np.abs(y) - bound) < px / 2) & (
        np.abs(x) <= bound
    )
    frame[edge] = FIELD
    n = len(followers)
    for f in followers:
        ring(f, view_radius, VIEW)
    for o, r in zip(obstacles, sizes[n + 2 :], strict=True):
        disc(o, r, OBSTACLE)
    for f, sees, r in zip(followers, follower_sees, sizes[1 : n + 1], strict=True):
        disc(f, r, FOLLOWER_SEES if sees else FOLLOWER_BLIND)
    disc(leader, sizes[0], LEADER)
    disc(prey, sizes[n + 1], PREY)
    return frame
