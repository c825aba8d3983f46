"""Pictures of TOF frames: the labelled cloud seen obliquely, up vertical."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rockcat import state_attrs

from rockcat.plugins.tof.axes import CONVENTIONS, forward_axis


def view_basis(xyz: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """Return the rows right, forward, up (unit vectors in the sensor frame) to draw a
    frame in: ``up`` (the scene's, else the level sensor's of the frame's axes
    convention, see ``axes.forward_axis``) and the view direction levelled."""
    k, sign = forward_axis(xyz)
    u = np.asarray(up if up is not None else CONVENTIONS[(k, sign)][0], float)
    u = u / np.linalg.norm(u)
    f = np.zeros(3)
    f[k] = sign
    f = f - (f @ u) * u
    f /= np.linalg.norm(f)
    return np.stack([np.cross(f, u), f, u])


def render_cloud(xyz: np.ndarray, labels: np.ndarray, out: Path, title: str = "",
                 up: np.ndarray | None = None) -> Path:
    """Write a PNG of points (n, 3, sensor frame, m) coloured by label (0 = grey pile),
    drawn with ``up`` (default: the level sensor's) vertical; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = np.isfinite(xyz).all(axis=1)
    xyz, labels = xyz[ok], labels[ok]
    rng = np.linalg.norm(xyz, axis=1)
    near = rng <= np.percentile(rng, 75) + 1.0  # the pile, not the floor far behind it
    xyz, labels = xyz[near], labels[near]
    xyz = xyz @ view_basis(xyz, up).T  # right, forward, up
    fig = plt.figure(figsize=(9, 7), dpi=100)
    ax = fig.add_subplot(projection="3d")
    pile = labels <= 0
    ax.scatter(xyz[pile, 0], xyz[pile, 1], xyz[pile, 2], s=0.4, c="0.6", depthshade=False)
    cmap = plt.get_cmap("tab10")
    for k in np.unique(labels[~pile]):
        m = labels == k
        ax.scatter(xyz[m, 0], xyz[m, 1], xyz[m, 2], s=1.2, color=cmap(int(k) % 10), depthshade=False,
                   label=f"boulder {int(k)}")
    ax.set_xlabel("right (m)")
    ax.set_ylabel("forward (m)")
    ax.set_zlabel("up (m)")
    ax.view_init(elev=20, azim=-60)
    if (~pile).any():
        ax.legend(loc="upper left", fontsize=7, markerscale=6)
    ax.set_title(title, fontsize=9)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def show_tof(scene, rocks, out: Path) -> Path:
    """Render a catalogued TOF scene: the cloud with its boulders coloured."""
    from rockcat.plugin import sources

    state = sources()[scene.source].load(scene)
    width, height = int(state.attrs["width"]), int(state.attrs["height"])
    organized = np.zeros(width * height, np.int32)
    for k, r in enumerate(rocks.itertuples(), start=1):
        organized[np.asarray(r.point_indices, int)] = k
    labels = organized[state["raw_index"].values]
    up = state_attrs.up(state)
    return render_cloud(state["xyz"].values, labels, out, f"{scene.scene_id}: {len(rocks)} boulders", up)
