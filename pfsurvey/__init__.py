"""PFSurvey: floorplan-anchored path surveys from smartphone walks (Gao & Harle)."""

import os as _os
import sys as _sys
from importlib.metadata import PackageNotFoundError
from importlib.metadata import version as _version

try:
    __version__ = _version("pfsurvey")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+src"

__all__ = ["__version__"]


def _numba_cache_dir() -> str:
    """Numba's compiled-kernel cache (pickle files) goes to a user cache directory, never
    into the installed package tree: ``$NUMBA_CACHE_DIR`` if set, else
    ``$XDG_CACHE_HOME/pfsurvey/numba`` (``~/.cache/pfsurvey/numba``)."""
    if _os.environ.get("NUMBA_CACHE_DIR"):
        return _os.environ["NUMBA_CACHE_DIR"]
    base = _os.environ.get("XDG_CACHE_HOME") or _os.path.join(_os.path.expanduser("~"), ".cache")
    d = _os.path.join(base, "pfsurvey", "numba")
    _os.environ["NUMBA_CACHE_DIR"] = d  # workers inherit it (and numba reads it at import)
    if "numba" in _sys.modules:  # imported before pfsurvey: set its config as well
        from numba.core import config as _nc

        if not _nc.CACHE_DIR:
            _nc.CACHE_DIR = d
    return d


_numba_cache_dir()
