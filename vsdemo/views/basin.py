"""A basin map as an RGB picture (plain numpy): one square per start of a sweep's grid, in its outcome's colour.

``basin_picture(outcomes, counts)``: ``outcomes`` is ``SweepTable.outcome``
(row order of ``vsdemo.sweep.plan_sweep``: the first axis varying slowest),
``counts`` the one or two axis counts. Cell (i, j) is value i of the first
axis (left to right) and value j of the second (bottom to top), as
``draw_basin`` draws it; the colours are ``vsdemo.sweep.OUTCOMES``' (the
status words' colours).

The same picture stands in the 3D scene as a board a student clicks
(``board_pose``, ``cell_at_ray``): the board's frame has the axes viser
draws an image node with (OpenCV's image axes): x along the picture's rows
(left to right), y down the picture, z away from the viewer, the picture
centred on its origin.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..sweep import OUTCOMES

#: the picture's largest side (px) before rounding to whole cells
PICTURE_SIZE = 400
#: a one-axis map's height (px)
BAND_HEIGHT = 48


def hex_rgb(colour: str) -> tuple[int, int, int]:
    """``"#2e7d32"`` -> (46, 125, 50)."""
    colour = colour.lstrip("#")
    return tuple(int(colour[i:i + 2], 16) for i in (0, 2, 4))  # type: ignore[return-value]


def row_of_cell(counts: Sequence[int], i: int, j: int = 0) -> int:
    """The table row of cell (i, j) (the first axis slowest)."""
    return i * counts[1] + j if len(counts) == 2 else i


def cell_grid(outcomes: np.ndarray, counts: Sequence[int]) -> np.ndarray:
    """(rows of the picture, columns) outcome codes (index in ``OUTCOMES``), top row = last value of axis 2."""
    names = list(OUTCOMES)
    codes = np.array([names.index(str(o)) for o in outcomes], dtype=int)
    if len(counts) == 2:
        return codes.reshape(counts[0], counts[1]).T[::-1]
    return codes.reshape(1, counts[0])


def cell_size(counts: Sequence[int]) -> tuple[int, int]:
    """(width, height) of one cell in px."""
    width = max(2, PICTURE_SIZE // max(1, counts[0]))
    height = max(2, PICTURE_SIZE // max(1, counts[1])) if len(counts) == 2 else BAND_HEIGHT
    return width, height


def basin_picture(outcomes: np.ndarray, counts: Sequence[int],
                  marks: Sequence[tuple[int, int]] = ()) -> np.ndarray:
    """(H, W, 3) uint8: the grid of outcomes, each cell a square of its colour; each cell of ``marks``
    ((i, j)) framed in black and white."""
    palette = np.array([hex_rgb(colour) for _, colour in OUTCOMES.values()], dtype=np.uint8)
    grid = cell_grid(outcomes, counts)
    w, h = cell_size(counts)
    picture = np.repeat(np.repeat(palette[grid], h, axis=0), w, axis=1)
    rows = grid.shape[0]
    for i, j in marks:
        if not (0 <= i < grid.shape[1] and 0 <= j < rows):
            continue
        top, left = (rows - 1 - j) * h, i * w
        frame = picture[top:top + h, left:left + w]
        frame[[0, -1], :] = 0
        frame[:, [0, -1]] = 0
        if h > 4 and w > 4:
            frame[[1, -2], 1:-1] = 255
            frame[1:-1, [1, -2]] = 255
    return np.ascontiguousarray(picture)


#: the board's distance from the eye, as a fraction of the distance to the point looked at
BOARD_DISTANCE = 0.5
#: the board's largest share of the view's height and width
BOARD_HEIGHT, BOARD_WIDTH = 0.4, 0.8


def board_pose(picture_shape: Sequence[int], position: Sequence[float], look_at: Sequence[float],
               up: Sequence[float], fov: float, aspect: float) -> tuple[np.ndarray, tuple[float, float]]:
    """(4x4 world pose, (width, height) in m) of the board that shows a picture of ``picture_shape``
    (H, W, ...) in the bottom right of a 3D view (its eye ``position``, the point ``look_at``, its screen's
    ``up``, vertical ``fov`` in rad, width / height ``aspect``): at ``BOARD_DISTANCE`` of the way to
    ``look_at``, facing the eye (z away from it, y down the screen, x to its right), at most ``BOARD_HEIGHT``
    of the view's height and ``BOARD_WIDTH`` of its width.

    >>> pose, size = board_pose((100, 100, 3), (0.0, 0.0, -2.0), (0.0, 0.0, 0.0), (0.0, -1.0, 0.0), np.pi / 2, 1.0)
    >>> np.round(pose, 3) + 0.0, np.round(size, 3)
    (array([[ 1.  ,  0.  ,  0.  ,  0.56],
           [ 0.  ,  1.  ,  0.  ,  0.56],
           [ 0.  ,  0.  ,  1.  , -1.  ],
           [ 0.  ,  0.  ,  0.  ,  1.  ]]), array([0.8, 0.8]))
    """
    position, look_at = np.asarray(position, dtype=float), np.asarray(look_at, dtype=float)
    forward = look_at - position
    distance = float(np.linalg.norm(forward))
    forward /= distance
    screen_up = np.asarray(up, dtype=float) - np.dot(up, forward) * forward
    screen_up /= np.linalg.norm(screen_up)
    right = np.cross(forward, screen_up)
    along = BOARD_DISTANCE * distance
    half_height = along * np.tan(0.5 * fov)
    half_width = half_height * aspect
    rows, columns = picture_shape[:2]
    scale = min(2 * BOARD_HEIGHT * half_height / rows, 2 * BOARD_WIDTH * half_width / columns)
    width, height = columns * scale, rows * scale
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([right, -screen_up, forward])
    pose[:3, 3] = (position + along * forward + (half_width - 0.55 * width) * right
                   - (half_height - 0.55 * height) * screen_up)
    return pose, (float(width), float(height))


def cell_at_ray(ray_origin: Sequence[float], ray_direction: Sequence[float], wMb: np.ndarray,
                size: tuple[float, float], counts: Sequence[int]) -> tuple[int, int] | None:
    """The cell (i, j) of a map of ``counts`` drawn on the board at ``wMb`` (``size``: width, height in m)
    where a click's ray (world frame) meets it, or None when the ray misses the board.

    >>> cell_at_ray((0.25, -0.15, -1.0), (0.0, 0.0, 1.0), np.eye(4), (1.0, 1.0), [4, 5])
    (3, 3)
    """
    R, t = wMb[:3, :3], wMb[:3, 3]
    origin = R.T @ (np.asarray(ray_origin, dtype=float) - t)
    direction = R.T @ np.asarray(ray_direction, dtype=float)
    if abs(direction[2]) < 1e-12:
        return None
    along = -origin[2] / direction[2]
    if along < 0:
        return None
    x, y = (origin + along * direction)[:2]
    width, height = size
    u, v = x / width + 0.5, y / height + 0.5  # 0..1 across the picture, and down it
    if not (0.0 <= u <= 1.0 and 0.0 <= v <= 1.0):
        return None
    columns = counts[0]
    rows = counts[1] if len(counts) == 2 else 1
    i = min(int(u * columns), columns - 1)
    row = min(int(v * rows), rows - 1)
    return i, rows - 1 - row
