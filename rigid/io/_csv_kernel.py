"""Compiled parse of a CSV block of plain decimal numbers into float64 (numba, private;
:mod:`rigid.io._csv_blocks`).

The kernel reads the lines of a block (a cell's digits eight bytes at a time) and converts each
kept cell straight into its float64, correctly rounded (the value Python's ``float`` and pyarrow
give):

- a cell of at most 19 significant digits whose value and power of ten are exact doubles
  (significand <= 2**53, power within 1e±22) is one IEEE multiplication or division (Clinger's
  fast path);
- any other cell of at most 19 significant digits goes through the Eisel-Lemire algorithm: the
  significand times a 128-bit approximation of the power of ten, which either proves the
  rounded result or says it cannot (a halfway case, a wide error band, a subnormal or
  out-of-range result);
- what the two cannot settle (and a cell of more than 19 significant digits) is listed, and its
  text is converted by Python's ``float`` after the kernel (:func:`parse_block`).

Grammar of a cell: an optional sign, digits with at most one decimal mark (at least one digit),
an optional exponent (``e``/``E``, an optional sign, at least one digit); an empty cell is NaN,
as pyarrow's null.  Anything else in a block (a quote, a space, a letter, a blank or ragged
line, a lone carriage return, a text cell) makes the kernel give the block up, and the caller
parses it as before (pyarrow, then the tolerant reader that names the row): the kernel accepts
a subset of what pyarrow accepts, and gives the same values for it
(``tests/io/test_csv_kernel.py``).  :func:`parse_block` cuts a large block at line ends into
parts that the threads of a pool parse at once.
"""

from __future__ import annotations

from concurrent.futures import Executor

import numpy as np
from numba import njit, types
from numba.cpython.unsafe.numbers import trailing_zeros
from numba.extending import intrinsic

from rigid.io._pages import small_pages

__all__ = ["MIN_EXP10", "POW10_HI", "POW10_LO", "OK", "GIVE_UP", "FULL", "parse_lines", "parse_block"]

#: the powers of ten of the Eisel-Lemire table: 10**MIN_EXP10 ... 10**MAX_EXP10 (beyond them a
#: 19-digit significand is 0 or inf, which Python's ``float`` gives)
MIN_EXP10, MAX_EXP10 = -348, 347

#: the kernel's status: every line parsed / the block given up (the caller parses it otherwise)
#: / more cells for Python's float than the list has room for (the caller may try a longer list)
OK, GIVE_UP, FULL = 0, 1, 2
#: cells for Python's float that a part's first list has room for, and at most in all
SLOW_FIRST, SLOW_MAX = 1 << 10, 1 << 16


def _pow10_table() -> tuple[np.ndarray, np.ndarray]:
    """The 128-bit mantissas of 10**e, e = MIN_EXP10 ... MAX_EXP10, normalised to [2**127,
    2**128) and rounded down (exact integers: ``10**e`` for e >= 0, ``2**k // 10**-e`` below):
    the high and low 64 bits."""
    hi = np.empty(MAX_EXP10 - MIN_EXP10 + 1, np.uint64)
    lo = np.empty_like(hi)
    for i, e in enumerate(range(MIN_EXP10, MAX_EXP10 + 1)):
        if e >= 0:
            v = 10**e
            m = v << (128 - v.bit_length()) if v.bit_length() <= 128 else v >> (v.bit_length() - 128)
        else:
            d = 10**-e
            m = (1 << (d.bit_length() + 127)) // d  # in [2**127, 2**128): 2**(b-1) <= d < 2**b
        hi[i], lo[i] = m >> 64, m & ((1 << 64) - 1)
    return hi, lo


POW10_HI, POW10_LO = _pow10_table()
#: 1e0 ... 1e22: the powers of ten that are exact doubles
_EXACT_POW10 = np.array([10.0**k for k in range(23)])

_U32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_TWO53 = np.uint64(1 << 53)


@njit(cache=True, nogil=True, inline="always")
def _mul128(a, b):  # noqa: ANN001, ANN202 - numba kernel
    """The 128-bit product of two uint64: (high, low)."""
    a0, a1 = a & _U32, a >> _S32
    b0, b1 = b & _U32, b >> _S32
    p00, p01, p10, p11 = a0 * b0, a0 * b1, a1 * b0, a1 * b1
    mid = (p00 >> _S32) + (p01 & _U32) + (p10 & _U32)
    return p11 + (p01 >> _S32) + (p10 >> _S32) + (mid >> _S32), (mid << _S32) | (p00 & _U32)


