"""Lossless PNG of a label image, fast: the image's runs of equal bytes coded in one pass.

A label image (0 background, 1..4 a lane line) is almost all zeros: 1.4 % of the CULane frame is
paint. zlib, at any level, still scans every byte of the 1 MB frame (1.4-1.9 ms); this encoder
walks the frame eight zero bytes at a time and codes each run of one value as a literal and
distance-1 matches with deflate's fixed Huffman codes (RFC 1951, 3.2.6), the Adler-32 of the
zlib stream (RFC 1950) from the runs in closed form: 0.1-0.2 ms a frame, a file a few kB larger
than zlib's. Any PNG decoder reads it back byte for byte (tests/bags/test_png.py).
"""

from __future__ import annotations

import functools
import struct
import zlib

import numpy as np

from hybridtrack.jit import jit


def _reversed(code: int, bits: int) -> int:
    """A Huffman code's bits in the order deflate packs them (its first bit lowest)."""
    return int(f"{code:0{bits}b}"[::-1], 2)


def _fixed_tables() -> tuple[np.ndarray, ...]:
    """Deflate's fixed literal/length codes (reversed, with their lengths) and, for every match
    length 3..258, its symbol and extra bits."""
    code = np.zeros(288, dtype=np.int64)
    size = np.zeros(288, dtype=np.int64)
    for sym in range(288):
        if sym < 144:
            c, n = 0x30 + sym, 8
        elif sym < 256:
            c, n = 0x190 + sym - 144, 9
        elif sym < 280:
            c, n = sym - 256, 7
        else:
            c, n = 0xC0 + sym - 280, 8
        code[sym], size[sym] = _reversed(c, n), n
    bases = [3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163,
             195, 227, 258]
    extra = [0] * 8 + [1] * 4 + [2] * 4 + [3] * 4 + [4] * 4 + [5] * 4 + [0]
    len_sym = np.zeros(259, dtype=np.int64)
    len_extra = np.zeros(259, dtype=np.int64)
    len_bits = np.zeros(259, dtype=np.int64)
    for i, (base, bits) in enumerate(zip(bases, extra, strict=True)):
        top = 259 if i == len(bases) - 1 else bases[i + 1]
        for length in range(base, top):
            len_sym[length], len_extra[length], len_bits[length] = 257 + i, length - base, bits
    return code, size, len_sym, len_extra, len_bits


_TABLES = _fixed_tables()
ADLER = 65521


