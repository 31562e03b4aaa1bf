"""A test-only plugin stage, the whole of it in this one module (loaded through
PFSURVEY_STAGE_MODULES): a "trajectory" 0.5 m east of the walk's truth, published under
``<art>/offset_tracks/`` and scored by ``pfsurvey evaluate`` as method ``offset``."""

import pandas as pd

from pfsurvey.pipeline.registry import Publish, Score, stage

OFFSET_M = 0.5


@stage(
    "offset_track",
    version=1,
    scope="walk",
    inputs=("ingest",),
    config="steps",
    publish=Publish("offset_tracks", ("t_ms", "x_m", "y_m")),
    scores=(Score("offset_track", method="offset"),),
    outputs=("offset_track",),
)
def offset_track(ctx, cfg):
    truth = ctx.read("ingest", "truth")
    meta = ctx.walk_meta()  # from ingest's meta table, not walk.toml
    return {
        "offset_track": pd.DataFrame(
            {
                "t_ms": truth["t_ms"],
                "x_m": truth["x_m"] + OFFSET_M,
                "y_m": truth["y_m"],
                "start_x_m": meta.start_x_m,
            }
        )
    }
