"""A test-only plugin stage (loaded through PFSURVEY_STAGE_MODULES): slow, walk scope."""

import os
import time

import numpy as np
import pandas as pd

from pfsurvey.pipeline.registry import stage


@stage("slowtoy", version=1, scope="walk", inputs=("ingest",), config="steps")
def slowtoy(ctx, cfg):
    time.sleep(float(os.environ.get("SLOWTOY_S", "0.4")))
    acc = ctx.read("ingest", "accel")
    # the worker's start environment (tests/pipeline/test_scheduling.py)
    for var in ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS"):
        ctx.note(f"env_{var}", os.environ.get(var))
    import dask

    ctx.note("dask_profile", dask.config.get("distributed.worker.profile.enabled", None))
    return {
        "slowtoy": pd.DataFrame(
            {"t_ms": acc["t_ms"].to_numpy(), "v": np.arange(len(acc), dtype=float)}
        )
    }
