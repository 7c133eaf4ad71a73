"""A campaign's dataset reads back into pandas with the types it was written with (columns.to_pandas):
nullable integers stay exact integers, nullable booleans stay booleans."""
from __future__ import annotations

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dftc.studies.campaign.columns import read_dataframe, schemas, to_pandas
from dftc.studies.campaign.store import part_name

BIG = 2 ** 62 + 1          # a seed that a float64 column could not hold


def _value(kind: pa.DataType, k: int):
    return {pa.int64(): k, pa.bool_(): k % 2 == 0, pa.float64(): 0.5 * k, pa.string(): f"s{k}"}[kind]


def _runs(tmp_path):
    runs, _ = schemas({"controller.k2": pa.float64(), "observer.kappa1": pa.int64()})
    rows = [{f.name: _value(f.type, k) for f in runs} for k in range(3)]
    rows[0].update(seed=BIG, isolated_joint=None, fault_joint=None, detected=None, message=None,
                   detection_delay=None, **{"observer.kappa1": None})
    rows[1].update(isolated_joint=2, detected=False)
    (tmp_path / "runs").mkdir()
    pq.write_table(pa.Table.from_pylist(rows[1:], schema=runs), tmp_path / "runs" / part_name(1))
    pq.write_table(pa.Table.from_pylist(rows[:1], schema=runs), tmp_path / "runs" / part_name(0))
    return runs


def test_nullable_integers_and_booleans_keep_their_types(tmp_path):
    runs = _runs(tmp_path)
    df = read_dataframe(tmp_path)
    assert list(df.columns) == runs.names and list(df["run_id"]) == [0, 1, 2]
    for f in runs:
        want = {pa.int64(): "Int64", pa.bool_(): "boolean", pa.float64(): "float64", pa.string(): "string"}[f.type]
        assert str(df[f.name].dtype) == want, f.name
    assert df["seed"].iloc[0] == BIG and int(df["seed"].iloc[0]) == BIG       # exact, not rounded to a float
    assert df["isolated_joint"].iloc[0] is pd.NA and df["isolated_joint"].iloc[1] == 2
    assert df["detected"].iloc[0] is pd.NA and df["detected"].iloc[1] == False   # noqa: E712 (pandas boolean)
    assert df["observer.kappa1"].isna().tolist() == [True, False, False]
    assert pd.isna(df["detection_delay"].iloc[0]) and df["detection_delay"].iloc[2] == 1.0
    plain = pq.read_table(tmp_path / "runs").to_pandas()
    assert plain["isolated_joint"].dtype == "float64"     # what to_pandas does without the types


def test_a_table_converts_alone_and_a_bad_part_is_refused(tmp_path):
    _runs(tmp_path)
    df = to_pandas(pa.table({"n": pa.array([1, None], pa.int64()), "x": pa.array([None, 2.0])}))
    assert str(df["n"].dtype) == "Int64" and df["n"].iloc[0] == 1 and df["x"].dtype == "float64"
    with pytest.raises(ValueError, match="part: must be one of runs, joints, timing"):
        read_dataframe(tmp_path, "rows")
