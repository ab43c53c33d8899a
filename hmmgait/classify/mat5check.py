"""Structural check of a MATLAB level-5 .mat file before scipy reads it.

``scipy.io.loadmat`` trusts the sizes inside a .mat file: fuzzing found
damaged files (a few zeroed or flipped bytes in a struct's header) on
which it crashes the interpreter with a segmentation fault instead of
raising.  :func:`check_mat5` walks the file's element tree in pure Python
— every tag inside its parent, dimensions non-negative, struct field
tables consistent, numeric payloads of the size the dimensions announce,
sparse index tables in range — and raises ``ValueError`` on the first
inconsistency, so that only well-formed files reach the C reader.

Format: MATLAB "MAT-File Format" (level 5): a 128-byte header, then data
elements, each an 8-byte tag (type, byte count) or a 4-byte "small"
tag, payloads padded to 8 bytes; ``miCOMPRESSED`` holds one zlib-deflated
element; ``miMATRIX`` holds array flags, dimensions, name and the class's
sub-elements.
"""
from __future__ import annotations

import struct
import zlib
from math import prod

MI_INT8, MI_UINT8, MI_INT16, MI_UINT16, MI_INT32, MI_UINT32 = 1, 2, 3, 4, 5, 6
MI_SINGLE, MI_DOUBLE, MI_INT64, MI_UINT64 = 7, 9, 12, 13
MI_MATRIX, MI_COMPRESSED, MI_UTF8, MI_UTF16, MI_UTF32 = 14, 15, 16, 17, 18
_SIZE = {MI_INT8: 1, MI_UINT8: 1, MI_INT16: 2, MI_UINT16: 2, MI_INT32: 4, MI_UINT32: 4,
         MI_SINGLE: 4, MI_DOUBLE: 8, MI_INT64: 8, MI_UINT64: 8, MI_UTF8: 1, MI_UTF16: 2,
         MI_UTF32: 4}
MX_CELL, MX_STRUCT, MX_OBJECT, MX_CHAR, MX_SPARSE = 1, 2, 3, 4, 5
_NUMERIC = set(range(6, 16))               # double … uint64
#: Refuse (decompressed) files above this size: hmmgait's models are far smaller.
MAX_BYTES = 4 * 2 ** 30
_MAX_DEPTH = 64


