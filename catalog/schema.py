"""The catalogue's versioned Arrow schemas: ``rocks`` and ``scenes``.

Evolve only by adding nullable columns, and bump ``SCHEMA_VERSION``; what each version
added is listed in ``docs/catalogue.md`` (*Schema versions*).

``rocks`` is hive-partitioned by ``source_kind`` and ``mission``: those two columns
live in the directory names (``rocks/source_kind=rover/mission=MER2/``), not in the
files, and every reader (``rockcat.catalog.open``, DuckDB views, ``pandas.read_parquet``
on the folder) adds them back. Units: metres, square metres, cubic metres, pixels,
degrees. A value that does not apply (a metric size of an image-only rock, the
boundary of a TOF boulder) is null, never a made-up number.
"""

from __future__ import annotations

import pyarrow as pa

SCHEMA_VERSION = 9
PARTITION_COLUMNS = ("source_kind", "mission")

_f32_list = pa.list_(pa.float32())
_ts = pa.timestamp("ms", tz="UTC")

#: (name, type, description) of every column of ``rocks``, in order.
ROCK_COLUMNS: list[tuple[str, pa.DataType, str]] = [
    ("rock_id", pa.string(), "stable id: <scene_id>:<n>, n by position; unchanged input gives the same ids"),
    ("scene_id", pa.string(), "the scene the rock was found in"),
    ("source_kind", pa.string(), "rover, image or tof (partition column)"),
    ("source_path", pa.string(), "primary input file, relative to the scanned root"),
    ("product_id", pa.string(), "PDS PRODUCT_ID, or the capture frame name"),
    ("mission", pa.string(), "mission / instrument host (MER1, MER2, MSL, MARS_2020, ...; `image` for plain pictures) or capture site (partition column)"),
    ("instrument", pa.string(), "INSTRUMENT_ID (NAVCAM_LEFT, ...) or the TOF camera model"),
    ("sol", pa.int32(), "PLANET_DAY_NUMBER"),
    ("site", pa.int32(), "ROVER_MOTION_COUNTER site index"),
    ("drive", pa.int32(), "ROVER_MOTION_COUNTER drive index"),
    ("acquired_at", _ts, "START_TIME of the product / capture time (UTC)"),
    ("method", pa.string(), "small (image segment), image (grouped image rock, far field or image-only), large (range-based), margin (image rock where stereo has no range, sized through the camera model), oversize (TOF score)"),
    ("image_only", pa.bool_(), "true when the scene had no usable XYZ: no metric sizes"),
    ("bbox_row_min", pa.int32(), "bounding box, image rows (px, inclusive)"),
    ("bbox_col_min", pa.int32(), "bounding box, image columns (px, inclusive)"),
    ("bbox_row_max", pa.int32(), "bounding box, image rows (px, inclusive)"),
    ("bbox_col_max", pa.int32(), "bounding box, image columns (px, inclusive)"),
    ("area_px", pa.int32(), "footprint area (px), or point count for TOF"),
    ("centroid_row", pa.float64(), "footprint centroid row (px)"),
    ("centroid_col", pa.float64(), "footprint centroid column (px)"),
    ("boundary_rows", _f32_list, "footprint outline, rows of a closed polygon (px)"),
    ("boundary_cols", _f32_list, "footprint outline, columns of a closed polygon (px)"),
    ("at_image_border", pa.bool_(), "the footprint touches the image's (TOF: the frame's) border: the rock continues out of view, its sizes are those of the visible part (lower bounds)"),
    ("point_indices", pa.list_(pa.int32()), "TOF: row-major indices into the raw organized frame"),
    ("x_m", pa.float64(), "3D centroid x in `frame` (m)"),
    ("y_m", pa.float64(), "3D centroid y in `frame` (m)"),
    ("z_m", pa.float64(), "3D centroid z in `frame` (m)"),
    ("frame", pa.string(), "coordinate frame of x/y/z (ROVER_FRAME, SITE_FRAME, SENSOR_FRAME)"),
    ("site_x_m", pa.float64(), "3D centroid x in the fixed frame `site_frame` (m)"),
    ("site_y_m", pa.float64(), "3D centroid y in `site_frame` (m)"),
    ("site_z_m", pa.float64(), "3D centroid z in `site_frame` (m)"),
    ("site_frame", pa.string(), "fixed frame of site_x/y/z: SITE_FRAME of `site` (MER, from the label's rover pose) or WORLD_FRAME (TOF capture.json sensor_to_world)"),
    ("range_m", pa.float64(), "distance from the camera centre to the 3D centroid (m)"),
    ("width_m", pa.float64(), "horizontal extent across the line of sight (m)"),
    ("height_m", pa.float64(), "height of the top above the fitted local ground (m)"),
    ("width_height_ratio", pa.float64(), "width_m / height_m"),
    ("length_m", pa.float64(), "rover: visible extent along the line of sight; TOF: longest principal dimension (m)"),
    ("diameter_m", pa.float64(), "size for size-frequency work: width_m (rover), second principal dimension (TOF)"),
    ("relief_m", pa.float64(), "height difference inside the footprint (m): the merge test's quantity"),
    ("volume_m3", pa.float64(), "TOF: convex-hull volume of the visible points, a lower bound (m^3)"),
    ("depth_dimension", pa.string(), "TOF: which of length_m, width_m, height_m lies along the line of sight, the one the sensor never sees whole (completed by mirroring the visible front, `mirror_hidden`)"),
    ("depth_seen_m", pa.float64(), "TOF: the boulder's visible extent along the line of sight, a lower bound of its depth_dimension (m)"),
    ("occluded", pa.bool_(), "TOF: something nearer hides part of the boulder's outline (a range step toward the sensor along at least `occluded_min_share` of it); null for unorganized frames"),
    ("lower_bounds", pa.string(), "TOF: the dimensions that are lower bounds, joined by commas, or none: the two across the line of sight when the outline is occluded or at the frame's border, the depth when it is not completed or the silhouette is a slab's edge (its breadth hidden along the line of sight)"),
    ("angularity", pa.float64(), "RMS conic residual of the Fitzgibbon ellipse fit (scale-free, 0 = ellipse)"),
    ("circularity", pa.float64(), "eccentricity of the fitted ellipse (0 = circle)"),
    ("ellipse_row", pa.float64(), "fitted ellipse centre row (px)"),
    ("ellipse_col", pa.float64(), "fitted ellipse centre column (px)"),
    ("ellipse_a_px", pa.float64(), "fitted ellipse semi-major axis (px)"),
    ("ellipse_b_px", pa.float64(), "fitted ellipse semi-minor axis (px)"),
    ("ellipse_theta_deg", pa.float64(), "semi-major axis angle from the column axis toward rows (deg)"),
    ("feature_size_m", pa.float64(), "TOF: feature size the boulder was found at (m)"),
    ("score", pa.float64(), "TOF: mean oversize score of the boulder's points"),
    ("pixel_scale_m", pa.float64(), "rover: metres one pixel spans at the rock's range (range / focal length, m)"),
    ("quality", pa.string(), "rover: ok, or the physical-sense checks the measurements fail (size_vs_footprint: the metric width contradicts the footprint's pixels at the range; footprint_too_thin: under 2 px across), joined by commas; null where nothing is checked (image-only, TOF). SFDs leave flagged rocks out"),
    ("extra", pa.string(), "JSON object of plugin-defined per-rock values not in the schema"),
    ("pipeline_hash", pa.string(), "hash of the pipeline's plugins, versions and parameters"),
    ("run_id", pa.string(), "the run that wrote the row"),
    ("processed_at", _ts, "when the scene was processed (UTC)"),
]

