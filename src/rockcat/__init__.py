"""rockcat: rock catalogues from rover image archives and TOF rock-pile captures.

The import namespace joins four folders of the repository: ``src/rockcat`` (core:
scene model, plugin registry, configuration, CLI), ``workflows/``
(``rockcat.workflows``), ``plugins/`` (``rockcat.plugins``) and ``catalog/``
(``rockcat.catalog``).
"""

__version__ = "0.1.0"
