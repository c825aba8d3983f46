"""``mer`` source: MER (Spirit, Opportunity) Navcam/Pancam/Hazcam FFL products in PDS3.

Finds FFL images (any letter case, attached labels or detached ``.LBL``) anywhere under
a root, and pairs each with its XYZ product by product ID: type code FFL -> XYL with
the same spacecraft, camera, clock, site, drive, sequence and eye (the producer and
version characters may differ). Labels are read with pdr; every claim a label makes
about its data (pointer, record sizes, line and sample counts, sample type) is checked
against the file before anything is allocated, and a pointer that leaves the scanned
root is refused.

Scene state: ``image_dn`` (float32 DN, NaN for MISSING/INVALID_CONSTANT pixels) and,
with an XYZ product, ``xyz`` (float32 metres, NaN for the (0,0,0) nulls), moved from the
frame its label names into the camera model's frame (``mer_frames``). Attributes carry
the CAHV model (``camera``), the rover-to-site rotation (``to_level``), the transform
into the site frame (``to_site``), the pixel scale of a binned product
(``pixel_scale``) and the label metadata.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import xarray as xr

from rockcat.camera import quaternion_matrix
from rockcat.errors import InputError, input_errors_only
from rockcat.plugin import ScanProblem, Source, scan_guarded
from rockcat.plugins.sources.mer_frames import rover_pose, to_camera_frame, to_site
from rockcat.scene import Scene, hash_files

#: MER product ID: sc, camera, sclk(9), type(3), site(2), drive(2), sequence(5), eye, filter, producer, version
PRODUCT_RE = re.compile(
    r"^(?P<sc>[12])(?P<cam>[NPFRM])(?P<sclk>\d{9})(?P<type>[A-Z]{3})(?P<site>[A-Z0-9]{2})"
    r"(?P<drive>[A-Z0-9]{2})(?P<seq>[A-Z]\d{4})(?P<eye>[LRNA-Z])(?P<filter>[A-Z0-9])(?P<who>[A-Z_])(?P<ver>[A-Z0-9])$",
    re.IGNORECASE,
)
IMAGE_TYPES = ("FFL",)
XYZ_TYPE = "XYL"


def _sample_dtypes() -> dict[tuple[str, int], str]:
    """Return the numpy dtype of each PDS3 (SAMPLE_TYPE, SAMPLE_BITS), every alias of the
    PDS3 Standards (appendix C) included: MSB / SUN / MAC / plain names are big-endian,
    LSB / PC / VAX little-endian; 8, 16 and 32-bit integers, 32 and 64-bit IEEE reals."""
    out: dict[tuple[str, int], str] = {}
    for order, names in ((">", ("MSB", "SUN", "MAC", "")), ("<", ("LSB", "PC", "VAX"))):
        for name in names:
            pre = f"{name}_" if name else ""
            for bits in (8, 16, 32):
                out[(f"{pre}UNSIGNED_INTEGER", bits)] = f"{order}u{bits // 8}"
                out[(f"{pre}INTEGER", bits)] = f"{order}i{bits // 8}"
    for name in ("IEEE_REAL", "FLOAT", "REAL", "SUN_REAL", "MAC_REAL"):
        out.update({(name, 32): ">f4", (name, 64): ">f8"})
    out.update({("PC_REAL", 32): "<f4", ("PC_REAL", 64): "<f8"})
    return out


SAMPLE_DTYPES = _sample_dtypes()
MAX_PIXELS = 64 * 1024 * 1024  # refuse labels that claim more (a broken or hostile label)


def _num(v: Any) -> Any:
    return v["value"] if isinstance(v, dict) and "value" in v else v


def _pairing_key(m: re.Match) -> tuple:
    g = {k: v.upper() for k, v in m.groupdict().items()}
    return (g["sc"], g["cam"], g["sclk"], g["site"], g["drive"], g["seq"], g["eye"])


def _read_label(path: Path):
    """Return pdr's Data object for ``path`` with only the label parsed."""
    import pdr

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return pdr.read(str(path))
        except Exception as e:  # pdr raises many types for bad labels
            raise InputError(path, f"unreadable PDS3 label ({type(e).__name__}: {e})") from None


