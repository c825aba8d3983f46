"""``pds`` source: the PDS3 and PDS4 camera products of other missions and cameras (MSL
and Mars 2020 Navcam, Mastcam, Hazcam, ...), read as the ``mer`` source reads MER's.

Any ``.IMG`` / ``.LBL`` / ``.xml`` under a root that the ``mer`` source does not read
(MER FFL and XYL products, and the other products of an exposure with an FFL; a MER
exposure without one, an archive of EDRs, is read here) and whose label describes a
picture is a candidate (a file that does not begin as a PDS label does is not PDS
and is left without a word): a PDS3 label read with pdr and checked as ``pds3_product``
checks it (an ``IMAGE`` object), or a PDS4 label (``pds4_product``: an observational
product with an integer ``Array_2D_Image`` / ``Array_3D_Image``; it wins over the data
file beside it). What the label says decides the rest, not the file name, so no
mission's naming scheme is assumed:

* **What a product is.** ``DERIVED_IMAGE_PARMS``' ``DERIVED_IMAGE_TYPE`` absent or
  ``IMAGE``: a picture; ``XYZ_MAP``: an XYZ product; any other derived type (range,
  surface normals, disparity, ...) is not a picture of the scene and is left out, as
  are labels without an ``IMAGE`` object (tables, documents).
* **One scene per exposure.** An archive often holds several products of one exposure
  (the raw EDR, radiometric and linearized RDRs, a thumbnail). Products of the same
  instrument host, instrument and ``SPACECRAFT_CLOCK_START_COUNT`` are one exposure,
  and the scene reads one of them: a linearized one first
  (``GEOMETRY_PROJECTION_TYPE = LINEARIZED``, a pinhole camera model), then one with a
  camera model, then the largest, then colour (3 bands) over grey; the scene's notes
  name the others.
* **XYZ by geometry** (PDS3; PDS4 XYZ products are not read yet). An XYZ product pairs with the exposure's picture when it has the
  picture's size and, where both labels give one, the same camera model (centre and
  axis within 1 mm and 0.001): an XYZ product is made in the geometry of the picture it
  was computed from.
* **Camera models.** CAHV is read as it is; a CAHVOR as its pinhole part (its small
  radial distortion left out, which the sky, the horizon and the flat-ground range do
  not need); a CAHVORE (fisheye: Hazcams) or another model is not used, and the scene
  runs as a plain picture, saying so in its notes.

Colour products are read as their luma (ITU-R BT.601, as the ``image`` source). Scene
ids are ``<INSTRUMENT_HOST_ID>:<PRODUCT_ID>``.

A scene's meta records its exposure and the size and modification time of each of the
exposure's labels (pictures left out and range maps too). A re-scan takes an exposure
whose labels are all so, none added or gone, from the catalogue without parsing them
(since 1.1); the label names are part of the scene's input digest, so an exposure that
gains or loses a product is processed, and recorded, again.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

import numpy as np
import xarray as xr

from rockcat.errors import input_errors_only
from rockcat.plugin import ScanProblem, Source, scan_guarded
from rockcat.plugins.sources.mer import IMAGE_TYPES, PRODUCT_RE as MER_PRODUCT_RE, XYZ_TYPE as MER_XYZ_TYPE
from rockcat.plugins.sources import pds4_product
from rockcat.plugins.sources.pds3_product import (PINHOLE_MODELS, data_file, group, image_layout, label_meta,
                                                  load_scene, num, read_label)
from rockcat.scene import Scene, file_stats, hash_files, recorded_scenes_under

VERSION = "1.1"
(MER_IMAGE_TYPE,) = IMAGE_TYPES  # the one MER picture type the mer source reads (FFL)
SAME_CENTRE_M = 1e-3  # XYZ and picture share a camera model: centres this close (m) ...
SAME_AXIS = 1e-3      # ... and axes this close (unit vectors)


class _Product:
    """One PDS3 or PDS4 image product as its label describes it (nothing of its data read)."""

    def __init__(self, root: Path, label: Path):
        self.label = label
        if label.suffix.lower() == ".xml":
            self._pds4(root, label)
        else:
            self.meta = read_label(label).metadata
            image = self.meta.get("IMAGE")
            derived = str(group(self.meta, "DERIVED_IMAGE").get("DERIVED_IMAGE_TYPE", "IMAGE")).strip('"').upper()
            # None: a table, a document, a range or normals map: not a picture of the scene
            self.kind = {"IMAGE": "picture", "XYZ_MAP": "xyz"}.get(derived) if hasattr(image, "get") else None
            self.exposure = _exposure(self.meta, label) if hasattr(image, "get") else None
            if self.kind is None:
                return
            self.data_file, offset = data_file(label, self.meta, root)
            _, self.shape = image_layout(label, self.meta, self.data_file, offset)  # (bands, lines, samples)
        if self.kind is None:
            return
        self.info = label_meta(label, self.meta)
        self.info["mission"] = self.exposure[0]
        g = group(self.meta, "GEOMETRIC_CAMERA_MODEL")
        self.model_type = str(g.get("MODEL_TYPE", "")).strip('"').upper() if g else ""

    def _pds4(self, root: Path, label: Path) -> None:
        """Read a PDS4 label: a picture when it is an observational product with an integer
        image array that is no derived map (XYZ, mask, slope, ...: not read yet)."""
        doc = pds4_product.parse(label)
        self.meta = pds4_product.label_metadata(label, doc) if pds4_product.is_product(doc) else {}
        image = self.meta.get("IMAGE")
        derived = group(self.meta, "DERIVED_IMAGE").get("DERIVED_IMAGE_TYPE", "IMAGE")
        self.kind = "picture" if image is not None and image["dtype"] is not None and derived == "IMAGE" else None
        self.exposure = _exposure(self.meta, label) if image is not None else None
        if self.kind is None:
            return
        self.data_file, _ = pds4_product.data_file(label, self.meta, root)
        self.shape = (image["BANDS"], image["LINES"], image["LINE_SAMPLES"])

    def preference(self) -> tuple:
        """Sort key of a picture among its exposure's products, best last."""
        linearized = str(self.meta.get("GEOMETRY_PROJECTION_TYPE", "")).strip('"').upper() == "LINEARIZED"
        return (linearized, self.info["camera"] is not None, self.shape[1] * self.shape[2], self.shape[0] == 3,
                self.info["product_id"])

    def inputs(self) -> list[Path]:
        return [self.label] + ([self.data_file] if self.data_file.resolve() != self.label.resolve() else [])


