"""The forkserver's warm-up (`pfsurvey.pipeline.warm`): imports and cached kernels only."""

import os
import subprocess
import sys

from pfsurvey.compute import forkserver
from pfsurvey.pipeline.warm import WARM_MODULES, load_cached_kernels, warm


def test_the_forkserver_preloads_the_warm_up_last():
    assert forkserver.FORKSERVER_PRELOAD[-1] == "pfsurvey.pipeline.preload"
    assert "pfsurvey.pipeline.graph" in forkserver.FORKSERVER_PRELOAD


def test_warm_imports_the_stage_modules_and_loads_each_kernel_once():
    out = warm()
    assert {"imports_s", "kernels", "kernels_s"} <= set(out)
    assert all(m in sys.modules for m in WARM_MODULES if not m.startswith(("scipy", "pyarrow")))
    assert "pfsurvey.tasks.pf2" in sys.modules
    assert load_cached_kernels() == 0  # what the cache held is loaded; nothing compiles


def test_no_warm_leaves_the_server_cold():
    code = (
        "import sys, pfsurvey.pipeline.preload as p; "
        "assert p.WARMED == {}, p.WARMED; assert 'numba' not in sys.modules"
    )
    env = dict(os.environ, PFSURVEY_NO_WARM="1")
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=120)