def _data_file(label_path: Path, meta, root: Path) -> tuple[Path, int]:
    """Return the file holding ``IMAGE`` and its byte offset; refuse pointers outside root."""
    ptr = meta.get("^IMAGE")
    if ptr is None:
        raise InputError(label_path, "label has no ^IMAGE pointer")
    try:
        record_bytes = int(_num(meta.get("RECORD_BYTES", 0)) or 0)
    except (TypeError, ValueError):
        raise InputError(label_path, f"RECORD_BYTES is not an integer: {meta.get('RECORD_BYTES')!r}"[:300]) from None
    if not 0 < record_bytes <= 1 << 24:
        raise InputError(label_path, f"implausible RECORD_BYTES {record_bytes}")
    target, offset = label_path, None
    if isinstance(ptr, (list, tuple)):
        name = str(ptr[0])
        target = (label_path.parent / name)
        if len(ptr) > 1:
            offset = ptr[1]
    elif isinstance(ptr, str):
        target = label_path.parent / ptr
        offset = 1
    else:
        offset = ptr
    try:
        if isinstance(offset, dict):  # (file, <bytes>) form
            off_bytes = int(offset["value"]) - 1
        else:
            off_bytes = (int(offset or 1) - 1) * record_bytes
    except (TypeError, ValueError, KeyError):
        raise InputError(label_path, f"^IMAGE pointer is malformed: {ptr!r}"[:300]) from None
    if off_bytes < 0:
        raise InputError(label_path, f"^IMAGE pointer is before the start of the file: {ptr!r}"[:300])
    if "\x00" in str(target):
        raise InputError(label_path, "^IMAGE file name holds a NUL byte")
    resolved = target.resolve()
    if resolved != label_path.resolve():
        _inside(root, resolved, label_path, ptr)
        if not resolved.is_file():
            # PDS volumes may change the case of file names: the match is resolved (a link
            # followed) and checked against the root again
            match = [p for p in resolved.parent.glob("*") if p.name.lower() == resolved.name.lower()] if resolved.parent.is_dir() else []
            if not match:
                raise InputError(label_path, f"^IMAGE file not found: {target.name}")
            resolved = match[0].resolve()
            _inside(root, resolved, label_path, ptr)
            if not resolved.is_file():
                raise InputError(label_path, f"^IMAGE file not found: {target.name}")
    return resolved, off_bytes


def _inside(root: Path, resolved: Path, label_path: Path, ptr) -> None:
    """Raise :class:`InputError` unless the resolved path lies under the scanned root."""
    try:
        resolved.relative_to(root.resolve())
    except ValueError:
        raise InputError(label_path, f"^IMAGE points outside the scanned root: {ptr!r}"[:300]) from None