@njit(cache=True, nogil=True)
def _eisel_lemire(man, exp10, pow_hi, pow_lo):  # noqa: ANN001, ANN202 - numba kernel
    """``man * 10**exp10`` (man > 0) correctly rounded to a normal double: (True, value), or
    (False, 0.0) when the 128-bit product cannot prove the rounding or the result is subnormal
    or out of range (then the exact conversion decides)."""
    if exp10 < MIN_EXP10 or exp10 > MAX_EXP10:
        return False, 0.0
    clz = 0
    for s in (32, 16, 8, 4, 2, 1):  # leading zeros; the significand normalised to bit 63
        if man < (np.uint64(1) << np.uint64(64 - s)):
            man = man << np.uint64(s)
            clz += s
    exp2 = ((217706 * exp10) >> 16) + 64 + 1023 - clz  # floor(exp10 * log2(10)) + ...
    k = exp10 - MIN_EXP10
    x_hi, x_lo = _mul128(man, pow_hi[k])
    mask = np.uint64(0x1FF)
    if (x_hi & mask) == mask and x_lo + man < man:  # the product's error could carry into x_hi
        y_hi, y_lo = _mul128(man, pow_lo[k])
        m_hi, m_lo = x_hi, x_lo + y_hi
        if m_lo < x_lo:
            m_hi += np.uint64(1)
        if (m_hi & mask) == mask and m_lo + np.uint64(1) == np.uint64(0) and y_lo + man < man:
            return False, 0.0
        x_hi, x_lo = m_hi, m_lo
    msb = x_hi >> np.uint64(63)
    mant = x_hi >> (msb + np.uint64(9))  # 54 bits
    exp2 -= 1 - np.int64(msb)
    if x_lo == 0 and (x_hi & mask) == 0 and (mant & np.uint64(3)) == np.uint64(1):
        return False, 0.0  # halfway between two doubles, as far as 128 bits can tell
    mant = (mant + (mant & np.uint64(1))) >> np.uint64(1)  # to 53 bits, to nearest
    if mant >> np.uint64(53):
        mant = mant >> np.uint64(1)
        exp2 += 1
    if exp2 <= 0 or exp2 >= 0x7FF:
        return False, 0.0
    return True, np.ldexp(np.float64(mant), exp2 - 1075)


@intrinsic
def _load8(typingctx, arr, idx):  # noqa: ANN001, ANN202 - numba intrinsic
    """Bytes ``idx .. idx + 7`` of a uint8 array as one little-endian uint64 (unaligned load;
    the caller keeps ``idx + 8 <= size``)."""
    sig = types.uint64(arr, idx)

    def codegen(context, builder, signature, args):  # noqa: ANN001, ANN202
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        ptr = builder.bitcast(builder.gep(data, [args[1]]), context.get_value_type(types.uint64).as_pointer())
        return builder.load(ptr, align=1)

    return sig, codegen


_HI4, _SIX = np.uint64(0xF0F0F0F0F0F0F0F0), np.uint64(0x0606060606060606)
_THREES, _ZEROS = np.uint64(0x3333333333333333), np.uint64(0x3030303030303030)
_SEVENS, _HIGH = np.uint64(0x7F7F7F7F7F7F7F7F), np.uint64(0x8080808080808080)
_LO8, _LO16 = np.uint64(0x00FF00FF00FF00FF), np.uint64(0x0000FFFF0000FFFF)
_POW10_INT = np.array([10**k for k in range(9)], np.uint64)