#: (name, type, description) of every column of ``scenes``.
SCENE_COLUMNS: list[tuple[str, pa.DataType, str]] = [
    ("scene_id", pa.string(), "scene id"),
    ("source_kind", pa.string(), "rover, image or tof"),
    ("source", pa.string(), "source plugin that found the scene"),
    ("root", pa.string(), "scanned root the paths are relative to"),
    ("source_paths", pa.list_(pa.string()), "input files relative to the root, primary first"),
    ("product_id", pa.string(), "PDS PRODUCT_ID or frame name"),
    ("mission", pa.string(), "mission or capture site"),
    ("sol", pa.int32(), "PLANET_DAY_NUMBER"),
    ("instrument", pa.string(), "INSTRUMENT_ID or the TOF camera model"),
    ("site", pa.int32(), "ROVER_MOTION_COUNTER site index"),
    ("drive", pa.int32(), "ROVER_MOTION_COUNTER drive index"),
    ("acquired_at", _ts, "START_TIME of the product / capture time (UTC)"),
    ("input_hash", pa.string(), "BLAKE2b of the input files' bytes"),
    ("input_stats", pa.list_(pa.int64()), "size (bytes) and modification time (ns) of each input when it was hashed, flattened: a re-scan reuses input_hash while they match (run --verify reads every byte)"),
    ("pipeline_hash", pa.string(), "hash of the pipeline that processed it"),
    ("pipeline", pa.string(), "resolved pipeline configuration (JSON)"),
    ("status", pa.string(), "ok or failed"),
    ("error_type", pa.string(), "exception class of a failure"),
    ("error", pa.string(), "one-line message naming the file and the cause"),
    ("error_stage", pa.string(), "slot and plugin that failed (or load)"),
    ("failure_kind", pa.string(), "input (the scene's own fault: kept until its input or pipeline changes) or infrastructure (worker lost, out of memory, storage: the next run retries it)"),
    ("image_only", pa.bool_(), "true when the scene ran without XYZ"),
    ("n_rocks", pa.int32(), "rocks catalogued for the scene"),
    ("notes", pa.list_(pa.string()), "what the source and stages inferred about the input (units guessed, a rule swapped for one that fits the data)"),
    ("imaged_area_m2", pa.float64(), "ground area covered within the accepted range (m^2)"),
    ("area_by_range_m2", pa.list_(pa.float64()), "imaged_area_m2 by range from the camera centre: item i covers [i, i + 1) m (m^2)"),
    ("site_frame", pa.string(), "fixed frame of the coverage and of the rocks' site_x/y/z (SITE_FRAME, WORLD_FRAME)"),
    ("coverage_cell_m", pa.float64(), "cell size of the coverage grid on the site frame's x-y plane (m)"),
    ("coverage_starts", pa.list_(pa.int64()), "imaged ground as runs of consecutive cell keys, key = floor(x/cell) * 2^32 + floor(y/cell) + 2^31: each run's first key"),
    ("coverage_lengths", pa.list_(pa.int32()), "cells in each run of coverage_starts"),
    ("coverage_bands", pa.list_(pa.int8()), "range band of each run: its cells' nearest points lie [b, b + 1) m from the camera"),
    ("timings", pa.map_(pa.string(), pa.float64()), "seconds per stage (load, segment, ...)"),
    ("seconds", pa.float64(), "total processing seconds"),
    ("run_id", pa.string(), "the run whose rows are live for this scene"),
    ("processed_at", _ts, "when it was processed (UTC)"),
    ("scene_json", pa.string(), "the scene record (rockcat.scene.Scene as JSON)"),
]


