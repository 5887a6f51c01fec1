"""The steppers, two over one model (``model.World``), behind one interface
(``base.Engine``): ``linked`` walks the thesis's lists literally (the
readable reference), ``numpy`` runs the same model on arrays (``vector/``).

    engine = make_engine("numpy", world)
"""

from .linked import LinkedEngine
from .vector import VectorEngine

ENGINES = {"linked": LinkedEngine, "numpy": VectorEngine}


def engine_class(name):
    try:
        return ENGINES[name]
    except KeyError:
        raise ValueError(f"unknown engine '{name}' (choose from {', '.join(ENGINES)})") from None


def make_engine(name, world, observer=None):
    cls = engine_class(name)
    return cls(world) if observer is None else cls(world, observer)