@njit(cache=True, nogil=True, inline="always")
def _digits(buf, i, w, digits, q, frac):  # noqa: ANN001, ANN202 - numba kernel
    """Read the run of decimal digits at ``buf[i]`` into the significand ``w`` (``digits``
    significant digits so far; leading zeros are not significant) and the exponent ``q`` (the
    value is ``w * 10**q``; ``frac``: the digits follow the decimal mark).  At most 19
    significant digits are kept; a nonzero digit dropped makes the value inexact.  Eight
    bytes at a time where the buffer allows (SWAR: the digits found by bit masks, their value by
    three multiplications), then byte by byte.  Returns (i, w, digits, q, exact, digits read)."""
    exact = True
    count = 0
    u3, u8, u16, u32 = np.uint64(3), np.uint64(8), np.uint64(16), np.uint64(32)
    while i + 8 <= buf.size:
        x = _load8(buf, i)
        not_digit = ((x & _HI4) ^ _THREES) | (((x + _SIX) & _HI4) ^ _THREES)  # a nonzero byte: not 0-9
        k = 8 if not_digit == 0 else np.int64(trailing_zeros(not_digit) >> u3)  # digits in these 8 bytes
        if k == 0:
            break
        y = (x - _ZEROS) << np.uint64(64 - 8 * k)  # the k digits' values, at the top: zeros before them
        sig = k
        if w == 0:  # leading zeros are not significant
            nonzero = (y + _SEVENS) & _HIGH
            sig = 0 if nonzero == 0 else 8 - np.int64(trailing_zeros(nonzero) >> u3)
        if digits + sig > 19:
            break  # the byte loop drops what does not fit
        y = (y * np.uint64(10) + (y >> u8)) & _LO8
        y = (y * np.uint64(100) + (y >> u16)) & _LO16
        y = (y * np.uint64(10000) + (y >> u32)) & np.uint64(0xFFFFFFFF)
        w = w * _POW10_INT[k] + y
        digits += sig
        if frac:
            q -= k
        i += k
        count += k
        if k < 8:
            return i, w, digits, q, exact, count
    while True:
        d = np.uint64(buf[i] - 48)
        if d > np.uint64(9):
            break
        count += 1
        if w == 0 and d == 0:
            if frac:
                q -= 1
        elif digits < 19:
            w = w * np.uint64(10) + d
            digits += 1
            if frac:
                q -= 1
        else:
            if not frac:
                q += 1
            if d != 0:
                exact = False
        i += 1
    return i, w, digits, q, exact, count


@njit(cache=True, nogil=True)
def parse_lines(buf, slot, delim, dec, out, at, slow, pow_hi, pow_lo):  # noqa: ANN001, ANN202 - numba kernel
    """Parse every line of ``buf`` (uint8: whole lines, the last one ending in a line feed,
    which every inner loop stops at: no loop tests the end of the buffer).

    ``slot[f]`` is the row of ``out`` that field ``f`` of a line goes to (-1: not kept); line
    ``k`` goes to column ``at + k`` of ``out``.  A kept cell the kernel cannot convert exactly is
    listed in ``slow`` (line, slot, start, end of its text).  Returns (status, lines, listed):
    :data:`GIVE_UP` as soon as the block holds anything outside the kernel's grammar, or more
    lines than ``out`` has room for; :data:`FULL` when there are more cells to list than
    ``slow`` has rows."""
    n = buf.size
    n_fields = slot.size
    room, cap_slow = out.shape[1] - at, slow.shape[0]
    nine = np.uint64(9)
    if n > 0 and buf[n - 1] != 10:
        return GIVE_UP, 0, 0
    i = 0
    r = 0
    n_slow = 0
    while i < n:
        c = buf[i]
        if r >= room or c == 10 or c == 13:  # no room, or a blank line
            return GIVE_UP, r, n_slow
        f = 0
        while True:
            j = slot[f]
            start = i
            if j < 0:  # a column not kept: skipped up to its end
                while True:
                    c = buf[i]
                    if c == delim or c == 10 or c == 13:
                        break
                    if c == 34:  # a quoted field: pyarrow's
                        return GIVE_UP, r, n_slow
                    i += 1
            else:
                c = buf[i]
                neg = c == 45
                if neg or c == 43:
                    i += 1
                i, w, digits, q, exact, read = _digits(buf, i, np.uint64(0), 0, 0, False)
                seen = read > 0  # any digit
                if buf[i] == dec:
                    i, w, digits, q, exact_frac, read = _digits(buf, i + 1, w, digits, q, True)
                    exact = exact and exact_frac
                    seen = seen or read > 0
                c = buf[i]
                if seen and (c == 101 or c == 69):  # an exponent
                    i += 1
                    c = buf[i]
                    eneg = c == 45
                    if eneg or c == 43:
                        i += 1
                    e = 0
                    edigits = 0
                    while True:
                        d = np.uint64(buf[i] - 48)
                        if d > nine:
                            break
                        if e < 100_000:
                            e = e * 10 + np.int64(d)
                        edigits += 1
                        i += 1
                    if edigits == 0:
                        return GIVE_UP, r, n_slow
                    if e >= 100_000:  # cut short: only Python's float() can say (0, inf, or a
                        exact = False  # number, when as many zeros stand beside the digits)
                    q += -e if eneg else e
                    c = buf[i]
                if c != delim and c != 10 and c != 13:
                    return GIVE_UP, r, n_slow  # a character outside the grammar
                if not seen:
                    if i > start:  # a sign or a decimal mark alone
                        return GIVE_UP, r, n_slow
                    out[j, at + r] = np.nan  # an empty cell: pyarrow's null
                else:
                    ok = exact
                    v = 0.0
                    if not exact:
                        pass
                    elif w == 0:
                        v = 0.0
                    elif w <= _TWO53 and -22 <= q <= 22:
                        v = np.float64(w)
                        v = v * _EXACT_POW10[q] if q >= 0 else v / _EXACT_POW10[-q]
                    else:
                        ok, v = _eisel_lemire(w, q, pow_hi, pow_lo)
                    if ok:
                        out[j, at + r] = -v if neg else v
                    else:
                        if n_slow >= cap_slow:
                            return FULL, r, n_slow
                        slow[n_slow, 0] = r
                        slow[n_slow, 1] = j
                        slow[n_slow, 2] = start
                        slow[n_slow, 3] = i
                        n_slow += 1
            # the end of the field
            c = buf[i]
            if c == delim:
                i += 1
                f += 1
                if f >= n_fields:
                    return GIVE_UP, r, n_slow  # more fields than the header
                continue
            if f != n_fields - 1:
                return GIVE_UP, r, n_slow  # fewer fields than the header
            if c == 13:
                if buf[i + 1] != 10:
                    return GIVE_UP, r, n_slow  # a lone carriage return
                i += 1
            i += 1
            r += 1
            break
    return OK, r, n_slow


