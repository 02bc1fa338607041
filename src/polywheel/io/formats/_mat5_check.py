"""A structural check of MATLAB v5 files before scipy reads them.

scipy's reader trusts the type codes and sizes inside the file: a single
flipped byte in a data element's type makes it crash the interpreter
(segmentation fault) instead of raising. This walks the element tree --
tags, sizes, array flags, compressed elements (decompressed with a cap) --
and refuses anything scipy could not read safely.
"""

from __future__ import annotations

import struct
import zlib

from polywheel.io.errors import UnknownFormatError

__all__ = ["check_mat5"]

_MI_MATRIX = 14
_MI_COMPRESSED = 15
_MI_UINT32 = 6
_MI_INT32 = 5
_MI_INT8 = 1
#: miINT8 .. miUTF32 without the reserved codes 8, 10, 11.
_DATA_TYPES = {1, 2, 3, 4, 5, 6, 7, 9, 12, 13, 14, 16, 17, 18}
#: mxCELL .. mxUINT64 (and mxFUNCTION/mxOPAQUE, 16/17, which scipy reads as objects).
_CLASSES = set(range(1, 18)) - {5}
_ITEMSIZE = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8, 16: 1, 17: 2, 18: 4}
_CHAR, _NUMERIC = 4, range(6, 16)
_COMPLEX_FLAG = 0x0800
_MAX_DEPTH = 32
#: Decompressed data beyond this many times the file's size is refused (a zip bomb).
_MAX_INFLATE = 1 << 31


class _Bad(Exception):
    pass


def _elements(data: bytes, order: str, start: int, end: int):
    pos = start
    while pos < end:
        if end - pos < 8:
            if data[pos:end].strip(b"\0"):
                raise _Bad(f"truncated element tag at byte {pos}")
            return
        first, second = struct.unpack_from(order + "II", data, pos)
        if first >> 16:  # small data element: type in the low 16 bits, size in the high ones
            typ, size = first & 0xFFFF, first >> 16
            if size > 4:
                raise _Bad(f"small data element of {size} bytes at byte {pos}")
            yield typ, pos + 4, size
            pos += 8
            continue
        typ, size = first, second
        body = pos + 8
        if size > end - body:
            raise _Bad(f"element at byte {pos} claims {size} bytes, {end - body} remain")
        yield typ, body, size
        pos = body + size + ((-size) % 8 if typ != _MI_COMPRESSED else 0)


def _check_matrix(data: bytes, order: str, start: int, end: int, depth: int) -> None:
    if depth > _MAX_DEPTH:
        raise _Bad("arrays nested too deeply")
    parts = list(_elements(data, order, start, end))
    if not parts:
        return  # an empty matrix element
    typ, body, size = parts[0]
    if typ != _MI_UINT32 or size != 8:
        raise _Bad(f"array flags missing at byte {body}")
    (flags,) = struct.unpack_from(order + "I", data, body)
    mclass = flags & 0xFF
    if mclass not in _CLASSES:
        raise _Bad(f"unknown array class {mclass} at byte {body}")
    if len(parts) < 3 or parts[1][0] != _MI_INT32 or parts[2][0] != _MI_INT8:
        raise _Bad(f"array dimensions or name missing at byte {body}")
    if parts[1][2] % 4 or parts[1][2] < 8:
        raise _Bad(f"bad array dimensions at byte {parts[1][1]}")
    dims = struct.unpack_from(order + f"{parts[1][2] // 4}i", data, parts[1][1])
    if any(d < 0 for d in dims):
        raise _Bad(f"negative array dimension at byte {parts[1][1]}")
    for typ, body, size in parts[3:]:
        if typ not in _DATA_TYPES:
            raise _Bad(f"unknown data type {typ} at byte {body}")
        if typ == _MI_MATRIX:
            _check_matrix(data, order, body, body + size, depth + 1)
    if mclass in _NUMERIC or mclass == _CHAR:
        count = 1
        for d in dims:
            count *= d
        values = parts[3:]
        expected = 2 if flags & _COMPLEX_FLAG and mclass != _CHAR else 1
        if len(values) != expected:
            raise _Bad(f"array at byte {body} has {len(values)} data part(s), expected {expected}")
        for typ, at, size in values:
            if typ == _MI_MATRIX or typ not in _ITEMSIZE:
                raise _Bad(f"array data of type {typ} at byte {at}")
            if typ < 16 and size != count * _ITEMSIZE[typ]:
                raise _Bad(f"array data at byte {at} holds {size} bytes for {count} value(s)")


def _check_top(data: bytes, order: str, start: int, end: int, depth: int, budget: list[int]) -> None:
    for typ, body, size in _elements(data, order, start, end):
        if typ == _MI_MATRIX:
            _check_matrix(data, order, body, body + size, depth)
        elif typ == _MI_COMPRESSED:
            inflater = zlib.decompressobj()
            try:
                inner = inflater.decompress(data[body : body + size], budget[0])
            except zlib.error as exc:
                raise _Bad(f"damaged compressed element at byte {body} ({exc})") from exc
            if inflater.unconsumed_tail:
                raise _Bad("compressed data expands beyond the size limit")
            budget[0] -= len(inner)
            _check_top(inner, order, 0, len(inner), depth + 1, budget)
        else:
            raise _Bad(f"unexpected top-level element type {typ} at byte {body - 8}")


def check_mat5(data: bytes, src: str) -> None:
    """Raise :class:`UnknownFormatError` unless ``data`` is a structurally sound MATLAB v5 file."""
    if len(data) < 128:
        raise UnknownFormatError("not a readable MATLAB .mat file (shorter than its header)", source=src)
    marker = data[126:128]
    if marker == b"IM":
        order = "<"
    elif marker == b"MI":
        order = ">"
    elif data[:4] == b"\0\0\0\0" or data[:4] == b"MATL":
        raise UnknownFormatError("not a readable MATLAB .mat file (bad byte-order mark)", source=src)
    else:
        return  # v4 or something else: scipy decides (and raises)
    try:
        _check_top(data, order, 128, len(data), 0, [min(_MAX_INFLATE, 64 * len(data) + (1 << 24))])
    except (_Bad, struct.error) as exc:
        raise UnknownFormatError(f"not a readable MATLAB .mat file ({exc})", source=src) from exc
