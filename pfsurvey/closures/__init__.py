"""Loop-closure detection and validation (paper "Loop Closure Detection and Validation").

Pure functions, callable without the pipeline:

* `find_msps` (msp): maximum segment pairs on the PF1 trajectory;
* `mag_features`, `resample_bins`, `positions_at` (magnetic): magnetic sequences;
* `obe_dtw` (dtw): open-begin-end DTW, asymmetric step pattern (numba);
* `split_warping_path`, `validate_match` (validate): candidates and the four rules;
* `map_closures` (mapping): dense magnetic closures -> closures between steps;
* `detect_closures` (detect): all of the above for one walk;
* `count_true_false` (truth): post-hoc truth of closures.
"""

from pfsurvey.closures.detect import detect_closures
from pfsurvey.closures.dtw import DTWResult, obe_dtw
from pfsurvey.closures.magnetic import mag_features, positions_at, resample_bins
from pfsurvey.closures.mapping import map_closures
from pfsurvey.closures.msp import MSP, find_msps
from pfsurvey.closures.truth import closure_truth_distance, count_true_false
from pfsurvey.closures.validate import Validation, split_warping_path, validate_match

__all__ = [
    "detect_closures",
    "DTWResult",
    "obe_dtw",
    "closure_truth_distance",
    "count_true_false",
    "mag_features",
    "positions_at",
    "resample_bins",
    "map_closures",
    "MSP",
    "find_msps",
    "Validation",
    "split_warping_path",
    "validate_match",
]
