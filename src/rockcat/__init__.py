"""rockcat: rock catalogues from rover image archives and TOF rock-pile captures.

The import namespace joins four folders of the repository: ``src/rockcat`` (core:
scene model, plugin registry, configuration, CLI), ``workflows/``
(``rockcat.workflows``), ``plugins/`` (``rockcat.plugins``) and ``catalog/``
(``rockcat.catalog``).
"""

import os as _os

# Open3D bundles an older TBB than numba's TBB layer accepts; use numba's own
# OpenMP layer instead of probing TBB.
_os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

__version__ = "0.1.0"
