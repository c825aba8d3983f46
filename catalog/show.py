"""Pictures: a scene with its catalogued rocks, fitted ellipses and principal axes
(like Di et al. Figs. 5-6), written as PNG."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rockcat.errors import RockcatError


def stretch(dn: np.ndarray) -> np.ndarray:
    """Return an 8-bit display version of ``dn`` (0.5-99.5 percentile stretch, NaN -> 0)."""
    v = dn[np.isfinite(dn)]
    if v.size == 0:
        return np.zeros(dn.shape, np.uint8)
    lo, hi = np.percentile(v, [0.5, 99.5])
    return np.clip((np.nan_to_num(dn, nan=lo) - lo) / max(hi - lo, 1e-9) * 255, 0, 255).astype(np.uint8)


def save_grey(dn: np.ndarray, path: Path) -> Path:
    """Write a stretched grey PNG of ``dn``; return the path."""
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(stretch(np.asarray(dn, float))).save(path)
    return path


def _load_scene(catalog: Path, scene_id: str):
    from rockcat.catalog.query import query
    from rockcat.scene import Scene

    esc = scene_id.replace("'", "''")
    t = query(catalog, f"SELECT scene_json, status FROM scenes WHERE scene_id = '{esc}'")
    if t.num_rows == 0:
        raise RockcatError(f"{catalog}: no scene {scene_id!r} in the catalogue")
    rocks = query(catalog, f"SELECT * FROM rocks WHERE scene_id = '{esc}' ORDER BY rock_id").to_pandas()
    return Scene.from_json(t.column(0)[0].as_py()), rocks


def show_scene(catalog: str | Path, scene_id: str, out: Path, masks: bool = False) -> Path:
    """Draw ``scene_id`` of ``catalog`` with its rocks to ``out`` (PNG); return the path
    (see ``draw_scene``)."""
    scene, rocks = _load_scene(Path(catalog), scene_id)
    return draw_scene(scene, rocks, out, masks)


def draw_scene(scene, rocks, out: Path, masks: bool = False) -> Path:
    """Draw ``scene`` (a ``rockcat.scene.Scene``, its inputs read from its root) with
    ``rocks`` (its catalogued rows, a pandas DataFrame) to ``out`` (PNG); return the path.

    Rover/image scenes: outlines (green small, orange large), fitted ellipses (cyan)
    and their major/minor axes. With ``masks`` the pipeline is re-run to tint the sky
    blue and shadows purple. TOF frames: ``show_tof``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse as EllipsePatch

    from rockcat.plugin import sources

    scene_id = scene.scene_id
    if scene.kind == "tof":
        from rockcat.catalog.show_tof import show_tof

        return show_tof(scene, rocks, out)
    state = sources()[scene.source].load(scene)
    img = stretch(state["image_dn"].values)
    rgb = np.repeat(img[..., None], 3, axis=2).astype(float) / 255
    if masks:
        from rockcat.config import load_config
        from rockcat.process import run_pipeline

        final, _ = run_pipeline(scene, load_config(None))
        for name, colour in (("sky", (0.3, 0.5, 1.0)), ("shadow", (0.7, 0.3, 0.9))):
            if name in final:
                m = final[name].values
                rgb[m] = 0.55 * rgb[m] + 0.45 * np.asarray(colour)
    h, w = img.shape
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.imshow(rgb, interpolation="nearest")
    for r in rocks.itertuples():
        colour = "#ff9f1c" if r.method == "large" else "#2ec4b6"
        if r.boundary_rows is not None and len(r.boundary_rows):
            ax.plot(np.append(r.boundary_cols, r.boundary_cols[0]), np.append(r.boundary_rows, r.boundary_rows[0]),
                    color=colour, lw=0.8)
        if np.isfinite(r.ellipse_a_px if r.ellipse_a_px is not None else np.nan):
            ax.add_patch(EllipsePatch((r.ellipse_col, r.ellipse_row), 2 * r.ellipse_a_px, 2 * r.ellipse_b_px,
                                      angle=r.ellipse_theta_deg, fill=False, color="#00e5ff", lw=0.6))
            th = np.radians(r.ellipse_theta_deg)
            for length, ang in ((r.ellipse_a_px, th), (r.ellipse_b_px, th + np.pi / 2)):
                dx, dy = length * np.cos(ang), length * np.sin(ang)
                ax.plot([r.ellipse_col - dx, r.ellipse_col + dx], [r.ellipse_row - dy, r.ellipse_row + dy],
                        color="#ffff3f", lw=0.5)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.axis("off")
    ax.text(8, 20, f"{scene_id}: {len(rocks)} rocks", color="white", fontsize=10,
            bbox={"facecolor": "black", "alpha": 0.5, "pad": 2})
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
