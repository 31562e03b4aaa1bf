"""What a floorplan reader returns: one `FloorImport` per floor, in a `FormatResult`.

The readers of ``pfsurvey import-floorplan`` (`pfsurvey.io.floorplan_import.READERS`, and
`pfsurvey.floorplan.image.read_image_floors`) return these; the types live here, beside the
geometry, so that a reader in `pfsurvey.floorplan` needs nothing from `pfsurvey.io`'s
importers (docs/architecture.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from pfsurvey.floorplan.geojson import FloorGeometry
from pfsurvey.io.georef import Georef

__all__ = ["FloorImport", "FormatResult"]


class FloorImport(NamedTuple):
    """One floor a reader returns (see `pfsurvey.io.floorplan_import`)."""

    floor: str
    geometry: FloorGeometry
    georef: Georef | None
    source_image: Path | None


@dataclass
class FormatResult:
    """What a reader returns.

    Attributes
    ----------
    floors : list of FloorImport
    name : str or None
        A name for a new building (the IMDF venue's), sanitised into its default id.
    dropped : list of (what, count, why)
        Features or pixels left out, for the summary.
    notes : list of str
        Other lines for the summary (a calibration's residual, ...).
    """

    floors: list[FloorImport]
    name: str | None = None
    dropped: list[tuple[str, int, str]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
