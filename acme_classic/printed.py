"""Numbers and vectors as the traces print them (``trace``, ``figure5``)."""

TINY = 1e-12      # rounding noise (a spring at rest measured as 1e-16 off) prints as 0


def g(x):
    return f"{x:.6g}" if abs(x) > TINY else "0"


def g4(x):
    return f"{x:.4g}" if abs(x) > TINY else "0"


def count(n, word):
    return f"{n} {word}" + ("" if n == 1 else "s")


def vec(v):
    return "(" + ", ".join(g(x) for x in v) + ")"


def direction(off):
    return "".join(("+" if o > 0 else "-") + "xyz"[a] for a, o in enumerate(off) if o)
