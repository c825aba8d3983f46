"""A re-run over an unchanged archive: ``rockcat run`` against ``rockcat run --verify``.

    .venv/bin/python benchmarks/noop_rerun.py [--scenes 1000] [--mb 10] [--kind png|mer|pds] [--work DIR] [--keep]

Writes ``--scenes`` plain PNG pictures of about ``--mb`` MB each (one noise picture
encoded once; each copy made unique by bytes after its IEND chunk, which readers
ignore), or with ``--kind mer`` as many MER FFL + XYL pairs of 256 px (one synthetic
scene under unique product IDs; a scan parses their PDS3 labels), or with ``--kind pds``
as many MSL-style exposures of four products each (EDR, RDR, XYZ, range map: four
detached PDS3 labels an exposure), catalogues them as a run would record them (one scenes record per scene,
committed by the catalogue writer with the inputs' digests and stats as the scan
measured them, the records compacted as every run ends; the pixels are not processed,
which a no-op re-run never looks at),
then times, as separate processes and in this order:

* ``rockcat run`` (default: inputs whose size and modification time match the record
  are not read);
* ``rockcat run --verify`` (every byte read and hashed: the peer);

each must report "nothing to do". Printed: scenes, GB, seconds of each, and the
page cache state (the --verify run follows the others, so its files may be cached:
its time is a lower bound of a cold one).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def write_archive(root: Path, scenes: int, mb: float) -> int:
    """Write the pictures; return the bytes written."""
    import numpy as np
    from PIL import Image

    side = int((mb * 1e6 / 3) ** 0.5)
    rng = np.random.default_rng(0)
    first = root / "pic_00000.png"
    root.mkdir(parents=True, exist_ok=True)
    Image.fromarray(rng.integers(0, 256, (side, side, 3), dtype=np.uint8)).save(first, compress_level=0)
    data = first.read_bytes()
    total = len(data)
    for i in range(1, scenes):
        (root / f"pic_{i:05d}.png").write_bytes(data + f"rockcat-benchmark-copy-{i}".encode())
        total += len(data) + 30
    return total


def write_mer_archive(root: Path, scenes: int) -> int:
    """Write ``scenes`` MER FFL + XYL pairs (one 1024-px synthetic scene, copied under
    unique product IDs: the clock digits in the names and labels changed); return the
    bytes written."""
    from rockcat.synth.archive import write_rover

    work = root.parent / "render"
    info = write_rover(work, seed=1, size=256)
    ffl = Path(info["image"])
    pid = ffl.stem
    sclk = pid[2:11]
    pairs = [(ffl.read_bytes(), "FFL"), (ffl.with_name(pid.replace("FFL", "XYL") + ".IMG").read_bytes(), "XYL")]
    root.mkdir(parents=True, exist_ok=True)
    total = 0
    for i in range(scenes):
        new = f"{100_000_000 + i:09d}"
        for data, kind in pairs:
            name = pid.replace("FFL", kind).replace(sclk, new)
            out = data.replace(sclk.encode(), new.encode())  # same length: the labels' record counts hold
            (root / f"{name}.IMG").write_bytes(out)
            total += len(out)
    shutil.rmtree(work, ignore_errors=True)
    return total


def write_pds_archive(root: Path, scenes: int) -> int:
    """Write ``scenes`` MSL-style exposures of four PDS3 products each, with detached
    labels (tests/msl_products.py): a raw colour EDR, a linearized RDR, its XYZ and a
    range map, 64 px, under unique product IDs and clocks; return the bytes written."""
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository's test helpers
    from rockcat.synth.rover import render
    from tests.msl_products import write_product

    cam = render(1, 64).camera
    rng = np.random.default_rng(0)
    dn = rng.integers(100, 4000, (1, 64, 64)).astype(">i2")
    xyz = rng.normal(size=(3, 64, 64)).astype(">f4")
    for i in range(scenes):
        sub, pid, sclk = root / f"sol{i // 100:04d}", f"N{i:07d}", f"{600_000_000 + i}.0000"
        write_product(sub / f"{pid}_EDR.IMG", np.repeat(dn, 3, 0).astype(np.uint8), sample_type="UNSIGNED_INTEGER",
                      product_id=f"{pid}_EDR", camera=cam, projection="RAW", sclk=sclk)
        write_product(sub / f"{pid}_RDR.IMG", dn, sample_type="MSB_INTEGER", product_id=f"{pid}_RDR", camera=cam,
                      sclk=sclk)
        write_product(sub / f"{pid}_XYZ.IMG", xyz, sample_type="IEEE_REAL", product_id=f"{pid}_XYZ", camera=cam,
                      derived="XYZ_MAP", sclk=sclk)
        write_product(sub / f"{pid}_RNG.IMG", xyz[:1], sample_type="IEEE_REAL", product_id=f"{pid}_RNG",
                      camera=cam, derived="RANGE_MAP", sclk=sclk)
    return sum(f.stat().st_size for f in root.rglob("*") if f.is_file())


def catalogue_as_run(root: Path, catalog: Path) -> int:
    """Record every scene of ``root`` as ok, as a run's writer would; return the count."""
    from rockcat.catalog.compact import compact_scenes
    from rockcat.catalog.store import Catalog
    from rockcat.config import load_config
    from rockcat.process import SceneOutcome
    from rockcat.scan import scan_roots
    from rockcat.workflows import engine

    cfg = load_config(None)
    res = scan_roots([root], cfg.enabled_sources())
    run_id = engine.new_run_id()
    cat = Catalog(catalog)
    with cat.writer(run_id) as w:
        for s in res.scenes:
            engine.commit(w, SceneOutcome(s, "ok", None), cfg, None)
        compact_scenes(cat)  # as engine.execute ends every run
    return len(res.scenes)


