"""Headless matplotlib (Agg) and the one way figures are saved.

``save`` writes ``figures/<name>.png`` and ``figures/<name>.svg`` atomically into a run
directory with pinned metadata (no software version or date in the PNG, no date and a
fixed hash salt in the SVG), so the same data gives the same bytes.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

_PNG_META = {"Software": None}
_SVG_META = {"Date": None, "Creator": None}
_DPI = 110
FORMATS = ("png", "svg")

__all__ = ["FORMATS", "plt", "save"]


def save(rundir, fig, name: str) -> None:
    with plt.rc_context({"svg.hashsalt": "cpg-biped", "svg.fonttype": "none"}):
        for fmt in FORMATS:
            meta = _PNG_META if fmt == "png" else _SVG_META
            with rundir.atomic_path(f"figures/{name}.{fmt}") as tmp:
                fig.savefig(tmp, format=fmt, dpi=_DPI, metadata=meta)
    plt.close(fig)