def _exposure(meta: dict, label: Path) -> tuple[str, str, str]:
    """Return the exposure of an image product: its instrument host ("PDS" when the label
    names none), instrument and spacecraft clock (the label's path when it gives none)."""
    sclk = meta.get("SPACECRAFT_CLOCK_START_COUNT")
    return (str(meta.get("INSTRUMENT_HOST_ID", "PDS")).strip('"'), str(meta.get("INSTRUMENT_ID", "")).strip('"'),
            str(num(sclk)).strip('"') if sclk is not None else str(label))


def _same_geometry(a: _Product, b: _Product) -> bool:
    """Return whether XYZ product ``b`` is in the geometry of picture ``a``: same size and,
    where both give a camera model, the same centre and axis."""
    if a.shape[1:] != b.shape[1:]:
        return False
    ca, cb = a.info["camera"], b.info["camera"]
    if ca is None or cb is None:
        return True
    return (np.abs(np.subtract(ca["c"], cb["c"])).max() <= SAME_CENTRE_M
            and np.abs(np.subtract(ca["a"], cb["a"])).max() <= SAME_AXIS)


LABEL_RANK = {".IMG": 0, ".LBL": 1, ".XML": 2}  # of a product's files, the label read: PDS4, detached, attached


def _mer_exposure(m) -> tuple:
    """Return the exposure of a MER product ID match: spacecraft, camera, clock, eye."""
    return tuple(m.group(k).upper() for k in ("sc", "cam", "sclk", "eye"))


def _candidates(files: list[Path]) -> list[Path]:
    """Return the label of every PDS3 or PDS4 product under the root that the ``mer``
    source does not read (MER FFL and XYL products, and every other MER product of an
    exposure that has an FFL): a PDS4 ``.xml`` wins over the data file beside it (which
    may carry an embedded ODL label too), a detached ``.LBL`` over the data file it
    points at. A MER exposure without an FFL (an archive of EDRs) is read here."""
    mer = {f: MER_PRODUCT_RE.match(f.stem) for f in files}
    with_ffl = {_mer_exposure(m) for m in mer.values() if m and m.group("type").upper() == MER_IMAGE_TYPE}
    table: dict[tuple, Path] = {}
    for f in files:
        suffix = f.suffix.upper()
        if suffix not in LABEL_RANK or f.name.startswith("."):
            continue
        m = mer[f]
        if m and (m.group("type").upper() in (MER_IMAGE_TYPE, MER_XYZ_TYPE) or _mer_exposure(m) in with_ffl):
            continue
        key = (f.parent, f.stem.lower())
        if key not in table or LABEL_RANK[suffix] > LABEL_RANK[table[key].suffix.upper()]:
            table[key] = f
    return sorted(table.values())


#: how a PDS label begins (within its first bytes): a PDS3 / ODL label's first keyword
#: or SFDU, a PDS4 label's namespace; a file named .IMG, .LBL or .xml without them is
#: not a PDS product (a VICAR-only image, a disk image, an application's XML) and is left
#: to other readers without a word
PDS3_MARKS = (b"PDS_VERSION_ID", b"ODL_VERSION_ID", b"CCSD3Z")
PDS4_MARKS = (b"pds.nasa.gov/pds4", b"Product_Observational")
SNIFF_BYTES = 4096


