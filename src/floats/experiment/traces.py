"""A kept trace as bytes: the deterministic npz codec of the store's ``traces`` table.

Contract: :func:`encode_trace` turns a trace (a dict of 1-D numpy arrays) into npz bytes (one
deflated ``NAME.npy`` member per field, fixed zip dates) that depend only on the arrays: the
same trace gives the same bytes whenever it is written; :func:`decode_trace` reads such bytes
(and any ``numpy.savez_compressed`` archive) back into a dict of arrays, and
:func:`open_trace` reads them lazily, one array when it is asked for. No SQLite, no files:
the store, the executors and the report call it.
"""

from __future__ import annotations

import io
import re
import struct
import zlib
from collections.abc import Mapping

import numpy as np

__all__ = ["encode_trace", "decode_trace", "open_trace"]


_ZIP_LOCAL = struct.Struct("<IHHHHHIIIHH")
_ZIP_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")
_ZIP_END = struct.Struct("<IHHHHIIH")
_DOS_DATE = (1 << 5) | 1  # 1980-01-01 00:00, the zip epoch (the blob does not depend on when)


def _npy(a: np.ndarray) -> bytes:
    """``a`` in the .npy format, version 1.0 (what ``numpy.save`` writes for it)."""
    descr = np.lib.format.dtype_to_descr(a.dtype)
    d = f"{{'descr': {descr!r}, 'fortran_order': False, 'shape': {a.shape!r}, }}"
    h = (d + " " * (-(10 + len(d) + 1) % 64) + "\n").encode("latin1")
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(h)) + h + a.tobytes()


def encode_trace(trace: dict) -> bytes:
    """A trace (dict of 1-D arrays) as .npz bytes: a zip archive of one ``NAME.npy`` member per
    field, deflated (what ``numpy.savez_compressed`` writes, read back by ``numpy.load``), built
    directly: ``savez_compressed`` spent ~1 ms per trace in ``zipfile``'s bookkeeping and
    deflate level 6, this ~0.3 ms for the same size (float data barely compresses; level 1)."""
    arrays = {k: np.ascontiguousarray(v) for k, v in trace.items()}
    if (any(a.dtype.hasobject or a.ndim != 1 for a in arrays.values())
            or sum(a.nbytes for a in arrays.values()) > 1 << 30):  # no zip64 records here
        buf = io.BytesIO()  # not a trace of plain columns: the general writer
        np.savez_compressed(buf, **arrays)
        return buf.getvalue()
    parts: list[bytes] = []
    central: list[bytes] = []
    offset = 0
    for k, a in arrays.items():
        raw = _npy(a)
        comp = zlib.compress(raw, 1, -15)  # raw deflate, as zip stores it
        crc = zlib.crc32(raw)
        name = f"{k}.npy".encode()
        head = _ZIP_LOCAL.pack(0x04034B50, 20, 0, 8, 0, _DOS_DATE, crc, len(comp), len(raw),
                               len(name), 0)
        central.append(_ZIP_CENTRAL.pack(0x02014B50, 20, 20, 0, 8, 0, _DOS_DATE, crc,
                                         len(comp), len(raw), len(name), 0, 0, 0, 0, 0,
                                         offset) + name)
        parts += (head, name, comp)
        offset += len(head) + len(name) + len(comp)
    cd = b"".join(central)
    parts += (cd, _ZIP_END.pack(0x06054B50, 0, 0, len(central), len(central), len(cd), offset,
                                0))
    return b"".join(parts)


def decode_trace(blob: bytes) -> dict[str, np.ndarray]:
    """Every array of a stored trace (:func:`open_trace`, each read); raises on damage."""
    trace = open_trace(blob)
    return {k: trace[k] for k in trace}


# An .npy header as _npy writes it for a 1-D array: read without numpy.lib.format, whose
# header parser (ast.literal_eval) was most of the time of reading a trace's two arrays
_NPY_1D = re.compile(rb"\{'descr': '([<>|][a-zA-Z][0-9]*)', 'fortran_order': False, "
                     rb"'shape': \(([0-9]+),\), \} *\n")


class _LazyArrays(Mapping):
    """A trace's arrays by name, each read (``self._read(name)``) when first asked for and
    kept; ``self._names`` are the names it has (KeyError for another)."""

    def __init__(self, names):
        self._names = names
        self._arrays: dict = {}

    def __getitem__(self, name: str) -> np.ndarray:
        a = self._arrays.get(name)
        if a is None:
            if name not in self._names:
                raise KeyError(name)
            a = self._arrays[name] = self._read(name)
        return a

    def __contains__(self, name) -> bool:
        return name in self._names

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