def timed_run(root: Path, catalog: Path, *extra: str) -> float:
    exe = Path(sys.executable).with_name("rockcat")
    t0 = time.perf_counter()
    done = subprocess.run([str(exe), "run", str(root), "--catalog", str(catalog), "--no-progress", *extra],
                          capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if done.returncode != 0 or "nothing to do" not in done.stdout:
        raise SystemExit(f"rockcat run {' '.join(extra)}: exit {done.returncode}\n{done.stdout[-2000:]}{done.stderr[-2000:]}")
    return dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=1000)
    ap.add_argument("--mb", type=float, default=10.0)
    ap.add_argument("--work", type=Path, default=None)
    ap.add_argument("--keep", action="store_true")
    ap.add_argument("--kind", choices=("png", "mer", "pds"), default="png",
                    help="plain PNG pictures, MER FFL + XYL pairs or MSL-style exposures of four products (whose labels a scan parses)")
    a = ap.parse_args()
    work = a.work or Path(tempfile.mkdtemp(prefix="rockcat-noop-"))
    root, catalog = work / "archive", work / "catalog"
    try:
        t0 = time.perf_counter()
        writers = {"png": lambda: write_archive(root, a.scenes, a.mb), "mer": lambda: write_mer_archive(root, a.scenes),
                   "pds": lambda: write_pds_archive(root, a.scenes)}
        total = writers[a.kind]()
        t_write = time.perf_counter() - t0
        t0 = time.perf_counter()
        n = catalogue_as_run(root, catalog)
        t_cat = time.perf_counter() - t0
        fast = timed_run(root, catalog)
        verify = timed_run(root, catalog, "--verify")
        print("| kind | scenes | GB | write s | first scan + record s | rockcat run s | rockcat run --verify s |")
        print("|---|---|---|---|---|---|---|")
        print(f"| {a.kind} | {n} | {total / 1e9:.1f} | {t_write:.1f} | {t_cat:.1f} | {fast:.2f} | {verify:.2f} |")
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
