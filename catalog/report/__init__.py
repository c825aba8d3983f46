"""``rockcat report``: a static web site of a catalogue, readable offline from the file
system (every script and style bundled, no server, no network).

Pages: an overview (``index.html``), the scene list with its filter (``scenes.html``),
one page per scene (``scene/``), size-frequency pages per site and overall (``sfd/``),
the TOF captures (``tof.html``) and the failures (``failures.html``). Re-running it
rewrites only what changed: ``manifest.json`` keeps a digest of every scene's record
(see ``rockcat.catalog.report.build``).
"""

from rockcat.catalog.report.build import ReportSummary, write_report

__all__ = ["ReportSummary", "write_report"]
