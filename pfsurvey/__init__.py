"""PFSurvey: floorplan-anchored path surveys from smartphone walks (Gao & Harle)."""

from importlib.metadata import PackageNotFoundError, version as _version

try:
    __version__ = _version("pfsurvey")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+src"

__all__ = ["__version__"]