@jit
def _adler_run(a, b, v, n):
    """Adler-32's two sums after ``n`` more bytes of value ``v``, in closed form: byte i adds v to
    a and the new a to b, so b grows by n a + v n (n + 1) / 2 and a by n v."""
    return (a + n * v) % ADLER, (b + n * a + v * (n * (n + 1) // 2)) % ADLER


@jit
def _emit(value, n, out, pos, acc, nbits, code, size, len_sym, len_extra, len_bits):
    """Codes a run of ``n`` bytes ``value``: a literal, then distance-1 matches (and a literal or
    two where fewer than three are left)."""
    acc |= code[value] << nbits
    nbits += size[value]
    left = n - 1
    while True:
        while nbits >= 8:
            out[pos] = acc & 255
            acc >>= 8
            nbits -= 8
            pos += 1
        if left <= 0:
            return pos, acc, nbits
        if left < 3:
            acc |= code[value] << nbits
            nbits += size[value]
            left -= 1
        elif left >= 4 * 258:  # four matches of 258 at once (each 13 bits: code 285, no extra bits, distance 1)
            m = code[285]
            acc |= (m | (m << 13) | (m << 26) | (m << 39)) << nbits  # nbits < 8 here: 59 bits at most
            nbits += 52
            left -= 4 * 258
        else:
            length = min(left, 258)
            sym = len_sym[length]
            acc |= code[sym] << nbits
            nbits += size[sym]
            acc |= len_extra[length] << nbits
            nbits += len_bits[length] + 5  # distance 1: code 0, five zero bits
            left -= length


@jit(nogil=True)  # runs on the recorder's encoding thread (bags/recorder.py)
def _deflate_runs(flat, words, height, width, code, size, len_sym, len_extra, len_bits, out):
    """The zlib body (one fixed-Huffman deflate block) of the PNG stream of a grey image, each row
    a filter byte 0 and its pixels. Returns the bytes written to ``out`` and the stream's Adler-32."""
    pos, acc, nbits = 0, 3, 3  # BFINAL 1, BTYPE 01 (fixed Huffman)
    a, b = 1, 0  # Adler-32's sums
    run_v, run_n = 0, 0
    for r in range(height + 1):
        last = r == height
        if not last and run_v == 0:  # the row's filter byte (0, none)
            run_n += 1
        else:
            a, b = _adler_run(a, b, run_v, run_n)  # the run ends: its Adler-32 terms, then its codes
            pos, acc, nbits = _emit(run_v, run_n, out, pos, acc, nbits, code, size, len_sym, len_extra, len_bits)
            if last:
                break
            run_v, run_n = 0, 1
        base, c = r * width, 0
        while c < width:
            k = base + c
            v = flat[k]
            if v == run_v:
                if k % 8 == 0:  # the run ahead, eight bytes at a time (zeros 64 at a time)
                    j, end = k // 8, k // 8 + (width - c) // 8
                    if v == 0:
                        while j + 8 <= end and (words[j] | words[j + 1] | words[j + 2] | words[j + 3]
                                                | words[j + 4] | words[j + 5] | words[j + 6] | words[j + 7]) == 0:
                            j += 8
                    same = np.uint64(v) * np.uint64(0x0101010101010101)
                    while j < end and words[j] == same:
                        j += 1
                    if j > k // 8:
                        run_n += 8 * (j - k // 8)
                        c += 8 * (j - k // 8)
                        continue
                run_n += 1
                c += 1
            else:
                a, b = _adler_run(a, b, run_v, run_n)
                pos, acc, nbits = _emit(run_v, run_n, out, pos, acc, nbits, code, size, len_sym, len_extra, len_bits)
                run_v, run_n = v, 1
                c += 1
    nbits += 7  # end of block: symbol 256, seven zero bits
    while nbits > 0:
        out[pos] = acc & 255
        acc >>= 8
        nbits -= 8
        pos += 1
    return pos, (b << 16) | a


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def _crc_table() -> np.ndarray:
    """CRC-32 (zlib's, the PNG chunks') one byte at a time: the table of RFC 1952, section 8."""
    table = np.zeros(256, dtype=np.int64)
    for n in range(256):
        c = n
        for _ in range(8):
            c = (0xEDB88320 ^ (c >> 1)) if c & 1 else c >> 1
        table[n] = c
    return table


_CRC = _crc_table()
_IEND = np.frombuffer(_chunk(b"IEND", b""), dtype=np.uint8)


@functools.lru_cache(maxsize=8)
def _head(height: int, width: int) -> np.ndarray:
    """A grey PNG's bytes before its image data: the signature, IHDR, then the IDAT chunk's length
    (filled in later), its type and the zlib header (deflate, 32 kB window, no dictionary)."""
    ihdr = _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
    return np.frombuffer(b"\x89PNG\r\n\x1a\n" + ihdr + b"\x00\x00\x00\x00IDAT\x78\x01", dtype=np.uint8)


@jit
def _crc32(data, start, end, table):
    c = 0xFFFFFFFF
    for i in range(start, end):
        c = table[(c ^ data[i]) & 255] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


@jit
def _put32(out, pos, value):  # big-endian, as PNG has it
    out[pos], out[pos + 1] = value >> 24, (value >> 16) & 255
    out[pos + 2], out[pos + 3] = (value >> 8) & 255, value & 255


@jit(nogil=True)  # the recorder's encoding thread: a batch of images in one call, one release of Python's lock
def _png_slots(pool, slots, rows, starts, head, iend, crc, code, size, len_sym, len_extra, len_bits, outs, sizes):
    """The PNG file of each image ``pool[slots[j]]`` written into ``outs[r]`` from ``starts[r]`` on,
    r = ``rows[j]``, its length into ``sizes[r]``."""
    height, width = pool.shape[1], pool.shape[2]
    for j in range(len(slots)):
        k, r = slots[j], rows[j]
        out, p = outs[r], starts[r]
        out[p : p + len(head)] = head
        body = p + len(head)
        flat = pool[k].reshape(-1)
        words = flat[: len(flat) // 8 * 8].view(np.uint64)
        n, adler = _deflate_runs(flat, words, height, width, code, size, len_sym, len_extra, len_bits, out[body:])
        _put32(out, body + n, adler)
        _put32(out, body - 10, n + 6)  # the IDAT chunk's length: zlib header, stream, Adler-32
        _put32(out, body + n + 4, _crc32(out, body - 6, body + n + 4, crc))  # over its type and data
        end = body + n + 8
        out[end : end + len(iend)] = iend
        sizes[r] = end + len(iend) - p


def png_bound(height: int, width: int) -> int:
    """The longest PNG file of an image of this size that this encoder writes (nine bits a byte at worst)."""
    return height * (width + 1) * 9 // 8 + 128


def encode_slots(pool: np.ndarray, slots: np.ndarray, rows: np.ndarray, starts: np.ndarray, outs: np.ndarray,
                 sizes: np.ndarray) -> None:
    """The PNG files of the images ``pool[slots]`` (a 3-D uint8 array, C order), each into its row
    ``rows[j]`` of ``outs`` from ``starts[row]`` on (each row ``png_bound`` longer than that), their
    lengths into ``sizes[row]``; the encoding runs without Python's lock."""
    _png_slots(pool, slots, rows, starts, _head(*pool.shape[1:]), _IEND, _CRC, *_TABLES, outs, sizes)


def encode_png(image: np.ndarray) -> bytes:
    """The PNG (8-bit grey) of a 2-D uint8 image, lossless."""
    if image.ndim != 2 or image.dtype != np.uint8 or 0 in image.shape:
        raise ValueError(f"a label image is a non-empty 2-D uint8 array, not {image.dtype} of shape {image.shape}")
    out, size = np.empty((1, png_bound(*image.shape)), dtype=np.uint8), np.zeros(1, dtype=np.int64)
    zero = np.zeros(1, dtype=np.int64)
    encode_slots(np.ascontiguousarray(image)[None], zero, zero, zero, out, size)
    return out[0, : size[0]].tobytes()


def _decode_table(code: np.ndarray, size: np.ndarray, bits: int) -> np.ndarray:
    """Symbol and code length for every ``bits``-bit window of a stream (LSB first) of fixed codes."""
    table = np.zeros((1 << bits, 2), dtype=np.int64)
    for sym in range(len(code)):
        for high in range(1 << (bits - size[sym])):
            table[code[sym] | (high << size[sym])] = sym, size[sym]
    return table


_LIT_TABLE = _decode_table(_TABLES[0], _TABLES[1], 9)
_LEN_BASE = np.array([3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131,
                      163, 195, 227, 258], dtype=np.int64)
_LEN_EXTRA = np.array([0] * 8 + [1] * 4 + [2] * 4 + [3] * 4 + [4] * 4 + [5] * 4 + [0], dtype=np.int64)
_DIST_BASE = np.array([1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537,
                       2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577], dtype=np.int64)
_DIST_EXTRA = np.array([0, 0, 0, 0] + [k // 2 for k in range(2, 28)], dtype=np.int64)
_DIST_CODE = np.array([_reversed(d, 5) for d in range(32)], dtype=np.int64)  # reversed 5-bit window -> code


@jit
def _bits(data, pos, n):
    """``n`` (<= 24) bits of ``data`` from bit ``pos``, LSB first (``data`` padded with four zero bytes)."""
    i = pos >> 3
    word = data[i] | (data[i + 1] << 8) | (data[i + 2] << 16) | (data[i + 3] << 24)
    return (word >> (pos & 7)) & ((1 << n) - 1)


@jit
def _inflate(data, start, end, out, lit_table, len_base, len_extra, dist_base, dist_extra, dist_code):
    """Inflates the raw deflate stream ``data[start:end]`` of stored and fixed-Huffman blocks into
    ``out``; returns the bytes written (-1 for a block of dynamic codes, another encoder's, which
    the caller decodes otherwise; -2 for a damaged stream) and the output's Adler-32."""
    pos, o, limit = start * 8, 0, end * 8
    a, b = 1, 0
    while True:
        if pos + 3 > limit:
            return -2, 0
        final, kind = _bits(data, pos, 1), _bits(data, pos + 1, 2)
        pos += 3
        if kind == 0:  # stored: to the byte, LEN, NLEN, LEN bytes
            pos = (pos + 7) // 8 * 8
            i = pos >> 3
            if i + 4 > end:
                return -2, 0
            n = data[i] | (data[i + 1] << 8)
            if (n ^ (data[i + 2] | (data[i + 3] << 8))) != 0xFFFF or i + 4 + n > end or o + n > len(out):
                return -2, 0
            for j in range(n):
                out[o + j] = data[i + 4 + j]
                a = (a + out[o + j]) % ADLER
                b = (b + a) % ADLER
            o += n
            pos = (i + 4 + n) * 8
        elif kind == 1:
            while True:
                if pos > limit:
                    return -2, 0
                sym, size = lit_table[_bits(data, pos, 9)]
                pos += size
                if sym < 256:
                    if o >= len(out):
                        return -2, 0
                    out[o] = sym
                    a = (a + sym) % ADLER
                    b = (b + a) % ADLER
                    o += 1
                elif sym == 256:
                    break
                else:
                    k = sym - 257
                    if k >= 29:
                        return -2, 0
                    length = len_base[k] + _bits(data, pos, len_extra[k])
                    pos += len_extra[k]
                    d = dist_code[_bits(data, pos, 5)]
                    pos += 5
                    if d >= 30:
                        return -2, 0
                    dist = dist_base[d] + _bits(data, pos, dist_extra[d])
                    pos += dist_extra[d]
                    if dist > o or o + length > len(out):
                        return -2, 0
                    if dist == 1:  # a run: its Adler-32 terms in closed form, as in the encoder
                        v = out[o - 1]
                        out[o : o + length] = v
                        a, b = _adler_run(a, b, v, length)
                    else:
                        for j in range(length):
                            out[o + j] = out[o - dist + j]
                            a = (a + out[o + j]) % ADLER
                            b = (b + a) % ADLER
                    o += length
        else:
            return (-1 if kind == 2 else -2), 0
        if final:
            return o, (b << 16) | a


def decode_png(data: bytes) -> np.ndarray | None:
    """The 2-D uint8 image of an 8-bit grey PNG whose rows are unfiltered and whose data is in
    stored or fixed-Huffman deflate blocks (as ``encode_png`` writes it), checked against its CRCs
    and Adler-32; None for any other PNG, which a general decoder then reads."""
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    pos, idat, header = 8, [], None
    while pos + 12 <= len(data):
        (n,) = struct.unpack_from(">I", data, pos)
        kind, body = data[pos + 4 : pos + 8], data[pos + 8 : pos + 8 + n]
        if len(body) < n or struct.unpack_from(">I", data, pos + 8 + n)[0] != zlib.crc32(kind + body):
            return None
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + n
    if header is None or header[2:] != (8, 0, 0, 0, 0) or not idat:
        return None
    width, height = header[0], header[1]
    stream = b"".join(idat)
    if len(stream) < 6 or stream[0] & 0x0F != 8 or (stream[0] << 8 | stream[1]) % 31 or stream[1] & 0x20:
        return None
    raw = np.frombuffer(stream + b"\x00" * 4, dtype=np.uint8).astype(np.int64)
    out = np.empty(height * (width + 1), dtype=np.uint8)
    n, adler = _inflate(raw, 2, len(stream) - 4, out, _LIT_TABLE, _LEN_BASE, _LEN_EXTRA, _DIST_BASE, _DIST_EXTRA,
                        _DIST_CODE)
    if n != len(out) or adler != struct.unpack(">I", stream[-4:])[0]:
        return None
    rows = out.reshape(height, width + 1)
    if rows[:, 0].any():  # a filtered row: for the general decoder
        return None
    return rows[:, 1:]
