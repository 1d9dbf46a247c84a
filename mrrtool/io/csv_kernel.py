"""Plain numeric CSV text parsed by a compiled kernel, with exact decimal to double conversion.

``parse_lines`` reads whole lines of numbers (``[+-]digits[.digits][(e|E)[+-]digits]``, at least
one digit before the exponent) separated by one byte (a comma, tab, semicolon or space) into
the rows of one preallocated float64 buffer; a line ends with ``\\n`` or ``\\r\\n`` (or the end
of the text). Each field's value is exactly Python's ``float`` of its text (the nearest double,
ties to even; ``-0`` keeps its sign):

- Clinger's fast path: a significand ``w`` ≤ 2^53 and a decimal exponent ``q`` in [-22, 22] are
  both exact doubles, so one multiplication or division by ``10^|q|`` rounds once, correctly;
- else the Eisel–Lemire algorithm (D. Lemire, "Number parsing at a gigabyte per second", 2021,
  as in the fast_float library): ``w`` times a 128-bit truncation of ``5^q`` (``POWERS_OF_FIVE``,
  built at import from Python integers), the 64×64→128-bit products taken from 32-bit halves;
  for a significand of at most 19 digits the 128-bit product always decides the rounding
  (N. Mushtak and D. Lemire, "Fast number parsing without fallback", 2023).

A field of more than 19 significant digits is left to the caller (``parse_lines`` lists it):
Python's ``float`` of exactly those bytes. Anything else — another character, an empty field,
``nan``/``inf``, quotes, spaces, another field count, a blank line, a bare carriage return, a
value beyond the double range — stops the kernel with a code, and the caller parses the file
another way. Only ``csv_blocks`` imports this module (it imports numba).
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import njit

SMALLEST_POWER = -342  # below: 0 for any 19-digit significand
LARGEST_POWER = 308  # above: beyond the double range
BLANK = -2  # ``parse_lines``: a line with no field
REFUSED = -1  # ``parse_lines``: anything else it does not take
_MAX_EXPONENT = 100_000  # an exponent's digits stop counting here (the value is 0 or out of range anyway)


def powers_of_five() -> np.ndarray:
    """``(LARGEST_POWER - SMALLEST_POWER + 1, 2)`` uint64: for each ``q``, the high and low 64 bits
    of ``5^q`` scaled into [2^127, 2^128): truncated for ``q`` ≥ 0, for ``q`` < 0 the quotient
    ``2^b // 5^-q`` plus one (rounded up), as in fast_float's table."""
    rows = []
    for q in range(SMALLEST_POWER, LARGEST_POWER + 1):
        if q >= 0:
            value = 5**q
            value = value << max(0, 128 - value.bit_length()) >> max(0, value.bit_length() - 128)
        else:
            power = 5**-q
            z = (power - 1).bit_length()  # the least z with 2^z >= 5^-q
            value = (1 << (z + 127 if q >= -27 else 2 * z + 128)) // power + 1
            value >>= max(0, value.bit_length() - 128)
        rows.append((value >> 64, value & (2**64 - 1)))
    return np.array(rows, dtype=np.uint64)


POWERS_OF_FIVE = powers_of_five()
_TENS = np.array([10.0**k for k in range(23)])  # exact doubles
_TWOS = np.array([math.ldexp(1.0, e - 1075) for e in range(2047)])  # 2^(e - 1075): a biased exponent e's scale
_M32 = np.uint64(0xFFFFFFFF)
_U0, _U1, _U32, _U63 = np.uint64(0), np.uint64(1), np.uint64(32), np.uint64(63)


@njit(inline="always")
def _mul128(a, b):
    """The high and low 64 bits of ``a * b`` (uint64), from 32-bit halves."""
    a_lo, a_hi, b_lo, b_hi = a & _M32, a >> _U32, b & _M32, b >> _U32
    p0, p1, p2 = a_lo * b_lo, a_lo * b_hi, a_hi * b_lo
    mid = (p0 >> _U32) + (p1 & _M32) + (p2 & _M32)
    return a_hi * b_hi + (p1 >> _U32) + (p2 >> _U32) + (mid >> _U32), a * b


@njit(inline="always")
def _leading_zeros(w):
    """The leading zero bits of a nonzero uint64."""
    n = 0
    for shift in (32, 16, 8, 4, 2, 1):
        if w >> np.uint64(64 - shift) == _U0:
            w <<= np.uint64(shift)
            n += shift
    return n


