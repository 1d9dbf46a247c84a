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
  built at import from Python integers), each 64×64→128-bit product one machine multiplication
  (LLVM's ``i128``, ``_mul_high``);
  for a significand of at most 19 digits the 128-bit product always decides the rounding
  (N. Mushtak and D. Lemire, "Fast number parsing without fallback", 2023).

The digits after the point are read eight at a time where eight follow (one 64-bit load, the
"eight digits" test and their value in three multiplications, as in fast_float; written out in
``parse_lines``, as a helper taking the text it was slower than one by one: numba counts the
references to an array passed to a function, atomically, at each call), else one by one; the
digits before it one by one (most fields have one or two).

A field of more than 19 significant digits is left to the caller (``parse_lines`` lists it):
Python's ``float`` of exactly those bytes. Anything else — another character, an empty field,
``nan``/``inf``, quotes, spaces, another field count, a blank line, a bare carriage return, a
value beyond the double range — stops the kernel with a code, and the caller parses the file
another way. Every array is indexed through ``_u`` (unsigned): numba then leaves out the test for
a negative index on each byte read (about 30 % of the kernel's time). Only ``csv_blocks`` imports
this module (it imports numba).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from llvmlite import ir
from numba.core import types
from numba.cpython.unsafe.numbers import leading_zeros
from numba.extending import intrinsic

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
_U0, _U1, _U8, _U16, _U32, _U63 = (np.uint64(k) for k in (0, 1, 8, 16, 32, 63))
# eight digits at a time (as fast_float): "all digits" test, then their value in three multiplications
_ZEROS, _ABOVE_NINE, _HIGH_BITS = (np.uint64(int(b * 8, 16)) for b in ("30", "46", "80"))
_PAIRS, _HUNDREDS, _TEN_THOUSANDS = np.uint64(0x000000FF000000FF), np.uint64(100 + (1000000 << 32)), np.uint64(1 + (10000 << 32))
_E8 = np.uint64(10**8)


def _mul_high_ir(typingctx, a, b):
    """The high 64 bits of the 128-bit product of two uint64, as one LLVM multiplication (``_mul_high``)."""

    def codegen(context, builder, signature, args):
        wide = ir.IntType(128)
        product = builder.mul(builder.zext(args[0], wide), builder.zext(args[1], wide))
        return builder.trunc(builder.lshr(product, ir.Constant(wide, 64)), ir.IntType(64))

    return types.uint64(types.uint64, types.uint64), codegen


def _load8_ir(typingctx, text, pos):
    """The 8 bytes ``text[pos:pos + 8]`` (uint8 array) as one uint64, little-endian (``_load8``;
    every platform numba runs on is): one unaligned load."""

    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        word = builder.load(builder.bitcast(builder.gep(data, [args[1]]), ir.IntType(64).as_pointer()))
        word.align = 1
        return word

    return types.uint64(text, types.intp), codegen


_mul_high: Any = intrinsic(_mul_high_ir)  # numba's intrinsics: no types that mypy follows
_load8: Any = intrinsic(_load8_ir)
_leading_zeros: Any = leading_zeros  # the leading zero bits of a nonzero uint64 (LLVM's ctlz)


@njit(inline="always")
def _mul128(a, b):
    """The high and low 64 bits of ``a * b`` (uint64)."""
    return _mul_high(a, b), a * b


@njit(inline="always")
def _u(index):
    """``index`` (not negative) as an unsigned array index: no wrap-around test for a negative one."""
    return np.uint64(index)


@njit
def eisel_lemire(w, q):
    """The double nearest ``w * 10^q`` (``w``: uint64 of at most 19 digits, not 0; ``q`` within
    [SMALLEST_POWER, LARGEST_POWER]), ties to even; inf beyond the range."""
    lz = int(_leading_zeros(w))
    w <<= np.uint64(lz)
    row = q - SMALLEST_POWER
    hi, lo = _mul128(w, POWERS_OF_FIVE[_u(row), 0])
    if hi & np.uint64(0x1FF) == np.uint64(0x1FF):  # the 55 bits kept may change: the second half
        second_hi, _ = _mul128(w, POWERS_OF_FIVE[_u(row), 1])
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
    return float(mantissa) * _TWOS[_u(power2)]  # exact: a 53-bit integer times a power of two


@njit(inline="always")
def to_double(w, q, negative):
    """The double nearest ``±w * 10^q`` (``w`` of at most 19 digits)."""
    if w == _U0 or q < SMALLEST_POWER:
        value = 0.0
    elif q > LARGEST_POWER:
        value = math.inf
    elif -22 <= q <= 22 and w <= np.uint64(1 << 53):  # Clinger: both exact, one rounding
        value = float(w) * _TENS[_u(q)] if q >= 0 else float(w) / _TENS[_u(-q)]
    else:
        value = eisel_lemire(w, q)
    return -value if negative else value


@njit(inline="always")
def _significant(text, start, end):
    """The digits of the number ``text[start:end]`` (sign, digits and point) from its first nonzero one."""
    digits, leading = 0, True
    for pos in range(start, end):
        c = text[_u(pos)]
        if 48 <= c <= 57:
            leading = leading and c == 48
            digits += not leading
    return digits


@njit(nogil=True)
def count_lines(text):
    """The line ends (``\\n``) in ``text`` (uint8), without the GIL and with no temporary array."""
    n = 0
    for pos in range(text.shape[0]):
        n += text[_u(pos)] == 10
    return n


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
        if text[_u(pos)] == 10 or (text[_u(pos)] == 13 and pos + 1 < end and text[_u(pos + 1)] == 10):
            return BLANK, row - row0
        if row >= rows:
            return REFUSED, row - row0
        for k in range(ncols):
            field = pos
            negative = False
            c = text[_u(pos)] if pos < end else 0
            if c == 45 or c == 43:  # - +
                negative = c == 45
                pos += 1
            w, first = _U0, pos  # every digit goes into w: leading zeros leave it 0
            while pos < end and 48 <= text[_u(pos)] <= 57:
                w = w * np.uint64(10) + np.uint64(text[_u(pos)] - 48)
                pos += 1
            digits, q = pos - first, 0
            if pos < end and text[_u(pos)] == 46:  # .
                pos += 1
                q = pos
                while pos + 8 <= end:  # eight digits at a time
                    v = _load8(text, pos)
                    if ((v + _ABOVE_NINE) | (v - _ZEROS)) & _HIGH_BITS != _U0:  # not all of them digits
                        break
                    v -= _ZEROS
                    v = v * np.uint64(10) + (v >> _U8)  # pairs of digits, then fours, then all eight
                    v = ((v & _PAIRS) * _HUNDREDS + ((v >> _U16) & _PAIRS) * _TEN_THOUSANDS) >> _U32
                    w = w * _E8 + v  # as eight steps of w * 10 + digit (modulo 2^64 too)
                    pos += 8
                while pos < end and 48 <= text[_u(pos)] <= 57:
                    w = w * np.uint64(10) + np.uint64(text[_u(pos)] - 48)
                    pos += 1
                q -= pos
                digits -= q
            if digits == 0:
                return REFUSED, row - row0
            if digits > 19:  # too many for w, unless they start with zeros
                digits = _significant(text, field, pos)
            if pos < end and (text[_u(pos)] == 101 or text[_u(pos)] == 69):  # e E
                pos += 1
                minus = False
                if pos < end and (text[_u(pos)] == 45 or text[_u(pos)] == 43):
                    minus = text[_u(pos)] == 45
                    pos += 1
                exponent, exp_digits = 0, 0
                while pos < end and 48 <= text[_u(pos)] <= 57:
                    exponent = min(exponent * 10 + (text[_u(pos)] - 48), _MAX_EXPONENT)
                    exp_digits += 1
                    pos += 1
                if exp_digits == 0:
                    return REFUSED, row - row0
                q += -exponent if minus else exponent
            stop = pos
            if k + 1 < ncols:
                if pos >= end or text[_u(pos)] != sep:
                    return REFUSED, row - row0
            elif pos < end:
                if text[_u(pos)] == 13 and pos + 1 < end and text[_u(pos + 1)] == 10:
                    pos += 1
                elif text[_u(pos)] != 10:
                    return REFUSED, row - row0
            at = layout[_u(k), 0] * rows + row * layout[_u(k), 1] + layout[_u(k), 2]
            if digits > 19:
                if n_odd == odd.shape[0]:
                    return REFUSED, row - row0
                odd[n_odd, 0], odd[n_odd, 1], odd[n_odd, 2], odd[n_odd, 3] = row, k, field, stop
                n_odd += 1
            else:
                value = to_double(w, q, negative)
                if math.isinf(value):
                    return REFUSED, row - row0
                out[_u(at)] = value
            pos += 1
        row += 1
    return n_odd, row - row0
