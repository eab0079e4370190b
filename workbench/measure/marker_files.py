"""Labelled marker trajectories from files: C3D (through ezc3d), CSV, NPZ.

:func:`read_markers` returns a :class:`MarkerData` (times, labels, points in metres, NaN
where a marker is not seen) whose :meth:`MarkerData.segments` picks the marker arrays of
segments by their labels, for :func:`workbench.measure.from_markers`. ``ezc3d`` (the optional
``c3d`` extra, ``pip install -e ".[c3d]"``) is imported only when a C3D file is read.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from workbench.errors import MarkerError, MarkerFileError

__all__ = ["MarkerData", "read_markers"]


@dataclass
class MarkerData:
    """Labelled marker trajectories read from a file (:func:`read_markers`).

    Attributes
    ----------
    time : ndarray, shape (M,)
        Frame times [s].
    labels : tuple of str
        The N marker labels.
    points : ndarray, shape (M, N, 3)
        Marker positions, global frame [m]; NaN where a marker is not seen.
    source : str
        The file read.
    """

    time: np.ndarray
    labels: tuple[str, ...]
    points: np.ndarray
    source: str = ""

    def segments(self, spec: Mapping[str, Sequence[str]]
                 ) -> tuple[dict[str, np.ndarray], dict[str, tuple[str, ...]]]:
        """The marker arrays of segments given by their labels.

        Parameters
        ----------
        spec : dict of str to sequence of str
            ``{segment: [label, ...]}``.

        Returns
        -------
        markers : dict of str to ndarray, shape (M, K, 3)
        names : dict of str to tuple of str

        Raises
        ------
        MarkerFileError
            A label not in the file (named with the file and the segment).
        MarkerError
            A segment with fewer than three labels.
        """
        out, names = {}, {}
        for seg, labels in spec.items():
            labels = tuple(labels)
            if len(labels) < 3:
                raise MarkerError(f"segment {seg!r}: {len(labels)} marker(s); a rigid pose "
                                  "needs at least 3")
            idx = []
            for lab in labels:
                if lab not in self.labels:
                    raise MarkerFileError(
                        f"{self.source}: no marker {lab!r} (segment {seg!r}); the file has "
                        f"{_label_list(self.labels)}")
                idx.append(self.labels.index(lab))
            out[seg] = self.points[:, idx]
            names[seg] = labels
        return out, names


def _label_list(labels: Sequence[str], limit: int = 12) -> str:
    shown = ", ".join(labels[:limit])
    return shown + (f", ... ({len(labels)} labels)" if len(labels) > limit else "")


#: Length units of C3D files and their factor to metres.
_UNITS = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "dm": 0.1, "in": 0.0254}


def read_markers(path: str | os.PathLike) -> MarkerData:
    """Read labelled marker trajectories from a C3D, CSV or NPZ file.

    Parameters
    ----------
    path : path-like
        ``.c3d``: read with ``ezc3d`` (``pip install -e ".[c3d]"``), POINT:LABELS,
        POINT:RATE, POINT:UNITS (converted to metres), points with a negative residual
        as not seen. ``.csv``: a header ``time, A_x, A_y, A_z, B_x, ...`` and one row per
        frame, metres, empty or ``nan`` where not seen. ``.npz``: arrays ``time`` (M,),
        ``labels`` (N,) and ``markers`` (M, N, 3) [m].

    Returns
    -------
    data : MarkerData

    Raises
    ------
    MarkerFileError
        The file cannot be read or is not of its kind (one line naming the file).
    """
    name = os.fspath(path)
    shown = name if name.isprintable() else repr(name)
    if not os.path.isfile(name):
        raise MarkerFileError(f"{shown}: no such marker file")
    ext = os.path.splitext(name)[1].lower()
    if ext == ".c3d":
        return _read_c3d(name, shown)
    if ext == ".csv":
        return _read_csv(name, shown)
    if ext == ".npz":
        return _read_npz(name, shown)
    raise MarkerFileError(f"{shown}: unknown marker file type {ext or '(none)'!r} (expected "
                          ".c3d, .csv or .npz)")


def _read_c3d(name: str, shown: str) -> MarkerData:
    with open(name, "rb") as fh:
        head = fh.read(2)
    if len(head) < 2 or head[1] != 0x50:  # byte 2 of every C3D file: 80 (0x50)
        raise MarkerFileError(f"{shown}: not a C3D file")
    try:
        import ezc3d
    except ImportError:
        raise MarkerFileError(f"{shown}: reading C3D needs ezc3d (pip install -e "
                              '".[c3d]")') from None
    try:
        c3d = ezc3d.c3d(name)
        params = c3d["parameters"]["POINT"]
        labels = tuple(str(x).strip() for x in params["LABELS"]["value"])
        rate = float(np.ravel(params["RATE"]["value"])[0])
        units = str(params["UNITS"]["value"][0]).strip().lower() if "UNITS" in params else "mm"
        pts = np.asarray(c3d["data"]["points"], dtype=float)  # (4, N, M)
        residual = c3d["data"]["meta_points"]["residuals"] if "meta_points" in c3d[
            "data"] else None
        first = int(c3d["header"]["points"]["first_frame"])
    except Exception as exc:  # noqa: BLE001 - ezc3d raises plain RuntimeErrors
        text = " ".join(str(exc).split())[:160] or type(exc).__name__
        raise MarkerFileError(f"{shown}: not a readable C3D file ({text})") from None
    if units not in _UNITS:
        raise MarkerFileError(f"{shown}: POINT:UNITS {units!r} not known (expected one of "
                              f"{', '.join(_UNITS)})")
    if not rate > 0:
        raise MarkerFileError(f"{shown}: POINT:RATE {rate!r} is not a sampling rate")
    xyz = np.transpose(pts[:3], (2, 1, 0)) * _UNITS[units]  # (M, N, 3)
    if residual is not None:
        res = np.transpose(np.asarray(residual, dtype=float)[0], (1, 0))
        xyz[res < 0] = np.nan
    m = xyz.shape[0]
    time = (first + np.arange(m)) / rate
    return MarkerData(time=time, labels=labels, points=xyz, source=shown)


def _read_csv(name: str, shown: str) -> MarkerData:
    try:
        with open(name, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeError, csv.Error) as exc:
        raise MarkerFileError(f"{shown}: cannot be read as CSV ({exc})") from None
    if not rows:
        raise MarkerFileError(f"{shown}: empty CSV file")
    header = [h.strip() for h in rows[0]]
    if len(header) < 4 or header[0].lower() != "time" or (len(header) - 1) % 3:
        raise MarkerFileError(f"{shown}: expected a header time, A_x, A_y, A_z, B_x, ...")
    labels = []
    for i in range(1, len(header), 3):
        base = [h[:-2] for h in header[i:i + 3]]
        axes = [h[-2:].lower() for h in header[i:i + 3]]
        if axes != ["_x", "_y", "_z"] or len(set(base)) != 1 or not base[0]:
            raise MarkerFileError(f"{shown}: columns {', '.join(header[i:i + 3])}: expected "
                                  "LABEL_x, LABEL_y, LABEL_z")
        labels.append(base[0])
    data = np.full((len(rows) - 1, len(header)), np.nan)
    for r, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise MarkerFileError(f"{shown}: row {r + 2} has {len(row)} values, expected "
                                  f"{len(header)}")
        for c, text in enumerate(row):
            text = text.strip()
            if text:
                try:
                    data[r, c] = float(text)
                except ValueError:
                    raise MarkerFileError(f"{shown}: row {r + 2}, column {header[c]}: not a "
                                          f"number ({text[:20]!r})") from None
    return MarkerData(time=data[:, 0], labels=tuple(labels),
                      points=data[:, 1:].reshape(len(data), -1, 3), source=shown)


def _read_npz(name: str, shown: str) -> MarkerData:
    try:
        with np.load(name, allow_pickle=False) as z:
            arrays = {k: z[k] for k in ("time", "labels", "markers") if k in z.files}
    except Exception as exc:  # noqa: BLE001 - zipfile/numpy raise many types on bad bytes
        text = " ".join(str(exc).split())[:160] or type(exc).__name__
        raise MarkerFileError(f"{shown}: not a readable NPZ file ({text})") from None
    missing = [k for k in ("time", "labels", "markers") if k not in arrays]
    if missing:
        raise MarkerFileError(f"{shown}: no array {missing[0]!r} (expected time, labels, "
                              "markers)")
    pts = arrays["markers"]
    if pts.dtype.kind not in "fiu" or pts.ndim != 3 or pts.shape[2] != 3:
        raise MarkerFileError(f"{shown}: markers: expected numbers of shape (M, N, 3), got "
                              f"{pts.shape}")
    labels = tuple(str(x) for x in np.ravel(arrays["labels"]))
    if len(labels) != pts.shape[1]:
        raise MarkerFileError(f"{shown}: {len(labels)} labels for {pts.shape[1]} markers")
    return MarkerData(time=np.asarray(arrays["time"], dtype=float).ravel(), labels=labels,
                      points=np.asarray(pts, dtype=float), source=shown)
