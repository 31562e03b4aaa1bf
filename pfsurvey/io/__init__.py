"""Building directories in and out: the directory format and the importers that write it.

The format: `building` (readers, writers, validation), `georef` and `checkins`, below the
floorplan layer; the importers (ILC20, GetSensorData, IMDF, floorplans) above it
(docs/architecture.md, docs/contract.md).
"""
