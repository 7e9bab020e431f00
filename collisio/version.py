"""The version of collisio: the one place it is written.

``pyproject.toml`` reads it (``[tool.setuptools.dynamic] version = {attr = ...}``, parsed
statically, without importing the package), and ``collisio.__version__`` is this string, so
that ``import collisio`` needs no ``importlib.metadata`` look-up at start-up (that scans every
installed distribution).  ``tests/test_version.py`` checks it against the installed metadata.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
