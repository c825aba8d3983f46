"""Which way a TOF frame looks: the sensor axis its points lie along.

Sensor frames come in three conventions: the optical axes (PCL, OpenCV: z forward,
y down), the OpenGL camera's (looking along -z, y up) and ROS's body axes (REP 103:
x forward, y left, z up), which many drivers publish their clouds in.
"""

from __future__ import annotations

import numpy as np

#: The level sensor's up in each convention, by the signed axis the view runs along.
LEVEL_UP = {
    (2, 1.0): np.array([0.0, -1.0, 0.0]),  # optical: z forward, y down
    (2, -1.0): np.array([0.0, 1.0, 0.0]),  # OpenGL: looking along -z, y up
    (0, 1.0): np.array([0.0, 0.0, 1.0]),  # ROS body: x forward, z up
}
CONVENTION = {(2, 1.0): "optical", (2, -1.0): "OpenGL", (0, 1.0): "ROS body"}


def forward_axis(points: np.ndarray) -> tuple[int, float]:
    """Return (axis index, sign) of the sensor axis nearest the points' median view
    direction (``points`` in the sensor frame, the sensor at the origin). A view along
    no axis of a known convention (-x, +-y) is taken as z, its sign the median z's."""
    d = points / np.maximum(np.linalg.norm(points, axis=1, keepdims=True), 1e-12)
    v = np.median(d, axis=0)
    k = int(np.argmax(np.abs(v)))
    sign = 1.0 if v[k] >= 0 else -1.0
    if (k, sign) in LEVEL_UP:
        return k, sign
    return 2, (1.0 if np.median(points[:, 2]) >= 0 else -1.0)
