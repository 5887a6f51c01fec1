"""The steppers: ``linked`` (the thesis's lists, literally) and, later,
``numpy`` (the same model vectorised).  ``make_engine(name, world)``."""

from .linked import LinkedEngine
from .vectorised import VectorEngine

ENGINES = {"linked": LinkedEngine, "numpy": VectorEngine}


def make_engine(name, world):
    try:
        return ENGINES[name](world)
    except KeyError:
        raise ValueError(f"unknown engine '{name}' (choose from {', '.join(ENGINES)})") from None
