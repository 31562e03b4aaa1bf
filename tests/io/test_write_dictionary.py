"""write_table dictionary-encodes only the non-numeric columns, and values read back the same."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from pfsurvey.files import dictionary_columns, read_table, write_table


def test_numeric_columns_are_written_without_a_dictionary(tmp_path):
    rng = np.random.default_rng(0)
    n = 5000
    df = pd.DataFrame(
        {
            "t_ms": np.arange(n, dtype=np.int64) * 10,
            "x": rng.normal(size=n),
            "w": rng.random(n).astype(np.float32),
            "bssid": rng.choice(["aa:bb", "cc:dd", "ee:ff"], n),
            "room": pd.Categorical(rng.choice(["kitchen", "hall"], n)),
        }
    )
    df.loc[7, "x"] = np.nan
    write_table(tmp_path / "t.parquet", df)
    meta = pq.ParquetFile(tmp_path / "t.parquet").metadata.row_group(0)
    enc = {meta.column(i).path_in_schema: meta.column(i).encodings for i in range(meta.num_columns)}
    dict_encs = {"PLAIN_DICTIONARY", "RLE_DICTIONARY"}
    assert not dict_encs & set(enc["t_ms"]) and not dict_encs & set(enc["x"])
    assert not dict_encs & set(enc["w"])
    assert dict_encs & set(enc["bssid"]) and dict_encs & set(enc["room"])
    back = read_table(tmp_path / "t.parquet")
    pd.testing.assert_frame_equal(back, df)
    assert dictionary_columns(pq.read_schema(tmp_path / "t.parquet")) == ["bssid", "room"]
