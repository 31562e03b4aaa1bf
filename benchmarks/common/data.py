"""Where the benchmarks' real data are: ``--data`` or an environment variable, with a clear
error when neither is given.

    ap = argparse.ArgumentParser()
    add_data_argument(ap, ILC20)
    args = ap.parse_args()
    floor = data_dir(args.data, ILC20) / "site1" / "F1"

The data sets are never copied into the repository.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "DataSet",
    "ILC20",
    "IPIN2023",
    "TUNING_FLOOR",
    "add_data_argument",
    "data_dir",
    "default_dir",
    "default_floor",
    "floor_dir",
]


@dataclass(frozen=True)
class DataSet:
    """A data set the benchmarks read.

    Attributes
    ----------
    env : str
        The environment variable naming its directory.
    what : str
        What the directory holds, for help texts and errors.
    """

    env: str
    what: str


#: the ILC20 data: ``<site>/<floor>`` folders (site1/F1 tunes, site2/F8 is held out)
ILC20 = DataSet("PFSURVEY_ILC20", "the ILC20 data directory (<site>/<floor> folders)")
#: the ILC20 floor the benchmarks tune on (site2/F8 is held out: never tune on it)
TUNING_FLOOR = "site1/F1"
#: the IPIN 2023 track 3 GetSensorData logs
IPIN2023 = DataSet("PFSURVEY_IPIN2023", "the IPIN 2023 track 3 directory (logs/*.txt)")


def default_dir(ds: DataSet) -> Path | None:
    """The directory the environment variable names, None when it is unset or empty."""
    v = os.environ.get(ds.env, "").strip()
    return Path(v) if v else None


def add_data_argument(ap: argparse.ArgumentParser, ds: DataSet, flag: str = "--data") -> None:
    """``--data DIR``, defaulting to the data set's environment variable."""
    ap.add_argument(flag, type=Path, default=default_dir(ds), help=f"{ds.what}; default ${ds.env}")


def data_dir(value: str | Path | None, ds: DataSet, flag: str = "--data") -> Path:
    """The data set's directory: ``value`` (``--data``), else the environment variable.

    Raises
    ------
    SystemExit
        Naming the flag and the variable to set, when neither is given or the directory
        does not exist.
    """
    p = Path(value) if value else default_dir(ds)
    if p is None:
        raise SystemExit(f"give {flag} DIR ({ds.what}) or set ${ds.env}")
    if not p.is_dir():
        raise SystemExit(f"{p}: not a directory ({ds.what}; {flag} or ${ds.env})")
    return p


def default_floor(floor: str = TUNING_FLOOR) -> Path | None:
    """``$PFSURVEY_ILC20/<floor>``, None when the variable is unset."""
    d = default_dir(ILC20)
    return d / floor if d is not None else None


def floor_dir(value: str | Path | None, floor: str = TUNING_FLOOR) -> Path:
    """An ILC20 floor directory: ``value`` (a FLOOR_DIR argument), else
    ``$PFSURVEY_ILC20/<floor>``.

    Raises
    ------
    SystemExit
        Saying what to give or set, when neither is there.
    """
    p = Path(value) if value else default_floor(floor)
    if p is None:
        raise SystemExit(
            f"give FLOOR_DIR (an ILC20 floor directory) or set ${ILC20.env} ({ILC20.what}; "
            f"{floor} is used)"
        )
    if not p.is_dir():
        raise SystemExit(f"{p}: not an ILC20 floor directory")
    return p
