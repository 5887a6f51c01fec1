"""A frame's numbers as text, compiled: the same bytes as ``frames.
format_positions`` (printf's ``%.10g``, correctly rounded), about fifty
times faster (a 60-cell pair's frame: 0.25 s of Python ``%`` formatting).

``%.10g`` of a double x: its exact binary value rounded to 10 significant
digits, half to even, then printed in fixed notation when the decimal
exponent X of the rounded value is in [−4, 10), else as d.ddddddddde±XX,
trailing zeros (and a trailing point) dropped.  The rounding is made exact
here: x·10^k for 10^k exact (|k| ≤ 22) is split into a double-double
hi + lo by Dekker's product (Veltkamp's split, no fused multiply-add
needed), so the fraction that decides the last digit is known to the bit.
Numbers outside what that covers (|x| < 10⁻¹³ or ≥ 10³², zero aside, and
non-finite ones) are left to Python's formatting (``format_rows`` returns
their positions; ``frames`` fills them in).
"""

import numpy as np

from .jit import inline, parallel, prange

DIGITS = 10
POW10 = np.array([10.0 ** k for k in range(23)])
IPOW10 = np.array([10 ** k for k in range(19)], np.int64)
WIDE = 24                        # characters a number and its separator can take, and its digits' scratch


@inline
def _two_product(a, b):
    """(p, e) with p + e = a·b exactly (Dekker, Veltkamp's split)."""
    p = a * b
    c = 134217729.0 * a
    a_hi = c - (c - a)
    a_lo = a - a_hi
    c = 134217729.0 * b
    b_hi = c - (c - b)
    b_lo = b - b_hi
    e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo
    return p, e


@inline
def _decimal(x):
    """(ok, digits N (10 digits, 10⁹ ≤ N < 10¹⁰), exponent X) with
    |x| = N·10^(X − 9) to printf's rounding; ok False when x is out of range."""
    ax = abs(x)
    if not (1e-13 <= ax < 1e32):
        return False, 0, 0
    X = int(np.floor(np.log10(ax)))
    for _ in range(2):                           # log10 may be off by one near a power of ten
        k = DIGITS - 1 - X
        if k >= 0:
            if k > 22:
                return False, 0, 0
            hi, lo = _two_product(ax, POW10[k])
        else:
            if -k > 22:
                return False, 0, 0
            p = POW10[-k]
            hi = ax / p                              # ax = hi·p + r exactly for the remainder r below
            m, e = _two_product(hi, p)
            lo = ((ax - m) - e) / p
        if hi >= 1e10:
            X += 1
            continue
        if hi < 1e9 - 0.5:
            X -= 1
            continue
        break
    n = np.floor(hi)
    frac = (hi - n) + lo                         # hi − n is exact (n and hi are within 2^34 of each other)
    while frac < 0.0:
        n -= 1.0
        frac += 1.0
    while frac >= 1.0:
        n += 1.0
        frac -= 1.0
    N = int(n)
    if frac > 0.5 or (frac == 0.5 and N % 2 == 1):
        N += 1
    if N >= 10000000000:
        N //= 10
        X += 1
    if N < 1000000000:                           # (hi fell just under 10⁹: one digit short)
        return False, 0, 0
    return True, N, X


@inline
def _put_int(buf, pos, v):
    """Write the non-negative integer v at pos; returns the new position."""
    k = 1
    while k < 19 and v >= IPOW10[k]:
        k += 1
    for i in range(k - 1, -1, -1):
        buf[pos + i] = 48 + v % 10
        v //= 10
    return pos + k


@inline
def _put_g(buf, pos, x, scratch):
    """``%.10g`` of x at pos, its digits made at buf[scratch:scratch + 10]
    first (by constant divisions, which compile to multiplications);
    returns (new position, ok)."""
    if x == 0.0:
        if np.signbit(x):
            buf[pos] = 45
            pos += 1
        buf[pos] = 48
        return pos + 1, True
    ok, N, X = _decimal(x)
    if not ok:
        return pos, False
    if x < 0.0:
        buf[pos] = 45
        pos += 1
    for i in range(DIGITS - 1, -1, -1):
        buf[scratch + i] = 48 + N % 10
        N //= 10
    last = DIGITS - 1                            # the last digit that is not a trailing zero
    while last > 0 and buf[scratch + last] == 48:
        last -= 1
    if -4 <= X < DIGITS:
        if X >= 0:
            for i in range(X + 1):
                buf[pos] = buf[scratch + i]
                pos += 1
            if last > X:
                buf[pos] = 46
                pos += 1
                for i in range(X + 1, last + 1):
                    buf[pos] = buf[scratch + i]
                    pos += 1
        else:
            buf[pos] = 48
            buf[pos + 1] = 46
            pos += 2
            for _ in range(-X - 1):
                buf[pos] = 48
                pos += 1
            for i in range(last + 1):
                buf[pos] = buf[scratch + i]
                pos += 1
        return pos, True
    buf[pos] = buf[scratch]
    pos += 1
    if last > 0:
        buf[pos] = 46
        pos += 1
        for i in range(1, last + 1):
            buf[pos] = buf[scratch + i]
            pos += 1
    buf[pos] = 101
    buf[pos + 1] = 45 if X < 0 else 43
    pos += 2
    e = -X if X < 0 else X
    if e < 10:
        buf[pos] = 48
        pos += 1
    return _put_int(buf, pos, e), True


@parallel
def _rows(values, n_float, buf, lengths, bad, line):
    """Row i of ``values`` (n, k) into buf[i·line:]: the first
    ``n_float`` columns as %.10g, split by spaces; after them (if any) ' # ',
    the rest as %.10g and the last as an integer; a newline.  ``bad`` marks
    rows with a number left to Python."""
    n, k = values.shape
    for i in prange(n):
        pos = i * line
        start = pos
        for j in range(k):
            if j:
                buf[pos] = 32
                pos += 1
                if j == n_float:
                    buf[pos] = 35
                    buf[pos + 1] = 32
                    pos += 2
            v = values[i, j]
            if j == k - 1 and k > n_float:
                if v < 0:
                    buf[pos] = 45
                    pos += 1
                    v = -v
                pos = _put_int(buf, pos, int(v))
            else:
                pos, ok = _put_g(buf, pos, v, start + line - DIGITS)
                if not ok:
                    bad[i] = True
        buf[pos] = 10
        lengths[i] = pos + 1 - start


def format_rows(values, n_float):
    """The rows' text as bytes, and the rows (indices) holding a number to be
    formatted by Python instead (out of the exact range)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    n = len(values)
    if n == 0:
        return b"", np.zeros(0, np.int64)
    line = WIDE * (values.shape[1] + 2)
    buf = np.empty(n * line, np.uint8)
    lengths = np.zeros(n, np.int64)
    bad = np.zeros(n, np.bool_)
    _rows(values, n_float, buf, lengths, bad, line)
    ends = np.cumsum(lengths)
    out = np.empty(int(ends[-1]), np.uint8)
    _pack(buf, lengths, ends, out, line)
    return out.tobytes(), np.flatnonzero(bad)


@parallel
def _pack(buf, lengths, ends, out, line):
    """Each row's characters after the rows before it."""
    for i in prange(len(lengths)):
        src = i * line
        dst = ends[i] - lengths[i]
        for j in range(lengths[i]):
            out[dst + j] = buf[src + j]
