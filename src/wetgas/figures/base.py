"""Shared figure machinery: the packaged style, and atomic PNG + PDF output."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are files; never need a screen
import matplotlib.pyplot as plt  # noqa: E402

from wetgas.io.atomic import atomic_path  # noqa: E402

STYLE = Path(__file__).with_name("wetgas.mplstyle")


@contextmanager
def style():
    """Use the packaged wetgas matplotlib style inside a ``with`` block."""
    with plt.style.context(str(STYLE)):
        yield


def save(fig, out_dir: Path, name: str, formats=("png", "pdf")) -> list[Path]:
    """Save ``fig`` as ``out_dir/name.<fmt>``, each written to a temp file and renamed."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for fmt in formats:
        target = out_dir / f"{name}.{fmt}"
        with atomic_path(target) as tmp:
            fig.savefig(tmp, format=fmt)
        written.append(target)
    plt.close(fig)
    return written
