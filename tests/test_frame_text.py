"""The compiled path's frame text (``engines/vector/compiled/text.py``) is
the numpy path's to the byte: printf's %.10g, correctly rounded, on random
numbers of every size and on the cases where rounding is closest."""

import numpy as np
import pytest

from acme_classic import frames
from acme_classic.engines.vector import compiled

pytestmark = pytest.mark.skipif(not compiled.AVAILABLE, reason="the compiled kernels need numba")


def hard_cases():
    """Numbers whose 10th digit is decided by the last bits: x.xxxxxxxxx5 and
    its neighbours, powers of ten and their neighbours, zeros, tiny and huge."""
    base = np.array([9.9999999995, 0.99999999995, 123456789.5, 1234567890.5, 99999.999995, 9999999999.5,
                     2.5e-5, 1e-4, 1e10, 1e-13, 5e31, 0.1, 1 / 3, 0.5, 1.0, 0.0, -0.0])
    out = [base, -base]
    for k in range(-13, 31):
        p = 10.0 ** k
        out.append(np.nextafter(p, [0.0, np.inf]))
        out.append(np.array([p, 1.0000000005 * p, 1.2345678905 * p]))
    return np.concatenate(out)


def test_compiled_text_is_the_python_text_to_the_byte():
    from acme_classic.engines.vector.compiled import text
    rng = np.random.default_rng(7)
    vals = np.concatenate([rng.normal(size=60000) * 10.0 ** rng.integers(-15, 34, size=60000),
                           rng.uniform(0, 40, 60000), np.round(rng.uniform(-40, 40, 20000), 4), hard_cases(),
                           np.array([1e-300, 1e300, 5e-324])])
    positions = vals[: len(vals) // 3 * 3].reshape(-1, 3)
    assert frames.format_block(positions, None, text.format_rows) == frames.format_positions(positions)
    extra = np.concatenate([positions[:, ::-1], rng.integers(0, 9, (len(positions), 1))], axis=1)
    assert frames.format_block(positions, extra, text.format_rows) == frames.format_positions(positions, extra)
    flat = positions[:, :2]                               # 2D
    assert frames.format_block(flat, None, text.format_rows) == frames.format_positions(flat)