class _Walker:
    def __init__(self, buf: bytes, endian: str):
        self.buf, self.e = buf, endian

    def tag(self, pos, end):
        """(type, nbytes, data start, next element) of the element at ``pos``."""
        if pos + 4 > end:
            raise ValueError(f"element tag at byte {pos} runs past its parent")
        first = struct.unpack_from(self.e + "I", self.buf, pos)[0]
        if first >> 16:                      # small data element: 2-byte size, 2-byte type
            n, typ = first >> 16, first & 0xFFFF
            if n > 4 or pos + 8 > end:
                raise ValueError(f"small element at byte {pos} is malformed")
            return typ, n, pos + 4, pos + 8
        if pos + 8 > end:
            raise ValueError(f"element tag at byte {pos} runs past its parent")
        typ, n = struct.unpack_from(self.e + "II", self.buf, pos)
        data = pos + 8
        if data + n > end:
            raise ValueError(f"element at byte {pos} declares {n} bytes, only "
                             f"{end - data} remain")
        nxt = data + n if typ == MI_COMPRESSED else data + n + (-n % 8)
        return typ, n, data, min(nxt, end)

    def ints(self, typ, n, data, fmt="i"):
        if typ not in (MI_INT32, MI_UINT32) or n % 4:
            raise ValueError(f"expected an int32 element at byte {data - 8}, got type {typ}")
        return struct.unpack_from(self.e + fmt * (n // 4), self.buf, data)

    def matrix(self, pos, end, depth):
        """Check the payload [pos, end) of one miMATRIX element."""
        if depth > _MAX_DEPTH:
            raise ValueError("arrays nested too deeply")
        if pos == end:
            return                           # an empty element (MATLAB's [] in a cell)
        typ, n, d, pos = self.tag(pos, end)
        if typ != MI_UINT32 or n != 8:
            raise ValueError(f"array flags at byte {d - 8} are malformed")
        flags = struct.unpack_from(self.e + "I", self.buf, d)[0]
        cls, complex_ = flags & 0xFF, bool(flags & 0x0800)
        typ, n, d, pos = self.tag(pos, end)
        dims = self.ints(typ, n, d)
        if len(dims) < 2 or min(dims) < 0:
            raise ValueError(f"array dimensions {dims} at byte {d - 8} are invalid")
        count = prod(dims)
        typ, n, d, pos = self.tag(pos, end)   # array name
        if typ not in (MI_INT8, MI_UINT8):
            raise ValueError(f"array name at byte {d - 8} has type {typ}")
        if cls in (MX_STRUCT, MX_OBJECT):
            if cls == MX_OBJECT:
                typ, n, d, pos = self.tag(pos, end)           # class name
            typ, n, d, pos = self.tag(pos, end)
            (flen,) = self.ints(typ, n, d) if n == 4 else (0,)
            typ, n, d, pos = self.tag(pos, end)
            if flen <= 0 or typ != MI_INT8 or n % flen:
                raise ValueError(f"struct field names at byte {d - 8} are malformed")
            self.children(pos, end, count * (n // flen), depth)
        elif cls == MX_CELL:
            self.children(pos, end, count, depth)
        elif cls == MX_SPARSE:
            self.sparse(pos, end, dims, complex_)
        elif cls in _NUMERIC or cls == MX_CHAR:
            for _ in range(2 if complex_ else 1):
                typ, n, d, pos = self.tag(pos, end)
                size = _SIZE.get(typ)
                if size is None:
                    raise ValueError(f"data at byte {d - 8} has unknown type {typ}")
                if typ != MI_UTF8 and n != count * size:
                    raise ValueError(f"array of {count} values at byte {d - 8} holds {n} "
                                     f"bytes of {size}-byte values")
        else:
            raise ValueError(f"array class {cls} is not supported")

    def children(self, pos, end, count, depth):
        if count > end - pos:                # every child takes at least one byte
            raise ValueError(f"{count} sub-arrays cannot fit in {end - pos} bytes")
        for _ in range(count):
            typ, n, d, pos = self.tag(pos, end)
            if typ != MI_MATRIX:
                raise ValueError(f"expected a sub-array at byte {d - 8}, got type {typ}")
            self.matrix(d, d + n, depth + 1)

    def sparse(self, pos, end, dims, complex_):
        nrows, ncols = dims[0], prod(dims[1:])
        typ, n, d, pos = self.tag(pos, end)
        ir = self.ints(typ, n, d)
        typ, n, d, pos = self.tag(pos, end)
        jc = self.ints(typ, n, d)
        if len(jc) != ncols + 1 or any(b < a for a, b in zip(jc, jc[1:])) or jc[0] < 0 \
                or jc[-1] > len(ir) or any(not 0 <= r < max(nrows, 1) for r in ir[:jc[-1]]):
            raise ValueError("sparse array index tables are inconsistent")
        for _ in range(2 if complex_ else 1):
            typ, n, d, pos = self.tag(pos, end)
            if typ not in _SIZE or n < jc[-1] * _SIZE[typ]:
                raise ValueError("sparse array values are missing")


def check_mat5(data: bytes) -> None:
    """Raise ``ValueError`` unless ``data`` is a structurally sound level-5 .mat file."""
    if len(data) < 128:
        raise ValueError("shorter than the 128-byte MAT-file header")
    if len(data) > MAX_BYTES:
        raise ValueError(f"larger than {MAX_BYTES} bytes")
    mark = data[126:128]
    if mark not in (b"IM", b"MI"):
        raise ValueError("no MAT-file level-5 endian mark in the header (a v7.3/HDF5 or "
                         "level-4 file is not supported)")
    endian = "<" if mark == b"IM" else ">"
    w = _Walker(data, endian)
    pos, end = 128, len(data)
    while pos < end:
        if end - pos < 8 and not data[pos:].strip(b"\0"):
            break                             # trailing padding
        typ, n, d, nxt = w.tag(pos, end)
        if typ == MI_COMPRESSED:
            try:
                z = zlib.decompressobj()
                inner = z.decompress(data[d:d + n], MAX_BYTES)
                if z.unconsumed_tail:
                    raise ValueError(f"a compressed variable is larger than {MAX_BYTES} bytes")
            except zlib.error as exc:
                raise ValueError(f"a compressed variable is damaged ({exc})") from None
            sub = _Walker(inner, endian)
            t2, n2, d2, _ = sub.tag(0, len(inner))
            if t2 != MI_MATRIX:
                raise ValueError(f"a compressed variable holds type {t2}, not an array")
            sub.matrix(d2, d2 + n2, 0)
        elif typ == MI_MATRIX:
            w.matrix(d, d + n, 0)
        else:
            raise ValueError(f"top-level element of type {typ} at byte {pos} is not an array")
        pos = nxt