def _schema(cols: list[tuple[str, pa.DataType, str]], drop: tuple[str, ...] = ()) -> pa.Schema:
    fields = [pa.field(n, t, nullable=True, metadata={"description": d}) for n, t, d in cols if n not in drop]
    return pa.schema(fields, metadata={"rockcat_schema_version": str(SCHEMA_VERSION)})


#: Full logical schema of ``rocks`` (what readers see).
ROCKS_SCHEMA = _schema(ROCK_COLUMNS)
#: Schema of a ``rocks`` part file: the partition columns live in the path.
ROCKS_FILE_SCHEMA = _schema(ROCK_COLUMNS, drop=PARTITION_COLUMNS)
SCENES_SCHEMA = _schema(SCENE_COLUMNS)


def columns_markdown(table: str) -> str:
    """Return the Markdown column table of ``table`` ("rocks" or "scenes") as
    ``docs/catalogue.md`` shows it (a test checks that it does)."""
    cols = ROCK_COLUMNS if table == "rocks" else SCENE_COLUMNS
    lines = [f"<details><summary>All columns of <code>{table}</code> (schema version {SCHEMA_VERSION})</summary>", "",
             "| column | type | meaning |", "|---|---|---|"]
    lines += [f"| `{n}` | {t} | {d.replace('|', '/')} |" for n, t, d in cols]
    return "\n".join(lines + ["", "</details>"])


if __name__ == "__main__":  # python -m rockcat.catalog.schema: the tables for docs/catalogue.md
    print(columns_markdown("rocks"), columns_markdown("scenes"), sep="\n\n")
