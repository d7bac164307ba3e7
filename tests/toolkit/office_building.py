"""A tiny two-room office floor shared by the building tests (hand-checkable pixel coordinates)."""

import math

import numpy as np

SQ2 = math.sqrt(2)
ROWS, COLS = 12, 42
STAIRS, ELEVATOR = (2, 2), (2, 39)  # the west and the east end of the corridor
ROOM_A, ROOM_B = (7, 8), (7, 34)


def office():
    """A corridor (rows 1-3, cols 1-40) with room A (rows 5-10, cols 5-12, door at (4, 8))
    and room B (rows 5-10, cols 30-37, door at (4, 34))."""
    free = np.zeros((ROWS, COLS), dtype=bool)
    free[1:4, 1:41] = True
    free[5:11, 5:13] = True
    free[5:11, 30:38] = True
    free[4, 8] = free[4, 34] = True
    return free


def xy(r, c):
    """Map point of pixel (r, c) of a floorplan_from_array plan with pixel_size 1 (y up)."""
    return (c + 0.5, ROWS - r - 0.5)
