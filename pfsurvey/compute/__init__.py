"""Where work runs: executors and worker processes, below every layer that submits work.

`pfsurvey.compute.executor` holds the dask client of ``run`` and the job map of the
importers; `pfsurvey.compute.forkserver` starts the process that forks warm workers.
Nothing here imports pfsurvey beyond `pfsurvey.errors` (see docs/architecture.md).
"""
