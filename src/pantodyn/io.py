"""Atomic writing of result files: a file is either complete or absent, never half-written."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def write_atomic(path: str | os.PathLike, writer: Callable[[Path], None]) -> Path:
    """Write a file through ``writer(tmp_path)`` into a temporary sibling, then rename it.

    The rename is atomic on POSIX file systems, so readers never see a partial file and an
    exception inside ``writer`` leaves nothing behind.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp creates 0600; give the file normal permissions
    try:
        writer(tmp_path)
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path


def write_netcdf(dataset, path: str | os.PathLike) -> Path:
    """Write ``dataset`` (an ``xarray.Dataset``) to NetCDF-4 at ``path`` (h5netcdf), atomically."""
    return write_atomic(path, lambda tmp: dataset.to_netcdf(tmp, engine="h5netcdf"))


def write_figure(figure, path: str | os.PathLike, dpi: int = 120, close: bool = True) -> Path:
    """Save a matplotlib ``figure`` as PNG at ``path`` with ``dpi`` dots per inch, atomically;
    with ``close`` (default) the figure is closed afterwards, even if writing fails."""
    try:
        return write_atomic(path, lambda tmp: figure.savefig(tmp, format="png", dpi=dpi, bbox_inches="tight"))
    finally:
        if close:
            import matplotlib.pyplot as plt

            plt.close(figure)


def write_json(data, path: str | os.PathLike) -> Path:
    """Write ``data`` as JSON (indented, UTF-8) to ``path``, atomically."""
    return write_atomic(path, lambda tmp: tmp.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8"))