@njit
def eisel_lemire(w, q):
    """The double nearest ``w * 10^q`` (``w``: uint64 of at most 19 digits, not 0; ``q`` within
    [SMALLEST_POWER, LARGEST_POWER]), ties to even; inf beyond the range."""
    lz = _leading_zeros(w)
    w <<= np.uint64(lz)
    row = q - SMALLEST_POWER
    hi, lo = _mul128(w, POWERS_OF_FIVE[row, 0])
    if hi & np.uint64(0x1FF) == np.uint64(0x1FF):  # the 55 bits kept may change: the second half
        second_hi, _ = _mul128(w, POWERS_OF_FIVE[row, 1])
        lo += second_hi
        if second_hi > lo:
            hi += _U1
    upper = int(hi >> _U63)
    shift = np.uint64(upper + 9)  # 64 - 52 - 3 + upper
    mantissa = hi >> shift
    power2 = (((152170 + 65536) * q) >> 16) + 63 + upper - lz + 1023
    if power2 <= 0:  # subnormal (or zero)
        if -power2 + 1 >= 64:
            return 0.0
        mantissa >>= np.uint64(-power2 + 1)
        mantissa += mantissa & _U1
        mantissa >>= _U1
        return float(mantissa) * _TWOS[1]
    if lo <= _U1 and -4 <= q <= 23 and mantissa & np.uint64(3) == _U1 and (mantissa << shift) == hi:
        mantissa &= ~_U1  # exactly halfway: to even
    mantissa += mantissa & _U1
    mantissa >>= _U1
    if mantissa >= np.uint64(2 << 52):  # rounded up to the next power of two
        mantissa >>= _U1
        power2 += 1
    if power2 >= 0x7FF:
        return math.inf
    return float(mantissa) * _TWOS[power2]  # exact: a 53-bit integer times a power of two


@njit(inline="always")
def to_double(w, q, negative):
    """The double nearest ``±w * 10^q`` (``w`` of at most 19 digits)."""
    if w == _U0 or q < SMALLEST_POWER:
        value = 0.0
    elif q > LARGEST_POWER:
        value = math.inf
    elif -22 <= q <= 22 and w <= np.uint64(1 << 53):  # Clinger: both exact, one rounding
        value = float(w) * _TENS[q] if q >= 0 else float(w) / _TENS[-q]
    else:
        value = eisel_lemire(w, q)
    return -value if negative else value


@njit(inline="always")
def _significant(text, start, end):
    """The digits of the number ``text[start:end]`` (sign, digits and point) from its first nonzero one."""
    digits, leading = 0, True
    for pos in range(start, end):
        c = text[pos]
        if 48 <= c <= 57:
            leading = leading and c == 48
            digits += not leading
    return digits


@njit(nogil=True)
def parse_lines(text, ncols, sep, out, rows, row0, layout, odd):
    """Parse the whole lines of ``text`` (uint8; the last one's end may be missing), ``ncols``
    numbers each separated by ``sep``, as rows ``row0, row0 + 1, ...`` of ``out`` (float64), one
    ``(rows, width)`` block after the other: with ``layout[k]`` = (first column of its block,
    its width, its place in the block), field ``k`` of row ``r`` at
    ``first * rows + r * width + place``. A field of more than 19 significant digits is listed
    in ``odd`` (row, column, its first and past-last byte) for the caller to convert, not
    written. Returns ``(listed, rows parsed)``; ``listed`` is ``BLANK`` or ``REFUSED`` where the
    text is not for this kernel (nothing more is to be trusted then), also beyond ``rows`` rows."""
    pos, end, row, n_odd = 0, text.shape[0], row0, 0
    while pos < end:
        if text[pos] == 10 or (text[pos] == 13 and pos + 1 < end and text[pos + 1] == 10):
            return BLANK, row - row0
        if row >= rows:
            return REFUSED, row - row0
        for k in range(ncols):
            field = pos
            negative = False
            c = text[pos] if pos < end else 0
            if c == 45 or c == 43:  # - +
                negative = c == 45
                pos += 1
            w, first = _U0, pos  # every digit goes into w: leading zeros leave it 0
            while pos < end and 48 <= text[pos] <= 57:
                w = w * np.uint64(10) + np.uint64(text[pos] - 48)
                pos += 1
            digits, q = pos - first, 0
            if pos < end and text[pos] == 46:  # .
                pos += 1
                q = pos
                while pos < end and 48 <= text[pos] <= 57:
                    w = w * np.uint64(10) + np.uint64(text[pos] - 48)
                    pos += 1
                q -= pos
                digits -= q
            if digits == 0:
                return REFUSED, row - row0
            if digits > 19:  # too many for w, unless they start with zeros
                digits = _significant(text, field, pos)
            if pos < end and (text[pos] == 101 or text[pos] == 69):  # e E
                pos += 1
                minus = False
                if pos < end and (text[pos] == 45 or text[pos] == 43):
                    minus = text[pos] == 45
                    pos += 1
                exponent, exp_digits = 0, 0
                while pos < end and 48 <= text[pos] <= 57:
                    exponent = min(exponent * 10 + (text[pos] - 48), _MAX_EXPONENT)
                    exp_digits += 1
                    pos += 1
                if exp_digits == 0:
                    return REFUSED, row - row0
                q += -exponent if minus else exponent
            stop = pos
            if k + 1 < ncols:
                if pos >= end or text[pos] != sep:
                    return REFUSED, row - row0
            elif pos < end:
                if text[pos] == 13 and pos + 1 < end and text[pos + 1] == 10:
                    pos += 1
                elif text[pos] != 10:
                    return REFUSED, row - row0
            at = layout[k, 0] * rows + row * layout[k, 1] + layout[k, 2]
            if digits > 19:
                if n_odd == odd.shape[0]:
                    return REFUSED, row - row0
                odd[n_odd, 0], odd[n_odd, 1], odd[n_odd, 2], odd[n_odd, 3] = row, k, field, stop
                n_odd += 1
            else:
                value = to_double(w, q, negative)
                if math.isinf(value):
                    return REFUSED, row - row0
                out[at] = value
            pos += 1
        row += 1
    return n_odd, row - row0
