"""The trajectory writer: the same bytes as pandas' ``to_csv(float_format="%.9g")``."""

from __future__ import annotations

import numpy as np
import pandas as pd

from quadsmc.io import write_csv


def _frame(rows: int) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(rows, 7)) * 10.0 ** rng.integers(-12, 12, size=(rows, 7))
    if rows > 10:
        a[3, 4] = np.nan
        a[5, :] = np.inf
        a[6, 1] = -np.inf
        a[7, 2] = -0.0
        a[8, 3] = 1e300
        a[9, 5] = 5e-324
        a[10, 6] = 1.0
    return pd.DataFrame(a, columns=["t", "x", "y", "z", "U1", "gamma_phi", "s_x"])


def test_write_csv_matches_pandas(tmp_path):
    for df in (_frame(10000), _frame(1), _frame(0), _frame(20).assign(k=1),
               _frame(5).rename(columns={"x": "a,b"})):
        want, got = tmp_path / "want.csv", tmp_path / "got.csv"
        df.to_csv(want, index=False, float_format="%.9g")
        write_csv(got, df)
        assert got.read_bytes() == want.read_bytes()


def test_atomic_file_replaces_whole_or_not_at_all(tmp_path):
    from quadsmc.errors import QuadsmcError
    from quadsmc.io import atomic_file, on_out
    f = tmp_path / "a.json"
    f.write_text("old")
    try:
        with atomic_file(f) as tmp:
            tmp.write_text("half")
            raise RuntimeError("stop")
    except RuntimeError:
        pass
    assert f.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]     # no temporary left
    with atomic_file(f) as tmp:
        tmp.write_text("new")
    assert f.read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["a.json"]
    # an OS error on the output folder: one line naming the folder
    try:
        on_out(tmp_path, (tmp_path / "no" / "such").read_text)
    except QuadsmcError as err:
        assert str(err).startswith(f"output folder '{tmp_path}':") and "\n" not in str(err)
    else:
        raise AssertionError("no error")
