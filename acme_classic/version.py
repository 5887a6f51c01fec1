"""The package's version, one source: the installed package's metadata
(``importlib.metadata``, made from setup.cfg by pip), so ``acme_classic.
__version__``, every command's ``--version``, the checkpoints, ``run.json``
and ``sweep.csv`` name the release that is installed.

A source tree run without being installed (``PYTHONPATH=.``) has no
metadata: the version is then read from the tree's own setup.cfg, the file
the metadata would be made from, and is ``"unknown"`` only when neither is
there (a copied folder of modules) -- never a number typed a second time,
which is how the version once said 0.1.0 while the package was 0.3.0.
"""

import configparser
import os

DISTRIBUTION = "acme_classic"


def _version():
    try:
        from importlib.metadata import PackageNotFoundError, version
        try:
            return version(DISTRIBUTION)
        except PackageNotFoundError:
            pass
    except ImportError:                              # pragma: no cover (Python < 3.8)
        pass
    config = configparser.ConfigParser()
    config.read(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "setup.cfg"))
    return config.get("metadata", "version", fallback="unknown")


__version__ = _version()
