"""A scene's pictures for the report: the overlay of ``rockcat show`` at full size and a
downscaled thumbnail. ``render`` runs on a Dask worker, one task per scene."""

from __future__ import annotations

from pathlib import Path

THUMB_PX = 480  # the thumbnail's longer side (px)


def render(scene_json: str, rocks, full: str, thumb: str) -> str | None:
    """Draw the scene (a ``Scene`` record as JSON) with ``rocks`` (its catalogued rows,
    a pandas DataFrame) to ``full`` and a thumbnail of at most ``THUMB_PX`` to ``thumb``
    (PNG and JPEG); return None, or the one-line reason there is no picture (an input
    moved away, unreadable). Files are written whole or not at all."""
    import pandas as pd
    from PIL import Image

    from rockcat.catalog.show import draw_scene
    from rockcat.scene import Scene

    full_p, thumb_p = Path(full), Path(thumb)
    tmp = full_p.with_name(full_p.name + ".part.png")
    try:
        scene = Scene.from_json(scene_json)
        draw_scene(scene, rocks if rocks is not None else pd.DataFrame(), tmp)
        with Image.open(tmp) as im:
            im = im.convert("RGB")
            im.thumbnail((THUMB_PX, THUMB_PX))
            t_tmp = thumb_p.with_name(thumb_p.name + ".part.jpg")
            thumb_p.parent.mkdir(parents=True, exist_ok=True)
            im.save(t_tmp, quality=85, optimize=True)
        tmp.replace(full_p)
        t_tmp.replace(thumb_p)
        return None
    except Exception as e:  # noqa: BLE001 - one scene's picture never stops the report
        tmp.unlink(missing_ok=True)
        return f"{type(e).__name__}: {' '.join(str(e).split())}"[:300]