def _looks_like_pds(label: Path) -> bool:
    """Return whether ``label`` begins as a PDS3 or PDS4 label does (unreadable files
    count as PDS, so that their problem is reported)."""
    try:
        with open(label, "rb") as f:
            head = f.read(SNIFF_BYTES)
    except OSError:
        return True
    marks = PDS4_MARKS if label.suffix.lower() == ".xml" else PDS3_MARKS
    return any(m in head for m in marks)


def scan(root: Path, files: list[Path]) -> Iterable[Scene | ScanProblem]:
    """Yield a scene per exposure of the PDS3 and PDS4 camera products under ``root``.
    An exposure whose labels are all as an earlier run of this version recorded them
    (each one's size and modification time, none added or gone) is that run's scene,
    its labels not parsed again (:func:`rockcat.scene.recorded_scenes_under`)."""
    labels = _candidates(files)
    reused = _unchanged_exposures(root, labels)
    known = {root / rel for s in reused.values() for rel in s.meta["exposure_labels"]}
    products: dict[tuple, list[_Product]] = {}

    def read(label: Path) -> Iterable[ScanProblem]:
        """Parse ``label`` into its exposure's products; yield its problem, if any."""
        got = scan_guarded(label, "pds", "image", "label", lambda: _Product(root, label))
        if isinstance(got, ScanProblem):
            yield got
        elif got.exposure is not None:
            products.setdefault(got.exposure, []).append(got)

    for label in labels:
        if label not in known and _looks_like_pds(label):
            yield from read(label)
    for exposure in sorted(set(products) & set(reused), key=str):  # a product added to, or changed in, a recorded exposure
        for rel in reused.pop(exposure).meta["exposure_labels"]:
            yield from read(root / rel)
    for exposure in sorted(set(products) | set(reused), key=str):
        if exposure in reused:
            yield reused[exposure]
            continue
        members = products[exposure]
        pictures = sorted((p for p in members if p.kind == "picture"), key=_Product.preference)
        if not pictures:
            continue
        best = pictures[-1]
        xyz = next((x for x in sorted((p for p in members if p.kind == "xyz"), key=lambda x: x.info["product_id"])
                    if _same_geometry(best, x)), None)
        yield _scene(root, best, [p.info["product_id"] for p in pictures[:-1]], xyz, members)


def _unchanged_exposures(root: Path, labels: list[Path]) -> dict[tuple, Scene]:
    """Return, by exposure, the scenes recorded under ``root`` by this version of the
    source whose inputs and exposure labels are all unchanged and still candidates."""
    now = {str(p.relative_to(root)): p for p in labels}
    out = {}
    for scene in recorded_scenes_under(root, SOURCE.name, VERSION):
        members = scene.meta.get("exposure_labels") or {}
        try:
            same = bool(members) and all(rel in now and list(file_stats([now[rel]])) == list(stats)
                                         for rel, stats in members.items())
        except OSError:
            same = False
        if same:
            out[tuple(scene.meta["exposure"])] = scene
    return out


def _scene(root: Path, img: _Product, others: list[str], xyz: _Product | None, members: list[_Product]) -> Scene:
    """Build the scene of a picture (and its XYZ product) from the labels alone; its
    meta records the exposure and the size and modification time of each of the
    exposure's labels (``members``), read or not, for the next scan."""
    info: dict[str, Any] = dict(img.info)
    info["exposure"] = list(img.exposure)
    info["exposure_labels"] = {str(p.label.relative_to(root)): list(file_stats([p.label])) for p in members}
    notes = []
    if others:
        notes.append(f"pds: {len(others)} other product(s) of this exposure left out: {', '.join(others[:5])}"
                     f"{' ...' if len(others) > 5 else ''}")
    if img.info["camera"] is None and img.model_type and img.model_type not in PINHOLE_MODELS:
        notes.append(f"pds: camera model {img.model_type} is not a pinhole model; run as a plain picture")
    elif img.model_type == "CAHVOR":
        notes.append("pds: CAHVOR camera model read as its pinhole part (CAHV)")
    inputs = img.inputs()
    if xyz is not None:
        inputs += xyz.inputs()
        info["xyz_product_id"] = xyz.info["product_id"]
    info["xyz_path"] = str(xyz.label.relative_to(root)) if xyz is not None else None
    info["notes"] = notes
    return Scene(scene_id=f"{info['mission']}:{info['product_id']}", kind="rover" if xyz is not None else "image",
                 source="pds", root=str(root), paths=tuple(str(p.relative_to(root)) for p in inputs),
                 input_hash=hash_files(inputs, names=tuple(sorted(info["exposure_labels"]))), meta=info)


@input_errors_only("product")
def load(scene: Scene) -> xr.Dataset:
    """Load a PDS3 camera scene (:func:`load_scene`), its notes in the state's."""
    ds = load_scene(scene)
    if scene.meta.get("notes"):
        ds.attrs["notes"] = [*ds.attrs.get("notes", []), *scene.meta["notes"]]
    return ds


SOURCE = Source(name="pds", version=VERSION, scan=scan, load=load,
                doc="other missions' PDS3 camera products (MSL ...): one scene per exposure, XYZ paired by geometry")
