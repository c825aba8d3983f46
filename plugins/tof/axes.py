"""Which way a TOF frame looks: the sensor axis its points lie along.

Sensor frames come in three conventions: the optical axes (PCL, OpenCV: z forward,
y down), the OpenGL camera's (looking along -z, y up) and ROS's body axes (REP 103:
x forward, y left, z up), which many drivers publish their clouds in.
"""

from __future__ import annotations

import numpy as np

#: By the signed axis the view runs along: the level sensor's up, and how a frame found
#: looking that way is described (None: the default optical axes, nothing to say).
CONVENTIONS: dict[tuple[int, float], tuple[np.ndarray, str | None]] = {
    (2, 1.0): (np.array([0.0, -1.0, 0.0]), None),  # optical: z forward, y down
    (2, -1.0): (np.array([0.0, 1.0, 0.0]), "the points lie at negative z, so the OpenGL camera axes "
                                           "(looking along -z, y up)"),
    (0, 1.0): (np.array([0.0, 0.0, 1.0]), "the points lie along +x, so ROS body axes (x forward, y left, z up)"),
}


def forward_axis(points: np.ndarray) -> tuple[int, float]:
    """Return (axis index, sign) of the sensor axis nearest the points' median view
    direction (``points`` in the sensor frame, the sensor at the origin). A view along
    no axis of a known convention (-x, +-y) is taken as z, its sign the median z's."""
    d = points / np.maximum(np.linalg.norm(points, axis=1, keepdims=True), 1e-12)
    v = np.median(d, axis=0)
    k = int(np.argmax(np.abs(v)))
    sign = 1.0 if v[k] >= 0 else -1.0
    if (k, sign) in CONVENTIONS:
        return k, sign
    return 2, (1.0 if np.median(points[:, 2]) >= 0 else -1.0)
