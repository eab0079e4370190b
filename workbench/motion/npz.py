"""The NPZ file of a trajectory: writing, and reading it back checked (no Exudyn).

:func:`write_npz` writes format version :data:`FORMAT_VERSION`: the five arrays of
:data:`ARRAYS` (float64) and ``metadata``, a JSON object: ``format_version``, ``mechanism``
(its description, :func:`~workbench.model.mechanism_to_dict`), ``metadata`` (the
trajectory's provenance, :meth:`~workbench.motion.provenance.Provenance.to_dict`),
``versions`` (:func:`software_versions`), ``starts_at_assembly`` and ``checksum``:
``{"algorithm": "sha256", "arrays": …, "content": …}``, the SHA-256 over each array's name,
dtype, shape and bytes (little-endian float64, C order) in the order of :data:`ARRAYS`, and
of the canonical JSON (sorted keys, no spaces) of the rest of the metadata object.
:func:`read_npz` checks, in this order: the container (a readable file, a zip with exactly
the six NPY members, each member's local zip header against the central directory (the
compression method stored or deflated in both, the flags, CRC and sizes), their NPY headers
against their sizes, the zip CRCs); the metadata (JSON,
an object with the keys and value types of its format version); the arrays' dtypes
(float64); the checksums (version 2); the mechanism description
(:func:`~workbench.model.mechanism_from_dict`); the trajectory's ``metadata``, read as its
:class:`~workbench.motion.provenance.Provenance`. Anything else is refused in one line
naming the file (:class:`~workbench.errors.ResultFileError`), whatever the bytes. Version-1
files (no checksum) are read with the other checks; their provenance then says
``integrity="unchecked ..."``. What the arrays must be as a motion is checked by
:class:`~workbench.motion.Trajectory`, which reads and writes its files through here.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import struct
import zipfile
from dataclasses import dataclass
from typing import Any

import numpy as np

from workbench.errors import ResultFileError, WorkbenchError, one_line
from workbench.model import Mechanism, mechanism_from_dict, mechanism_to_dict
from workbench.motion.provenance import Provenance

__all__ = ["FORMAT_VERSION", "ARRAYS", "TrajectoryFile", "write_npz", "read_npz",
           "software_versions"]

#: Version of the NPZ files :func:`write_npz` writes. 2: the metadata holds a SHA-256
#: checksum of the arrays and of the metadata itself, and ``starts_at_assembly``. Version-1
#: files (no checksum) are still read; their loaded provenance says they were unchecked.
FORMAT_VERSION = 2

#: The arrays of a trajectory file, in this order (the checksum's order).
ARRAYS = ("time", "positions", "rotations", "velocities", "angular_velocities")

#: Largest NPY header read (numpy's own default limit).
_MAX_HEADER = 10000


#: Keys of the metadata document of each format version (all required in version 2).
_V2_KEYS = ("format_version", "mechanism", "metadata", "versions", "starts_at_assembly",
            "checksum")
_V1_KEYS = ("format_version", "mechanism", "metadata", "versions")




@dataclass(frozen=True)
class TrajectoryFile:
    """What :func:`read_npz` found in a file: checked as a file, not yet as a motion.

    Attributes
    ----------
    mechanism : Mechanism
        The mechanism description it holds.
    arrays : dict of str to ndarray
        The arrays of :data:`ARRAYS` (float64).
    provenance : Provenance
        The trajectory's provenance (version 1: with its ``integrity`` note).
    starts_at_assembly : bool
        Whether step 0 is declared the assembled configuration.
    shown : str
        The file's name as error messages show it.
    """

    mechanism: Mechanism
    arrays: dict[str, np.ndarray]
    provenance: Provenance
    starts_at_assembly: bool
    shown: str


def write_npz(path: str | os.PathLike, mechanism: Mechanism, arrays: dict[str, np.ndarray],
              provenance: Provenance, *, starts_at_assembly: bool) -> None:
    """Write a trajectory's file (module docstring).

    Parameters
    ----------
    path : path-like
        numpy adds ``.npz`` to a name without it.
    mechanism : Mechanism
        Its mechanism.
    arrays : dict of str to ndarray
        The arrays of :data:`ARRAYS`.
    provenance : Provenance
        The trajectory's provenance (its :meth:`~Provenance.to_dict` is written; its
        :attr:`~Provenance.extra` entries must be JSON values).
    starts_at_assembly : bool
        Whether step 0 is the assembled configuration.

    Raises
    ------
    ResultFileError
        The provenance cannot be written as JSON (the message names the file).
    """
    shown = _shown(os.fspath(path))
    arrays = {name: np.ascontiguousarray(arrays[name], dtype="<f8") for name in ARRAYS}
    doc = {
        "format_version": FORMAT_VERSION,
        "mechanism": mechanism_to_dict(mechanism),
        "metadata": provenance.to_dict(),
        "versions": software_versions(),
        "starts_at_assembly": bool(starts_at_assembly),
    }
    try:  # what read_npz will see: JSON types (tuples as lists, keys as strings)
        doc = json.loads(json.dumps(doc))
    except (TypeError, ValueError, RecursionError) as exc:
        raise ResultFileError(
            f"{shown}: the metadata cannot be saved as JSON ({one_line(exc)})") from None
    doc["checksum"] = {"algorithm": "sha256", "arrays": _arrays_digest(arrays),
                       "content": _content_digest(doc)}
    _savez(os.fspath(path), {**arrays, "metadata": np.array(json.dumps(doc))})


#: zlib level of the NPZ members: 1, not numpy's default 6 (``savez_compressed``): a run's
#: file was written in 0.09 s instead of 0.14 s and 2 % larger (the Evolution Door's 8001
#: steps, measured); float64 motion data barely compresses at any level.
NPZ_COMPRESS_LEVEL = 1


def _savez(path: str, arrays: dict[str, np.ndarray]) -> None:
    """``np.savez_compressed(path, **arrays)`` at :data:`NPZ_COMPRESS_LEVEL` (``.npz``
    added to a name without it, as numpy does)."""
    if not path.endswith(".npz"):
        path += ".npz"
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True,
                         compresslevel=NPZ_COMPRESS_LEVEL) as archive:
        for name, value in arrays.items():
            with archive.open(name + ".npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def read_npz(path: str | os.PathLike) -> TrajectoryFile:
    """Read a trajectory's file, checking everything a file can get wrong (module docstring).

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    TrajectoryFile
        Its mechanism, arrays and provenance.

    Raises
    ------
    ResultFileError
        One line naming the file and what is wrong; never another exception, whatever
        the bytes.
    """
    try:
        name = os.fspath(path)
    except TypeError:
        raise ResultFileError(
            f"path: expected a file name, got {type(path).__name__}") from None
    if not isinstance(name, str):
        name = os.fsdecode(name)
    shown = _shown(name)
    doc, arrays = _read_container(name, shown)
    try:
        return _from_document(doc, arrays, shown)
    except RecursionError:
        raise ResultFileError(f"{shown}: metadata: nested too deeply") from None


def _from_document(doc: Any, arrays: dict[str, np.ndarray], shown: str) -> TrajectoryFile:
    version, doc = _checked_document(doc, shown)
    if version >= 2:
        if _arrays_digest(arrays) != doc["checksum"]["arrays"]:
            raise ResultFileError(
                f"{shown}: the arrays do not match their checksum (changed or damaged "
                "after saving)")
        if _content_digest(doc) != doc["checksum"]["content"]:
            raise ResultFileError(
                f"{shown}: the metadata does not match its checksum (changed or damaged "
                "after saving)")
    try:
        mech = mechanism_from_dict(doc["mechanism"])
    except WorkbenchError as exc:
        text = " ".join(str(exc).split())[:300] or type(exc).__name__
        raise ResultFileError(f"{shown}: mechanism description: {text}") from None
    except RecursionError:
        raise
    except Exception as exc:  # the description reader must name its errors; be safe
        raise ResultFileError(
            f"{shown}: mechanism description: {one_line(exc, 300)}") from None
    try:
        provenance = Provenance.from_dict(doc.get("metadata", {}), "metadata")
    except WorkbenchError as exc:
        text = " ".join(str(exc).split())[:300]
        raise ResultFileError(f"{shown}: {text}") from None
    if version == 1:
        provenance = dataclasses.replace(provenance, integrity=(
            "unchecked: a format-version-1 file (no checksum); shapes, finite values, "
            "time and rotations were checked, not that the content is what was saved"))
    start = doc.get("starts_at_assembly") is True or provenance.starts_at_assembly
    return TrajectoryFile(mech, arrays, provenance, start, shown)


def _shown(path: str) -> str:
    """A file name for a one-line message: repr when empty or holding control characters,
    the middle of a name over 240 characters left out."""
    shown = path if path and path.isprintable() else repr(path)
    return shown if len(shown) <= 240 else f"{shown[:120]}...{shown[-100:]}"


def _canonical(doc: Any) -> bytes:
    """The canonical JSON text of ``doc`` (sorted keys, no spaces) as UTF-8."""
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=True).encode("utf-8")


def _arrays_digest(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 over each array's name, dtype, shape and bytes (little-endian float64, C order),
    in the order of :data:`ARRAYS`."""
    h = hashlib.sha256()
    for name in ARRAYS:
        a = np.ascontiguousarray(arrays[name], dtype="<f8")
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode("ascii"))
        h.update(a.tobytes())
    return h.hexdigest()