class _Members(_LazyArrays):
    """The arrays of a trace blob that :func:`encode_trace` wrote: its zip directory read
    once, each member inflated, checked against its CRC-32 and size, and turned into an
    array when first asked for. Built by :func:`open_trace` only; a blob of another layout
    goes to ``numpy.load``."""

    def __init__(self, blob: bytes, members: dict):
        super().__init__(members)  # name -> (offset of the deflated data, its size, CRC, size)
        self._blob = blob

    def _read(self, name: str) -> np.ndarray:
        start, comp, crc, size = self._names[name]
        raw = zlib.decompress(self._blob[start:start + comp], -15)
        if len(raw) != size or zlib.crc32(raw) != crc:
            raise ValueError(f"trace member {name}.npy: bad CRC-32 or size")
        m = _NPY_1D.fullmatch(raw, 10, 10 + struct.unpack_from("<H", raw, 8)[0]) \
            if raw.startswith(b"\x93NUMPY\x01\x00") and len(raw) >= 10 else None
        if m is None:  # not as _npy writes it: numpy reads it (and says what is wrong)
            return np.lib.format.read_array(io.BytesIO(raw), allow_pickle=False)
        dtype, n = np.dtype(m.group(1).decode()), int(m.group(2))
        if dtype.hasobject or len(raw) - m.end() != n * dtype.itemsize:
            raise ValueError(f"trace member {name}.npy: not an array of its header")
        return np.frombuffer(raw, dtype, n, m.end()).copy()  # writeable, its own


class _NpzMembers(_LazyArrays):
    """:func:`open_trace` of an archive of another layout: ``numpy.load``'s."""

    def __init__(self, npz):
        super().__init__(npz.files)
        self._read = npz.__getitem__


def _members(blob: bytes) -> dict | None:
    """``{name: (data offset, deflated size, CRC-32, size)}`` of a zip archive laid out as
    :func:`encode_trace` writes it (deflated ``NAME.npy`` members, no archive comment, no
    zip64, no encryption, every local header matching the central one), else None."""
    if len(blob) < _ZIP_END.size:
        return None
    sig, _, _, n, n2, cd_size, cd_at, comment = _ZIP_END.unpack_from(blob, len(blob) - 22)
    if (sig != 0x06054B50 or comment or n != n2 or n == 0xFFFF
            or cd_at + cd_size != len(blob) - 22):
        return None
    out, at = {}, cd_at
    for _ in range(n):
        if at + _ZIP_CENTRAL.size > cd_at + cd_size:
            return None
        (sig, _, _, flags, method, _, _, crc, comp, size, n_name, n_extra, n_comment, _, _, _,
         local) = _ZIP_CENTRAL.unpack_from(blob, at)
        name = blob[at + _ZIP_CENTRAL.size:at + _ZIP_CENTRAL.size + n_name]
        at += _ZIP_CENTRAL.size + n_name + n_extra + n_comment
        if (sig != 0x02014B50 or flags & 0x69 or method != 8 or 0xFFFFFFFF in (comp, size)
                or not name.endswith(b".npy") or local + _ZIP_LOCAL.size > cd_at):
            return None
        (lsig, _, lflags, lmethod, _, _, lcrc, lcomp, lsize, ln_name,
         ln_extra) = _ZIP_LOCAL.unpack_from(blob, local)
        start = local + _ZIP_LOCAL.size + ln_name + ln_extra
        if (lsig != 0x04034B50 or (lflags, lmethod, lcrc, lcomp, lsize) !=
                (flags, method, crc, comp, size) or ln_name != n_name
                or blob[local + _ZIP_LOCAL.size:local + _ZIP_LOCAL.size + n_name] != name
                or start + comp > cd_at):
            return None
        try:
            key = name[:-4].decode("ascii")
        except UnicodeDecodeError:
            return None
        if key in out:
            return None
        out[key] = (start, comp, crc, size)
    return out if at == cd_at + cd_size else None


def open_trace(blob: bytes) -> Mapping[str, np.ndarray]:
    """A stored trace as a mapping of its arrays, each inflated when first read (a figure
    that needs ``x_m`` and ``y_m`` never pays for the other ten). A blob laid out as
    :func:`encode_trace` writes it is read directly (its directory with ``struct``, each
    member's header with a regular expression: a tenth of ``numpy.load``'s time); any other
    archive (``numpy.savez_compressed``'s) goes through ``numpy.load``. A damaged member
    raises ValueError (or numpy's error) when it is read; a blob that is not an archive
    raises at once."""
    members = _members(blob)
    if members is not None:
        return _Members(blob, members)
    z = np.load(io.BytesIO(blob), allow_pickle=False)
    if not hasattr(z, "files"):  # a bare .npy, not an archive of named arrays
        raise ValueError("a trace is an .npz archive")
    return _NpzMembers(z)