#: a block is parsed in parts of about this many bytes at once (when given a pool)
PART_BYTES = 2 << 20


def parse_block(text: memoryview, slot: np.ndarray, delim: str, dec: str, n_out: int,
                scratch: np.ndarray | None = None, pool: Executor | None = None) -> np.ndarray | None:
    """The kept columns of a block of whole lines (the last one ending in a line feed) as an
    ``(n_out, lines)`` float64 array (the first columns of ``scratch`` when it has room; row
    ``slot[f]`` is field ``f``'s column), or None when the kernel gives the block up.

    With a ``pool``, a block of more than :data:`PART_BYTES` is cut at line ends into parts that
    its threads parse at once (after counting each part's lines, which says where its rows go);
    without one, the calling thread parses the whole block."""
    buf = np.frombuffer(text, np.uint8)
    k = min(buf.size // PART_BYTES, 64) if pool is not None else 0
    cuts = [0] + [_next_line(buf, buf.size * j // (k + 1)) for j in range(1, k + 1)] + [buf.size]
    parts = [buf[a:b] for a, b in zip(cuts, cuts[1:]) if b > a]
    if pool is None or len(parts) < 2:
        lines = [_count_lines(p) for p in parts]
    else:
        lines = list(pool.map(_count_lines, parts))
    starts = np.concatenate([[0], np.cumsum(lines, dtype=np.int64)])
    out = scratch
    if out is None or out.shape[0] != n_out or out.shape[1] < starts[-1]:
        out = small_pages(np.empty((n_out, int(starts[-1]))))
    if pool is None or len(parts) < 2:
        done = all([_parse_part(p, slot, delim, dec, out, int(at)) for p, at in zip(parts, starts)])
    else:
        tasks = [pool.submit(_parse_part, p, slot, delim, dec, out, int(at)) for p, at in zip(parts, starts)]
        done = all([t.result() for t in tasks])  # every task ended before the scratch is reused
    return out[:, : int(starts[-1])] if done else None


def _parse_part(buf: np.ndarray, slot: np.ndarray, delim: str, dec: str, store: np.ndarray, at: int) -> bool:
    """One part of :func:`parse_block`: the kernel, then Python's ``float`` for the cells it
    listed; False when the kernel gives the part up."""
    room = SLOW_FIRST
    while True:  # a short list first (most parts list few cells, if any), then one long enough
        slow = np.empty((min(buf.size // 2, room) + 1, 4), np.int64)
        status, _, n_slow = parse_lines(buf, slot, ord(delim), ord(dec), store, at, slow, POW10_HI, POW10_LO)
        if status != FULL or room >= SLOW_MAX:
            break
        room = SLOW_MAX
    if status != OK:
        return False
    for r, j, s, e in slow[:n_slow].tolist():
        cell = bytes(buf[s:e])
        store[j, at + r] = float(cell if dec == "." else cell.replace(dec.encode(), b"."))  # a subset of float()'s grammar
    return True


@njit(cache=True, nogil=True)
def _next_line(buf, at):  # noqa: ANN001, ANN202 - numba kernel
    """Where the line after position ``at`` starts (the size of ``buf`` when none does)."""
    for i in range(at, buf.size):
        if buf[i] == 10:
            return i + 1
    return buf.size


@njit(cache=True, nogil=True)
def _count_lines(buf):  # noqa: ANN001, ANN202 - numba kernel
    """The line feeds in ``buf``."""
    k = 0
    for c in buf:
        k += c == 10
    return k
