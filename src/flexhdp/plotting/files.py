"""Writing a figure: PNG, PDF or SVG, atomically and without timestamps.

Figures are drawn with matplotlib's object API on the Agg canvas (no pyplot, no global backend
change). Each file is rendered into memory and replaces its old version in one step, so a
reader never sees half a figure, and carries no creation date, so that redrawing a study gives
the same files.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

from flexhdp._validation import check_choice
from flexhdp.results import atomic_write

__all__ = ["FORMATS", "save_figure"]

#: The file formats a figure can be saved in.
FORMATS = ("png", "pdf", "svg")


def save_figure(
    fig: Figure, out_dir: str | os.PathLike[str], stem: str, formats: Sequence[str]
) -> list[Path]:
    """Save ``fig`` as ``out_dir/stem.<fmt>`` for each format, atomically.

    Returns
    -------
    list of Path
        The files written.
    """
    paths = []
    for fmt in formats:
        check_choice(fmt, "formats", "save_figure", FORMATS)
        buffer = io.BytesIO()
        # No timestamps in the files, so that rerunning gives identical figures.
        metadata = {"CreationDate": None} if fmt == "pdf" else {"Software": None}
        if fmt == "svg":
            metadata = {"Date": None}
        fig.savefig(buffer, format=fmt, dpi=150, bbox_inches="tight", metadata=metadata)
        path = Path(out_dir) / f"{stem}.{fmt}"
        with atomic_write(path, "wb") as fh:
            fh.write(buffer.getvalue())
        paths.append(path)
    return paths
