"""Reading a stranger's ``result.npz`` without trusting it: headers first, data after.

An ``.npz`` is a zip of ``.npy`` members, each a small header (dtype, shape)
followed by the data, possibly deflated. A 4 MB member can declare and inflate
to 4 GiB, so :func:`member_headers` reads only the headers: the first bytes
of each member (inflating a few hundred bytes), the dtype and shape they
declare, and the sizes the zip directory records. The caller checks those
(kinds, shapes against each other, the total against the memory budget)
before a single array is read.
"""

from __future__ import annotations

import struct
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np
from numpy.typing import NDArray

from mrms.errors import ResultFileError

__all__ = ["Member", "check_is_npz", "map_members", "member_headers"]

_ZIP_MAGIC = b"PK\x03\x04"
_EMPTY_ZIP = b"PK\x05\x06"
_NPY_MAGIC = b"\x93NUMPY"
#: Longest ``.npy`` header read (numpy's own default for untrusted files).
_MAX_HEADER = 10_000


@dataclass(frozen=True)
class Member:
    """What one ``.npy`` member of an ``.npz`` declares."""

    name: str
    dtype: np.dtype
    shape: tuple[int, ...]
    #: Uncompressed size recorded in the zip directory [bytes].
    file_size: int
    #: Size of the header in front of the data [bytes].
    header_size: int

    @property
    def nbytes(self) -> int:
        """Bytes of data the header declares."""
        count = 1
        for d in self.shape:
            count *= d
        return count * self.dtype.itemsize


def _looks_like_text(head: bytes) -> bool:
    text = head.decode("utf-8", errors="ignore") if head else ""
    return bool(text) and len(text.encode()) >= len(head) - 3 and all(
        ch.isprintable() or ch in "\t\n\r\f" for ch in text)


def check_is_npz(fh: BinaryIO, path: Path) -> None:
    """Refuse a file that is not a zip archive, saying what it looks like instead."""
    try:
        fh.seek(0)
        head = fh.read(512)
        fh.seek(0)
    except OSError as exc:
        raise ResultFileError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if head.startswith((_ZIP_MAGIC, _EMPTY_ZIP)):
        return
    if not head:
        what = "an empty file"
    elif head.startswith(_NPY_MAGIC):
        what = "a single NumPy .npy array"
    elif head[:1] == b"\x80" and head[1:2] in (b"\x02", b"\x03", b"\x04", b"\x05"):
        raise ResultFileError(f"{path}: holds object arrays or pickled data, which mrms never "
                              "reads (it is a Python pickle, not a NumPy .npz archive)")
    elif _looks_like_text(head):
        what = "a text file"
    else:
        what = "binary data of another kind"
    raise ResultFileError(f"{path}: not a result file: it is {what}, not a NumPy .npz archive "
                          "(mrms writes result.npz with `mrms run --out DIR`)")


def _header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path) -> Member:
    name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
    try:
        with zf.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            if version == (1, 0):
                shape, _fortran, dtype = np.lib.format.read_array_header_1_0(
                    fh, max_header_size=_MAX_HEADER)
            elif version in ((2, 0), (3, 0)):
                shape, _fortran, dtype = np.lib.format.read_array_header_2_0(
                    fh, max_header_size=_MAX_HEADER)
            else:
                raise ValueError(f"unsupported .npy format version {version}")
            header_size = fh.tell()
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, RuntimeError) as exc:
        raise ResultFileError(f"{path}: member {info.filename!r} is not a valid .npy array "
                              f"({type(exc).__name__}: {exc})") from exc
    if dtype.hasobject:
        raise ResultFileError(f"{path}: holds object arrays or pickled data, which mrms never "
                              f"reads (member {info.filename!r}; results are plain numeric "
                              "arrays)")
    member = Member(name, dtype, tuple(int(d) for d in shape), int(info.file_size),
                    int(header_size))
    if member.file_size != member.header_size + member.nbytes:
        raise ResultFileError(
            f"{path}: array {name!r} declares shape {member.shape} ({member.nbytes} bytes of "
            f"{dtype}) but its zip entry holds {member.file_size - member.header_size} bytes; "
            "the file is truncated or was not written by numpy")
    return member


def member_headers(fh: BinaryIO, path: Path, *, max_members: int = 64) -> dict[str, Member]:
    """The ``.npy`` headers of every member of the ``.npz`` open as ``fh``; no data is read.

    Args:
        fh: The file, open for binary reading (left open, at an unspecified offset).
        path: Its name, for messages.

    Raises:
        ResultFileError: Not a zip archive, too many members, duplicated or
            unreadable members, object dtypes, sizes that do not match the
            headers.
    """
    check_is_npz(fh, path)
    try:
        with zipfile.ZipFile(fh) as zf:
            infos = zf.infolist()
            if len(infos) > max_members:
                raise ResultFileError(f"{path}: the archive has {len(infos)} members; a result "
                                      f"has about 15 (at most {max_members} are read)")
            members: dict[str, Member] = {}
            for info in infos:
                member = _header(zf, info, path)
                if member.name in members:
                    raise ResultFileError(f"{path}: member {info.filename!r} appears twice")
                members[member.name] = member
    except ResultFileError:
        raise
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
        raise ResultFileError(f"{path}: not a valid result file ({type(exc).__name__}: "
                              f"{exc})") from exc
    return members


def map_members(path: Path, names: tuple[str, ...]) -> dict[str, NDArray[np.float64]]:
    """Read-only memory maps of the uncompressed float64 members ``names`` of the ``.npz``
    at ``path`` (a streamed run's ``result.npz``): nothing is read into memory.

    Raises:
        ResultFileError: A member is missing, compressed, not float64 or Fortran-ordered.
    """
    out: dict[str, NDArray[np.float64]] = {}
    try:
        with open(path, "rb") as fh, zipfile.ZipFile(fh) as zf:
            for name in names:
                info = zf.getinfo(f"{name}.npy")
                if info.compress_type != zipfile.ZIP_STORED:
                    raise ResultFileError(f"{path}: member {name!r} is compressed; only "
                                          "stored members are mapped")
                fh.seek(info.header_offset)
                local = fh.read(30)
                if local[:4] != _ZIP_MAGIC:
                    raise ResultFileError(f"{path}: member {name!r} has no local zip header")
                n_name, n_extra = struct.unpack("<HH", local[26:30])
                fh.seek(info.header_offset + 30 + n_name + n_extra)
                version = np.lib.format.read_magic(fh)
                read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                        else np.lib.format.read_array_header_2_0)
                shape, fortran, dtype = read(fh, max_header_size=_MAX_HEADER)
                if fortran or dtype != np.float64:
                    raise ResultFileError(f"{path}: member {name!r} is not a C-ordered float64 "
                                          "array")
                count = 1
                for d in shape:
                    count *= int(d)
                out[name] = (np.memmap(path, dtype=np.float64, mode="r", offset=fh.tell(),
                                       shape=tuple(shape)) if count
                             else np.zeros(shape))
    except ResultFileError:
        raise
    except (KeyError, OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ResultFileError(f"{path}: cannot map the streamed arrays ({type(exc).__name__}: "
                              f"{exc})") from exc
    return out
