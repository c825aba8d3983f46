"""``rockcat synth``: a synthetic archive laid out like the PDS imaging volumes.

Layout under ``OUT``::

    archive/mer2no_0xxx/data/solNNNN/rdr/2N<sclk>FFL<site><drive>P<seq>L0M1.IMG   image
    archive/mer2no_0xxx/data/solNNNN/rdr/2N<sclk>XYL<site><drive>P<seq>L0M1.IMG   XYZ
    archive/tof/<site>/<timestamp>/frame_NNNN.pcd (+ capture.json)               TOF
    truth/rover/<product id>.json, truth/rover/<product id>_mask.npz
    truth/tof/<site>_<timestamp>_frame_NNNN.json
    quicklook/*.png                                                               (--quicklook)

Truth JSON (``truth_version`` 1): ``scene_id``, ``product_id``, ``kind``, scene flags
(``steep``), camera and sun, and ``rocks``: a list of objects with ``id`` (the value
in the instance mask; TOF: ``point_indices`` into the organized frame), ``centre_m``
(rover frame, Z down), ``width_m``, ``length_m``, ``height_m``, ``diameter_m``,
``range_m``, ``visible_fraction``, ``pixels``, ``angular``, ``touching``. The mask
``.npz`` holds ``instance`` (uint16, 0 = no rock).
"""

from __future__ import annotations

import json
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from rockcat.synth import pds3
from rockcat.synth.rover import STEREO_NOISE, RoverScene, render

J2000 = datetime(2000, 1, 1, 11, 58, 55, 816000, tzinfo=timezone.utc)
SOL_SECONDS = 88775.244
SPIRIT_SOL0_SCLK = 126_321_600  # approximate SCLK of Spirit's sol 0