def _content_digest(doc: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of the metadata document without its ``checksum``."""
    return hashlib.sha256(_canonical({k: v for k, v in doc.items() if k != "checksum"})
                          ).hexdigest()


#: Compression methods a member may use: what numpy writes (deflated) and stored; any other
#: (BZIP2, LZMA, unknown numbers) is refused before its bytes are read.
_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflated"}

#: Bits of the zip "general purpose" flags a member may carry: 3 (sizes and CRC in a data
#: descriptor after the data) and 11 (UTF-8 name); encryption (bit 0) and the rest are refused.
_FLAGS = 0x0808


def _check_member_header(fh: Any, info: zipfile.ZipInfo, name: str, shown: str) -> None:
    """A member's local header agrees with its central-directory entry, so the CRC checked
    while reading covers the bytes as they are stored.

    The compression method must be stored or deflated in both headers and the same; the
    flags only those of :data:`_FLAGS`; without a data descriptor the local CRC and sizes
    must equal the central ones. (zipfile itself reads a member by its central entry and
    does not look at the local method: a local header naming an unknown method was loaded.)
    """
    method = info.compress_type
    if method not in _METHODS:
        raise ResultFileError(
            f"{shown}: {name}: compression method {method} is not one the workbench reads "
            "(stored or deflated), so its integrity cannot be checked")
    if info.flag_bits & ~_FLAGS:
        raise ResultFileError(
            f"{shown}: {name}: zip flags {info.flag_bits:#06x} (encrypted or an unknown "
            "feature): its integrity cannot be checked")
    fh.seek(info.header_offset)
    head = fh.read(30)
    if len(head) != 30 or head[:4] != b"PK\x03\x04":
        raise ResultFileError(f"{shown}: {name}: no local zip header where the central "
                              "directory puts it: the file is damaged")
    flags, local_method = struct.unpack_from("<HH", head, 6)
    crc, c_size, u_size = struct.unpack_from("<III", head, 14)
    if local_method != method:
        known = _METHODS.get(local_method, "unknown")
        raise ResultFileError(
            f"{shown}: {name}: the local header names compression method {local_method} "
            f"({known}), the central directory {method} ({_METHODS[method]}): the file is "
            "damaged or altered, its integrity cannot be checked")
    if flags != info.flag_bits:
        raise ResultFileError(
            f"{shown}: {name}: the local header's flags {flags:#06x} differ from the central "
            f"directory's {info.flag_bits:#06x}: the file is damaged or altered")
    if not flags & 0x08 and crc != info.CRC:
        raise ResultFileError(
            f"{shown}: {name}: the local header's CRC differs from the central directory's: "
            "the file is damaged or altered")
    if not flags & 0x08 and (c_size, u_size) != (0xFFFFFFFF, 0xFFFFFFFF) and (
            c_size, u_size) != (info.compress_size, info.file_size):
        raise ResultFileError(
            f"{shown}: {name}: the local header's sizes differ from the central directory's: "
            "the file is damaged or altered")


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, name: str, shown: str
                 ) -> np.ndarray:
    """One NPY member of the NPZ, its header checked against its size before reading."""
    fmt = np.lib.format
    with zf.open(info) as fh:
        version = fmt.read_magic(fh)
        if version == (1, 0):
            shape, fortran, dtype = fmt.read_array_header_1_0(fh, max_header_size=_MAX_HEADER)
        elif version == (2, 0):
            shape, fortran, dtype = fmt.read_array_header_2_0(fh, max_header_size=_MAX_HEADER)
        else:
            raise ResultFileError(f"{shown}: {name}: NPY format version {version} not read")
        if name == "metadata":
            if dtype.kind != "U" or shape != ():
                raise ResultFileError(
                    f"{shown}: metadata: expected a text (a 0-d unicode array), got "
                    f"dtype {dtype}, shape {shape}")
        elif dtype.kind != "f" or dtype.itemsize != 8:
            raise ResultFileError(f"{shown}: {name}: expected float64 values, got dtype {dtype}")
        nbytes = math.prod(shape) * dtype.itemsize
        if fh.tell() + nbytes != info.file_size:
            raise ResultFileError(
                f"{shown}: {name}: the array header (shape {shape}, {dtype}) does not match "
                f"the stored size ({info.file_size} bytes): the file is damaged")
        data = fh.read(nbytes)  # reading to the end checks the member's CRC
        if len(data) != nbytes:
            raise ResultFileError(f"{shown}: {name}: truncated array data")
    arr = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
    if name == "metadata":
        return arr
    return np.ascontiguousarray(arr, dtype=float)  # native float64, writable copy


def _read_container(path: str, shown: str) -> tuple[Any, dict[str, np.ndarray]]:
    """The parsed JSON metadata and the arrays of an NPZ trajectory file."""
    if os.path.isdir(path):
        raise ResultFileError(f"{shown}: not a workbench trajectory (a directory)")
    try:
        fh = open(path, "rb")
    except (OSError, ValueError) as exc:  # ValueError: an embedded NUL
        reason = getattr(exc, "strerror", None) or one_line(exc)
        raise ResultFileError(
            f"{shown}: not a workbench trajectory (cannot be read: {reason})") from None
    with fh:
        try:
            head = fh.read(6)
        except OSError as exc:
            raise ResultFileError(
                f"{shown}: not a workbench trajectory (cannot be read: {one_line(exc)})"
            ) from None
        if not head:
            raise ResultFileError(f"{shown}: not a workbench trajectory (an empty file)")
        if head == b"\x93NUMPY":
            raise ResultFileError(f"{shown}: not a workbench trajectory (a single .npy "
                                  "array, not an NPZ with its metadata)")
        if head[:2] != b"PK":
            raise ResultFileError(f"{shown}: not a workbench trajectory (not an NPZ/zip file)")
        fh.seek(0)
        try:
            with zipfile.ZipFile(fh) as zf:
                infos = zf.infolist()
                names = [info.filename for info in infos]
                wanted = [f"{n}.npy" for n in (*ARRAYS, "metadata")]
                for member in wanted:
                    if names.count(member) != 1:
                        raise ResultFileError(
                            f"{shown}: not a workbench trajectory, or damaged ("
                            f"{'no' if member not in names else 'a duplicate'} member "
                            f"{member!r})")
                extra = sorted(set(names) - set(wanted))
                if extra:
                    raise ResultFileError(
                        f"{shown}: not a workbench trajectory, or damaged (unexpected member "
                        f"{extra[0][:60]!r})")
                by_name = {info.filename: info for info in infos}
                for member in wanted:  # before any member's bytes are read
                    _check_member_header(fh, by_name[member], member[:-4], shown)
                text = _read_member(zf, by_name["metadata.npy"], "metadata", shown)
                arrays = {n: _read_member(zf, by_name[f"{n}.npy"], n, shown) for n in ARRAYS}
        except ResultFileError:
            raise
        except RecursionError:
            raise ResultFileError(
                f"{shown}: not a workbench trajectory, or damaged (nested too deeply)") from None
        except Exception as exc:
            # zipfile, zlib and numpy's NPY header reader answer damaged bytes with many
            # types (BadZipFile, zlib.error, EOFError, struct.error, ValueError,
            # SyntaxError, tokenize.TokenError, NotImplementedError, UnicodeError, ...):
            # this block only reads the container, so each of them means a damaged file
            raise ResultFileError(f"{shown}: not a workbench trajectory, or damaged or "
                                  f"truncated ({one_line(exc)})") from None
    try:
        doc = json.loads(str(text[()]))
    except RecursionError:
        raise ResultFileError(f"{shown}: metadata: JSON nested too deeply") from None
    except ValueError as exc:
        raise ResultFileError(f"{shown}: metadata: not valid JSON ({one_line(exc)})") from None
    return doc, arrays


def _type_name(value: Any) -> str:
    """The JSON name of a parsed value's type."""
    return {dict: "an object", list: "a list", str: "a string", bool: "a boolean",
            int: "a number", float: "a number", type(None): "null"}.get(type(value),
                                                                    type(value).__name__)


def _checked_document(doc: Any, shown: str) -> tuple[int, dict[str, Any]]:
    """The format version and the metadata document, its structure checked."""
    if not isinstance(doc, dict):
        raise ResultFileError(f"{shown}: metadata: expected a JSON object, got {_type_name(doc)}")
    if "format_version" not in doc:
        raise ResultFileError(
            f"{shown}: not a workbench trajectory (no 'format_version' in its metadata)")
    version = doc["format_version"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise ResultFileError(
            f"{shown}: format_version: expected an integer, got {_type_name(version)}")
    if version > FORMAT_VERSION:
        raise ResultFileError(
            f"{shown}: format version {version} is newer than this workbench reads "
            f"({FORMAT_VERSION}); update the workbench")
    if version < 1:
        raise ResultFileError(f"{shown}: format version {version} does not exist")
    keys = _V2_KEYS if version == 2 else _V1_KEYS
    required = keys if version == 2 else ("format_version", "mechanism")
    for key in required:
        if key not in doc:
            raise ResultFileError(f"{shown}: metadata: no {key!r}")
    if version == 2:
        extra = sorted(set(doc) - set(keys))
        if extra:
            raise ResultFileError(f"{shown}: metadata: unknown key {extra[0][:60]!r}")
    for key, kind in (("mechanism", dict), ("metadata", dict), ("versions", dict),
                      ("starts_at_assembly", bool), ("checksum", dict)):
        if key in doc and not isinstance(doc[key], kind):
            raise ResultFileError(
                f"{shown}: {key}: expected {_type_name(kind())}, got {_type_name(doc[key])}")
    for key, value in doc.get("versions", {}).items():
        if not isinstance(value, str):
            raise ResultFileError(
                f"{shown}: versions[{key[:40]!r}]: expected a string, got {_type_name(value)}")
    if version == 2:
        check = doc["checksum"]
        if set(check) != {"algorithm", "arrays", "content"}:
            raise ResultFileError(
                f"{shown}: checksum: expected the keys algorithm, arrays, content, got "
                f"{', '.join(sorted(k[:40] for k in check)) or 'none'}")
        if check["algorithm"] != "sha256":
            raise ResultFileError(
                f"{shown}: checksum: algorithm {_short(check['algorithm'])} not known "
                "(expected 'sha256')")
        for key in ("arrays", "content"):
            digest = check[key]
            if not (isinstance(digest, str) and len(digest) == 64
                    and all(c in "0123456789abcdef" for c in digest)):
                raise ResultFileError(
                    f"{shown}: checksum.{key}: expected 64 hexadecimal digits, got "
                    f"{_short(digest)}")
    return version, doc


def _short(value: Any) -> str:
    """A parsed JSON value for a message, at most 40 characters."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def software_versions() -> dict[str, str]:
    """Versions of the software that writes a result file (workbench, numpy, scipy, Python,
    Exudyn from its package metadata: importing it is left to :mod:`workbench.bridge`).

    Returns
    -------
    dict of str to str
        Package name to version.
    """
    import platform

    import scipy

    from workbench import __version__

    out = {"workbench": __version__, "numpy": np.__version__, "scipy": scipy.__version__,
           "python": platform.python_version()}
    try:  # from the package metadata: only workbench.bridge imports Exudyn
        from importlib.metadata import version

        out["exudyn"] = version("exudyn")
    except Exception:  # pragma: no cover - exudyn is a dependency
        pass
    return out

