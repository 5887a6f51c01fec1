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


def make_engine(name, world, observer=None, precision="double", record=None, kernels=None, threads=None):
    """One constructor for both: ``record`` (``Engine.record()``'s pair) takes up a run where it was;
    ``kernels`` and ``threads`` choose the numpy engine's path (``vector.compiled``)."""
    from ..observer import NULL
    return engine_class(name)(world, observer or NULL, precision=precision, record=record, kernels=kernels,
                              threads=threads)