def product_ids(seed: int) -> tuple[str, str, int, int, int, int]:
    """Return (FFL id, XYL id, sclk, sol, site, drive) for scene ``seed``."""
    rng = np.random.default_rng(10_000 + seed)
    sol = 1800 + seed % 300  # Spirit-like sols; the clock keeps its 9 digits
    sclk = int(SPIRIT_SOL0_SCLK + sol * SOL_SECONDS + 20_000 + (seed // 300) * 997 % 60_000)
    site, drive = int(rng.integers(10, 99)), int(rng.integers(0, 99))
    seq = int(rng.integers(1000, 2999))
    stem = f"{site:02d}{drive:02d}P{seq:04d}L0M1"
    return f"2N{sclk:09d}FFL{stem}", f"2N{sclk:09d}XYL{stem}", sclk, sol, site, drive


def _common(pid: str, sclk: int, sol: int, site: int, drive: int, scene: RoverScene) -> list:
    start = J2000 + timedelta(seconds=sclk)
    rmc = (site, drive, 0, 0, 0)
    binning = max(1, round(1024 / scene.dn.shape[0]))  # a 45 deg Navcam frame under 1024 px is binned on board
    cam = scene.camera
    return [
        ("DATA_SET_ID", '"MER2-M-NAVCAM-4-LINEARIZED-OPS-V1.0"'),
        ("FRAME_ID", '"LEFT"'), ("FRAME_TYPE", "STEREO"), ("GEOMETRY_PROJECTION_TYPE", "LINEARIZED"),
        ("INSTRUMENT_HOST_ID", '"MER2"'), ("INSTRUMENT_HOST_NAME", '"MARS EXPLORATION ROVER 2"'),
        ("INSTRUMENT_ID", '"NAVCAM_LEFT"'), ("INSTRUMENT_NAME", '"NAVIGATION CAMERA LEFT"'),
        ("MISSION_NAME", '"MARS EXPLORATION ROVER"'), ("PLANET_DAY_NUMBER", sol),
        ("PRODUCER_INSTITUTION_NAME", '"ROCKCAT SYNTHETIC ARCHIVE"'),
        ("PRODUCT_CREATION_TIME", "2026-01-01T00:00:00.000"), ("PRODUCT_ID", f'"{pid}"'),
        ("ROVER_MOTION_COUNTER", rmc), ("ROVER_MOTION_COUNTER_NAME", "(SITE,DRIVE,IDD,PMA,HGA)"),
        ("SPACECRAFT_CLOCK_START_COUNT", f'"{sclk}.000"'),
        ("START_TIME", start.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3]),
        ("TARGET_NAME", "MARS"),
        ("GROUP", "ROVER_COORDINATE_SYSTEM"), ("COORDINATE_SYSTEM_INDEX", rmc),
        ("COORDINATE_SYSTEM_NAME", "ROVER_FRAME"), ("ORIGIN_OFFSET_VECTOR", (0.0, 0.0, 0.0)),
        ("ORIGIN_ROTATION_QUATERNION", (1.0, 0.0, 0.0, 0.0)), ("POSITIVE_AZIMUTH_DIRECTION", "CLOCKWISE"),
        ("POSITIVE_ELEVATION_DIRECTION", "UP"), ("REFERENCE_COORD_SYSTEM_INDEX", site),
        ("REFERENCE_COORD_SYSTEM_NAME", "SITE_FRAME"), ("END_GROUP", "ROVER_COORDINATE_SYSTEM"),
        ("GROUP", "INSTRUMENT_STATE_PARMS"), ("PIXEL_AVERAGING_HEIGHT", binning),
        ("PIXEL_AVERAGING_WIDTH", binning), ("END_GROUP", "INSTRUMENT_STATE_PARMS"),
        ("GROUP", "SITE_DERIVED_GEOMETRY_PARMS"),
        ("INSTRUMENT_AZIMUTH", f"{scene.info['camera_azimuth_deg']:.4f} <deg>"),
        ("INSTRUMENT_ELEVATION", f"{scene.info['camera_elevation_deg']:.4f} <deg>"),
        ("REFERENCE_COORD_SYSTEM_INDEX", site), ("REFERENCE_COORD_SYSTEM_NAME", "SITE_FRAME"),
        ("SOLAR_AZIMUTH", f"{scene.sun_azimuth_deg:.3f} <deg>"),
        ("SOLAR_ELEVATION", f"{scene.sun_elevation_deg:.3f} <deg>"),
        ("END_GROUP", "SITE_DERIVED_GEOMETRY_PARMS"),
    ], [
        ("GROUP", "GEOMETRIC_CAMERA_MODEL"), ("CALIBRATION_SOURCE_ID", '"SYNTH"'), ("MODEL_TYPE", "CAHV"),
        ("MODEL_COMPONENT_ID", '("C","A","H","V")'), ("MODEL_COMPONENT_NAME", "(CENTER,AXIS,HORIZONTAL,VERTICAL)"),
        ("MODEL_COMPONENT_UNIT", '(METER,"N/A",PIXEL,PIXEL)'),
        ("MODEL_COMPONENT_1", cam.c), ("MODEL_COMPONENT_2", cam.a), ("MODEL_COMPONENT_3", cam.h),
        ("MODEL_COMPONENT_4", cam.v), ("REFERENCE_COORD_SYSTEM_INDEX", rmc),
        ("REFERENCE_COORD_SYSTEM_NAME", "ROVER_FRAME"), ("END_GROUP", "GEOMETRIC_CAMERA_MODEL"),
    ]


def write_rover(out: Path, seed: int, size: int = 1024, stereo_noise: float = STEREO_NOISE) -> dict:
    """Render scene ``seed`` (XYZ range noise ``stereo_noise`` x r^2) and write its FFL, XYL and
    truth; return timing info."""
    t0 = time.perf_counter()
    scene = render(seed, size, stereo_noise=stereo_noise)
    t_render = time.perf_counter() - t0
    ffl, xyl, sclk, sol, site, drive = product_ids(seed)
    rdr = out / "archive" / "mer2no_0xxx" / "data" / f"sol{sol:04d}" / "rdr"
    head, cam = _common(ffl, sclk, sol, site, drive, scene)
    lines = samples = size
    img_obj = [
        ("OBJECT", "IMAGE"), ("INTERCHANGE_FORMAT", "BINARY"), ("LINES", lines), ("LINE_SAMPLES", samples),
        ("SAMPLE_TYPE", "MSB_INTEGER"), ("SAMPLE_BITS", 16), ("BANDS", 1), ("BAND_STORAGE_TYPE", "BAND_SEQUENTIAL"),
        ("FIRST_LINE", 1), ("FIRST_LINE_SAMPLE", 1), ("INVALID_CONSTANT", 0.0), ("MISSING_CONSTANT", 0.0),
        ("SAMPLE_BIT_MASK", "2#0000111111111111#"), ("END_OBJECT", "IMAGE"),
        ("GROUP", "DERIVED_IMAGE_PARMS"), ("DERIVED_IMAGE_TYPE", "IMAGE"), ("END_GROUP", "DERIVED_IMAGE_PARMS"),
    ]
    pds3.write_product(rdr / f"{ffl}.IMG", head, img_obj + cam, scene.dn.astype(">i2")[None],
                       pds3.vicar_header(lines, samples, 1, "HALF"))
    xyz = np.where(np.isnan(scene.xyz), 0.0, scene.xyz).astype(">f4")
    xyz_head = [(k, f'"{xyl}"' if k == "PRODUCT_ID" else v) for k, v in head]
    xyz_obj = [
        ("OBJECT", "IMAGE"), ("INTERCHANGE_FORMAT", "BINARY"), ("LINES", lines), ("LINE_SAMPLES", samples),
        ("SAMPLE_TYPE", "IEEE_REAL"), ("SAMPLE_BITS", 32), ("BANDS", 3), ("BAND_STORAGE_TYPE", "BAND_SEQUENTIAL"),
        ("FIRST_LINE", 1), ("FIRST_LINE_SAMPLE", 1), ("END_OBJECT", "IMAGE"),
        ("GROUP", "DERIVED_IMAGE_PARMS"), ("DERIVED_IMAGE_TYPE", "XYZ_MAP"),
        ("MISSING_CONSTANT", (0.0, 0.0, 0.0)), ("REFERENCE_COORD_SYSTEM_INDEX", (site, drive, 0, 0, 0)),
        ("REFERENCE_COORD_SYSTEM_NAME", "ROVER_FRAME"), ("END_GROUP", "DERIVED_IMAGE_PARMS"),
    ]
    pds3.write_product(rdr / f"{xyl}.IMG", xyz_head, xyz_obj + cam, np.moveaxis(xyz, -1, 0),
                       pds3.vicar_header(lines, samples, 3, "REAL"))
    truth_dir = out / "truth" / "rover"
    truth_dir.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(truth_dir / f"{ffl}_mask.npz", instance=scene.instance.astype(np.uint16))
    truth = {
        "truth_version": 1, "kind": "rover", "scene_id": f"MER2:{ffl}", "product_id": ffl, "seed": seed,
        "steep": scene.steep, "camera": scene.camera.to_dict(), "sun_azimuth_deg": scene.sun_azimuth_deg,
        "sun_elevation_deg": scene.sun_elevation_deg, "stereo_noise": stereo_noise, "mask": f"{ffl}_mask.npz", "rocks": scene.rocks,
        **scene.info,
    }
    (truth_dir / f"{ffl}.json").write_text(json.dumps(truth, indent=1))
    return {"product_id": ffl, "render_s": t_render, "total_s": time.perf_counter() - t0,
            "rocks": len(scene.rocks), "image": rdr / f"{ffl}.IMG", "scene": scene}


def synth(out: Path, rover: int, tof: int, seed: int, size: int = 1024, quicklook: bool = False,
          stereo_noise: float = STEREO_NOISE, **tof_sensor) -> list[dict]:
    """Write ``rover`` rover scenes and ``tof`` TOF frames under ``out``; return per-scene info.

    ``stereo_noise`` (1/m): rover XYZ range noise sigma = k r^2; ``tof_sensor``: another TOF
    sensor, as ``write_tof``'s ``pixels`` (width, height), ``fov`` (deg), ``noise_scale``,
    ``distance`` (m from the heap) and ``intensity_units`` — the robustness sets — or
    another ``pile`` (``tof_archive.PILES``) and its ``effects``."""
    out = Path(out)
    results = []
    for i in range(rover):
        info = write_rover(out, seed * 1000 + i, size, stereo_noise)
        if quicklook and i == 0:
            from rockcat.catalog.show import save_grey

            save_grey(info["scene"].dn, out / "quicklook" / f"{info['product_id']}.png")
        info.pop("scene")
        results.append(info)
    if tof:
        from rockcat.synth.tof_archive import write_tof

        for i in range(tof):
            results.append(write_tof(out, seed * 1000 + i, quicklook=quicklook and i == 0, **tof_sensor))
    return results