def _image_layout(path: Path, meta, data_file: Path, offset: int) -> tuple[str, tuple[int, ...]]:
    """Check the IMAGE object against the file; return (numpy dtype, shape)."""
    img = meta.get("IMAGE")
    if img is None:
        raise InputError(path, "label has no IMAGE object")
    try:
        lines, samples = int(_num(img["LINES"])), int(_num(img["LINE_SAMPLES"]))
        bands = int(_num(img.get("BANDS", 1)))
        stype, bits = str(img["SAMPLE_TYPE"]).upper(), int(_num(img["SAMPLE_BITS"]))
    except (KeyError, TypeError, ValueError) as e:
        raise InputError(path, f"IMAGE object lacks a valid {e}") from None
    if min(lines, samples, bands) <= 0 or lines * samples * bands > MAX_PIXELS:
        raise InputError(path, f"label claims an implausible image size {bands}x{lines}x{samples}")
    dtype = SAMPLE_DTYPES.get((stype, bits))
    if dtype is None:
        raise InputError(path, f"unsupported SAMPLE_TYPE {stype} with SAMPLE_BITS {bits}")
    prefix = int(_num(img.get("LINE_PREFIX_BYTES", 0)) or 0) + int(_num(img.get("LINE_SUFFIX_BYTES", 0)) or 0)
    need = offset + bands * lines * (samples * bits // 8 + prefix)
    size = data_file.stat().st_size
    if size < need:
        raise InputError(path, f"file is truncated: label needs {need} bytes from {data_file.name}, file has {size}")
    return dtype, (bands, lines, samples)


def _load_array(path: Path, root: Path, expect_bands: int | None = None) -> tuple[np.ndarray, Any]:
    """Read the IMAGE of a product as float32 (bands, lines, samples), checked."""
    data = _read_label(path)
    meta = data.metadata
    dfile, offset = _data_file(path, meta, root)
    dtype, shape = _image_layout(path, meta, dfile, offset)
    if expect_bands is not None and shape[0] != expect_bands:
        raise InputError(path, f"expected {expect_bands} band(s), label says {shape[0]}")
    storage = str(meta["IMAGE"].get("BAND_STORAGE_TYPE", "BAND_SEQUENTIAL")).upper()
    count = int(np.prod(shape))
    arr = np.fromfile(dfile, dtype=dtype, count=count, offset=offset)
    if arr.size != count:
        raise InputError(path, f"file is truncated: {arr.size} of {count} samples")
    if storage == "LINE_INTERLEAVED":
        arr = arr.reshape(shape[1], shape[0], shape[2]).transpose(1, 0, 2)
    elif storage == "SAMPLE_INTERLEAVED":
        arr = arr.reshape(shape[1], shape[2], shape[0]).transpose(2, 0, 1)
    else:
        arr = arr.reshape(shape)
    return arr.astype(np.float32), meta


def _camera(meta) -> dict | None:
    g = meta.get("GEOMETRIC_CAMERA_MODEL")
    if g is None:
        return None
    try:
        comps = [tuple(float(_num(x)) for x in g[f"MODEL_COMPONENT_{i}"]) for i in range(1, 5)]
    except (KeyError, TypeError, ValueError):
        return None
    if any(len(c) != 3 for c in comps) or not all(np.isfinite(c).all() for c in map(np.asarray, comps)):
        return None
    return {"c": comps[0], "a": comps[1], "h": comps[2], "v": comps[3],
            "frame": str(g.get("REFERENCE_COORD_SYSTEM_NAME", "ROVER_FRAME")), "model_type": str(g.get("MODEL_TYPE", "CAHV"))}


def _pixel_averaging(meta) -> list[int] | None:
    """Return the on-board binning (PIXEL_AVERAGING_HEIGHT, _WIDTH of
    INSTRUMENT_STATE_PARMS; [2, 2] for a 512 x 512 Navcam frame), or None."""
    g = meta.get("INSTRUMENT_STATE_PARMS") or {}
    try:
        hw = [int(_num(g["PIXEL_AVERAGING_HEIGHT"])), int(_num(g["PIXEL_AVERAGING_WIDTH"]))]
    except (KeyError, TypeError, ValueError):
        return None
    return hw if all(1 <= v <= 64 for v in hw) else None


def label_meta(path: Path, meta) -> dict[str, Any]:
    """Return the JSON-safe scene metadata rockcat takes from an FFL label."""
    rmc = meta.get("ROVER_MOTION_COUNTER") or ()
    site_geom = meta.get("SITE_DERIVED_GEOMETRY_PARMS") or {}
    out: dict[str, Any] = {
        "product_id": str(meta.get("PRODUCT_ID", path.stem)).strip('"'),
        "mission": str(meta.get("INSTRUMENT_HOST_ID", "MER")).strip('"'),
        "instrument": str(meta.get("INSTRUMENT_ID", "")).strip('"'),
        "sol": int(_num(meta["PLANET_DAY_NUMBER"])) if "PLANET_DAY_NUMBER" in meta else None,
        "site": int(rmc[0]) if len(rmc) > 0 else None,
        "drive": int(rmc[1]) if len(rmc) > 1 else None,
        "acquired_at": str(meta.get("START_TIME")) if meta.get("START_TIME") else None,
        "solar_azimuth_deg": float(_num(site_geom["SOLAR_AZIMUTH"])) if "SOLAR_AZIMUTH" in site_geom else None,
        "solar_elevation_deg": float(_num(site_geom["SOLAR_ELEVATION"])) if "SOLAR_ELEVATION" in site_geom else None,
        "camera": _camera(meta),
    }
    out["rover_pose"] = pose = rover_pose(meta)
    out["pixel_averaging"] = _pixel_averaging(meta)
    if pose is not None and (out["camera"] or {}).get("frame") == "ROVER_FRAME":
        out["to_level"] = quaternion_matrix(tuple(pose["quaternion"])).tolist()
    mc = meta.get("IMAGE", {}).get("MISSING_CONSTANT") if meta.get("IMAGE") else None
    out["missing_constant"] = float(_num(mc)) if mc is not None else 0.0
    ic = meta.get("IMAGE", {}).get("INVALID_CONSTANT") if meta.get("IMAGE") else None
    out["invalid_constant"] = float(_num(ic)) if ic is not None else None
    return out


def scan(root: Path, files: list[Path]) -> Iterable[Scene | ScanProblem]:
    """Yield a scene per FFL product under ``root`` (labels only)."""
    images: dict[tuple, Path] = {}
    xyzs: dict[tuple, Path] = {}
    for f in files:
        suffix = f.suffix.upper()
        if suffix not in (".IMG", ".LBL"):
            continue
        m = PRODUCT_RE.match(f.stem)
        if not m:
            continue
        key = _pairing_key(m)
        kind = m.group("type").upper()
        table = images if kind in IMAGE_TYPES else xyzs if kind == XYZ_TYPE else None
        if table is None:
            continue
        # a detached label wins over its data file; the data file is reached by pointer
        if key in table and table[key].suffix.upper() == ".LBL" and suffix == ".IMG":
            continue
        table[key] = f
    for key, img in sorted(images.items(), key=lambda kv: str(kv[1])):
        yield scan_guarded(img, "mer", "rover", "label", lambda img=img, xyz=xyzs.get(key): _scene(root, img, xyz))


def _scene(root: Path, img: Path, xyz: Path | None) -> Scene:
    """Build the scene of an FFL (and its XYZ product) from the labels alone."""
    data = _read_label(img)
    meta = data.metadata
    dfile, offset = _data_file(img, meta, root)
    _image_layout(img, meta, dfile, offset)
    info = label_meta(img, meta)
    inputs = [img] + ([dfile] if dfile.resolve() != img.resolve() else [])
    kind = "rover"
    if xyz is not None:
        xmeta = _read_label(xyz).metadata
        xfile, xoff = _data_file(xyz, xmeta, root)
        _image_layout(xyz, xmeta, xfile, xoff)
        inputs += [xyz] + ([xfile] if xfile.resolve() != xyz.resolve() else [])
        info["xyz_product_id"] = str(xmeta.get("PRODUCT_ID", xyz.stem)).strip('"')
    else:
        kind = "image"
    info["xyz_path"] = str(xyz.relative_to(root)) if xyz is not None else None
    return Scene(
        scene_id=f"{info['mission']}:{info['product_id']}",
        kind=kind,
        source="mer",
        root=str(root),
        paths=tuple(str(p.relative_to(root)) for p in inputs),
        input_hash=hash_files(inputs),
        meta=info,
    )


@input_errors_only("product")
def load(scene: Scene) -> xr.Dataset:
    """Load a MER scene: ``image_dn`` and, when paired, ``xyz``. Raises only
    :class:`InputError` (or OSError from the file system) for bad data."""
    root = Path(scene.root)
    img_path = scene.path(0)
    arr, meta = _load_array(img_path, root)
    dn = arr[0]
    info = scene.meta
    invalid = dn == info.get("missing_constant", 0.0)
    if info.get("invalid_constant") is not None:
        invalid |= dn == info["invalid_constant"]
    dn = np.where(invalid, np.nan, dn).astype(np.float32)
    attrs = {"scene_id": scene.scene_id}
    if info.get("camera"):
        attrs["camera"] = json.dumps(info["camera"])
    if info.get("to_level"):
        attrs["to_level"] = json.dumps(info["to_level"])
    if info.get("pixel_averaging") and info["pixel_averaging"] != [1, 1]:  # pixel parameters scale
        attrs["pixel_scale"] = float(np.prod(info["pixel_averaging"])) ** -0.5
    ds = xr.Dataset({"image_dn": (("y", "x"), dn, {"units": "DN"})})
    if info.get("xyz_path"):
        xyz_path = root / info["xyz_path"]
        xarr, xmeta = _load_array(xyz_path, root, expect_bands=3)
        if xarr.shape[1:] != dn.shape:
            raise InputError(xyz_path, f"XYZ is {xarr.shape[2]}x{xarr.shape[1]}, image is {dn.shape[1]}x{dn.shape[0]}")
        xyz = np.moveaxis(xarr, 0, -1)
        dparms = xmeta.get("DERIVED_IMAGE_PARMS") or {}
        mc = dparms.get("MISSING_CONSTANT", (0.0, 0.0, 0.0))
        mc = np.asarray([float(_num(v)) for v in (mc if isinstance(mc, (list, tuple)) else (mc,) * 3)], np.float32)
        bad = ~np.isfinite(xyz).all(axis=-1)
        if bad.any():
            raise InputError(xyz_path, f"XYZ holds NaN or infinite values in {int(bad.sum())} pixels "
                                       f"(nulls must be MISSING_CONSTANT {tuple(mc.tolist())})")
        null = np.all(xyz == mc, axis=-1) | (np.abs(xyz) > 1e4).any(axis=-1)
        if null.all():
            raise InputError(xyz_path, "XYZ has no valid point (all null); remove it to process the image alone")
        xyz = np.where(null[..., None], np.nan, xyz).astype(np.float32)
        camera_frame = (info.get("camera") or {}).get("frame", "ROVER_FRAME")
        xyz_frame = str(dparms.get("REFERENCE_COORD_SYSTEM_NAME", camera_frame)).strip('"')
        if info.get("camera"):  # ranges and lines of sight need the points in the camera's frame
            xyz = to_camera_frame(xyz, xyz_frame, dparms.get("REFERENCE_COORD_SYSTEM_INDEX"), camera_frame,
                                  info.get("rover_pose"), xyz_path)
        frame = camera_frame if info.get("camera") else xyz_frame
        site = to_site(frame, info.get("rover_pose"))
        if site is not None:
            attrs.update(to_site=json.dumps(site.tolist()), site_frame="SITE_FRAME")
        ds["xyz"] = (("y", "x", "xyz"), xyz, {"units": "m", "frame": frame, "axes": "x y z (z down)",
                                               "product_frame": xyz_frame})
    ds.attrs.update(attrs)
    return ds


SOURCE = Source(name="mer", version="1.2", scan=scan, load=load,
                doc="MER FFL images (PDS3, attached or detached labels) paired with XYL products")
