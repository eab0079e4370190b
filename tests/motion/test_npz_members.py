"""An NPZ member whose bytes cannot be verified is refused, naming the member (issue 26).

zipfile reads a member by its central-directory entry and never looks at the local header's
compression method: a local header naming an unknown method was loaded. The files here are
edited byte by byte at the offsets of the zip specification (PKWARE APPNOTE 4.3.7 and
4.3.12: the method at offset 8 of a local header, offset 10 of a central entry), found by
scanning the bytes, not through zipfile.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

import mechanisms
from workbench.errors import ResultFileError
from workbench.motion.npz import ARRAYS, read_npz, write_npz
from workbench.motion.provenance import Provenance

MEMBERS = [f"{name}.npy" for name in (*ARRAYS, "metadata")]


@pytest.fixture(scope="module")
def blob(tmp_path_factory) -> bytes:
    """The bytes of a small valid trajectory file (three steps of a four-bar, at rest)."""
    mech = mechanisms.build("four_bar")
    n_b, m = len(mech.bodies), 3
    arrays = {
        "time": np.arange(m) * 0.01,
        "positions": np.repeat(np.array([b.center_of_mass for b in mech.bodies])[None], m, 0),
        "rotations": np.broadcast_to(np.eye(3), (m, n_b, 3, 3)).copy(),
        "velocities": np.zeros((m, n_b, 3)),
        "angular_velocities": np.zeros((m, n_b, 3)),
    }
    path = tmp_path_factory.mktemp("npz") / "t.npz"
    write_npz(path, mech, arrays, Provenance(), starts_at_assembly=False)
    return path.read_bytes()


def _entries(blob: bytes) -> dict[str, tuple[int, int]]:
    """{member name: (offset of its central entry, offset of its local header)}."""
    out = {}
    i = blob.find(b"PK\x01\x02")
    while i >= 0:
        name_len = struct.unpack_from("<H", blob, i + 28)[0]
        local = struct.unpack_from("<I", blob, i + 42)[0]
        out[blob[i + 46 : i + 46 + name_len].decode()] = (i, local)
        i = blob.find(b"PK\x01\x02", i + 4)
    return out


def _with_method(blob: bytes, member: str, method: int, where: str) -> bytes:
    data = bytearray(blob)
    central, local = _entries(blob)[member]
    assert data[local : local + 4] == b"PK\x03\x04"
    if where in ("local", "both"):
        struct.pack_into("<H", data, local + 8, method)
    if where in ("central", "both"):
        struct.pack_into("<H", data, central + 10, method)
    return bytes(data)


def test_the_valid_file_loads(blob: bytes, tmp_path: Path) -> None:
    path = tmp_path / "ok.npz"
    path.write_bytes(blob)
    assert sorted(_entries(blob)) == sorted(MEMBERS)
    assert read_npz(path).arrays["time"].shape == (3,)


@pytest.mark.parametrize("member", MEMBERS)
@pytest.mark.parametrize("method", [1, 9, 12, 14, 93, 99, 0xFFFF])
@pytest.mark.parametrize("where", ["local", "central", "both"])
def test_unknown_method_refused_naming_the_member(blob: bytes, tmp_path: Path, member: str,
                                                  method: int, where: str) -> None:
    path = tmp_path / "edited.npz"
    path.write_bytes(_with_method(blob, member, method, where))
    with pytest.raises(ResultFileError) as info:
        read_npz(path)
    text = str(info.value)
    assert "\n" not in text and str(path) in text
    assert f": {member[:-4]}: " in text and str(method) in text


@pytest.mark.parametrize("member", MEMBERS)
def test_local_method_disagreeing_with_central_refused(blob: bytes, tmp_path: Path,
                                                       member: str) -> None:
    # the data stays deflated and its CRC right: only the local header says "stored"
    path = tmp_path / "edited.npz"
    path.write_bytes(_with_method(blob, member, 0, "local"))
    with pytest.raises(ResultFileError, match=rf": {member[:-4]}: the local header names "
                                              r"compression method 0"):
        read_npz(path)


def test_encrypted_flag_refused(blob: bytes, tmp_path: Path) -> None:
    data = bytearray(blob)
    central, local = _entries(blob)["positions.npy"]
    for offset in (local + 6, central + 8):
        data[offset] |= 0x01  # general purpose bit 0: encrypted
    path = tmp_path / "edited.npz"
    path.write_bytes(bytes(data))
    with pytest.raises(ResultFileError, match=r": positions: zip flags"):
        read_npz(path)


def test_written_file_is_numpys_npz_deflated(blob, tmp_path):
    """The file as numpy's own loader reads it (np.load, an independent reader), every
    member deflated (the level is the writer's: workbench.motion.npz.NPZ_COMPRESS_LEVEL)."""
    import json
    import zipfile

    path = tmp_path / "t.npz"
    path.write_bytes(blob)
    with zipfile.ZipFile(path) as archive:
        assert sorted(i.filename for i in archive.infolist()) == sorted(MEMBERS)
        assert {i.compress_type for i in archive.infolist()} == {zipfile.ZIP_DEFLATED}
    mech = mechanisms.build("four_bar")
    with np.load(path, allow_pickle=False) as data:
        assert data["positions"].shape == (3, len(mech.bodies), 3)
        assert data["time"].tolist() == pytest.approx([0.0, 0.01, 0.02])
        doc = json.loads(str(data["metadata"]))
    assert doc["mechanism"]["name"] == mech.name
    assert read_npz(path).arrays["time"].tolist() == pytest.approx([0.0, 0.01, 0.02])


def test_name_without_suffix_gets_npz_as_numpy_does(tmp_path):
    mech = mechanisms.build("four_bar")
    n_b = len(mech.bodies)
    arrays = {"time": np.array([0.0, 0.1]),
              "positions": np.zeros((2, n_b, 3)),
              "rotations": np.broadcast_to(np.eye(3), (2, n_b, 3, 3)).copy(),
              "velocities": np.zeros((2, n_b, 3)), "angular_velocities": np.zeros((2, n_b, 3))}
    write_npz(tmp_path / "run", mech, arrays, Provenance(), starts_at_assembly=False)
    assert (tmp_path / "run.npz").is_file() and not (tmp_path / "run").exists()
