"""Marker files: CSV and NPZ round trips, C3D written with ezc3d read back in metres."""

from __future__ import annotations

import numpy as np
import pytest
from screw_motion import screw_markers

from workbench.errors import MarkerFileError
from workbench.measure import read_markers


def test_csv_and_npz_marker_files_round_trip(tmp_path):
    t = np.arange(0.0, 0.3, 0.01)
    pts = screw_markers(t)
    pts[3, 1] = np.nan
    labels = ["A", "B", "C", "D"]
    path = tmp_path / "m.csv"
    with open(path, "w") as fh:
        fh.write("time," + ",".join(f"{lab}_{c}" for lab in labels for c in "xyz") + "\n")
        for k in range(t.size):
            vals = ["" if np.isnan(v) else repr(float(v)) for v in pts[k].ravel()]
            fh.write(f"{float(t[k])!r}," + ",".join(vals) + "\n")
    data = read_markers(path)
    assert data.labels == tuple(labels)
    np.testing.assert_array_equal(data.points, pts)
    np.testing.assert_array_equal(data.time, t)
    np.savez(tmp_path / "m.npz", time=t, labels=np.array(labels), markers=pts)
    data = read_markers(tmp_path / "m.npz")
    np.testing.assert_array_equal(data.points, pts)
    markers, names = data.segments({"body": ["D", "A", "B"]})
    np.testing.assert_array_equal(markers["body"], pts[:, [3, 0, 1]])
    with pytest.raises(MarkerFileError, match=r"m.npz: no marker 'E' \(segment 'body'\)"):
        data.segments({"body": ["A", "B", "E"]})


def test_c3d_written_with_ezc3d_reads_back_in_metres(tmp_path):
    ezc3d = pytest.importorskip("ezc3d", reason="ezc3d (the c3d extra) is not installed")
    t = np.arange(0.0, 0.5, 0.01)
    pts = screw_markers(t)
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [100.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = ["A", "B", "C", "D"]
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    data = np.ones((4, 4, t.size))
    data[:3] = np.transpose(pts * 1e3, (2, 1, 0))
    data[:3, 2, 10:15] = np.nan  # marker C not seen
    c3d["data"]["points"] = data
    path = tmp_path / "walk.c3d"
    c3d.write(str(path))
    back = read_markers(path)
    assert back.labels == ("A", "B", "C", "D")
    np.testing.assert_allclose(back.time, t, atol=1e-12)
    seen = np.isfinite(back.points).all(axis=-1)
    assert not seen[10:15, 2].any() and seen.sum() == 4 * t.size - 5
    assert np.nanmax(np.abs(back.points - pts)) < 1e-6  # stored as float32 millimetres
    not_c3d = tmp_path / "notes.c3d"
    not_c3d.write_text("hello")
    with pytest.raises(MarkerFileError, match="notes.c3d: not a C3D file"):
        read_markers(not_c3d)
