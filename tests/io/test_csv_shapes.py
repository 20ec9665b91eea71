"""CSV files as plants export them: decimal comma, a units row, comment preambles, time-column
names and date-time text.  Each file is written by hand from a known frame and must load to the
same SI values as the plain CSV rigid writes itself."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from rigid.io import load_sweep, save_sweep
from rigid.io._csv import read_csv
from tests.io.conftest import synthetic_rig

COLS = ["z_ref", "z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"]
FILE_UNIT = {"z_ref": ("mm", 1e3), "z_left": ("mm", 1e3), "z_right": ("mm", 1e3), "p_left_a": ("bar", 1e-5),
             "p_left_b": ("bar", 1e-5), "p_right_a": ("bar", 1e-5), "p_right_b": ("bar", 1e-5)}


def _cells(frame, decimal: str) -> list[list[str]]:
    rows = []
    for i in range(len(frame)):
        r = [repr(float(frame["t"].iloc[i]))]
        r += [repr(float(frame[c].iloc[i] * FILE_UNIT[c][1])) for c in COLS]
        rows.append([x.replace(".", decimal) for x in r])
    return rows


def _reference(frame, tmp_path):
    from rigid.io import check_sweep

    log = check_sweep(frame[["t", *COLS]], rig=synthetic_rig())
    p = tmp_path / "plain.csv"
    save_sweep(log, p, units={c: FILE_UNIT[c][0] for c in COLS})
    return load_sweep(p, rig=synthetic_rig())


def _assert_same(a, b) -> None:
    assert a.channels == b.channels
    for c in a.channels:
        np.testing.assert_allclose(a.channel(c), b.channel(c), rtol=1e-12, atol=0, err_msg=c)


def test_decimal_comma_semicolon_units_row_and_preamble(frame, tmp_path):
    frame = frame.iloc[:600]
    lines = ["# exported by ACME logger 3.1", "# plant: caster 2", "", "Time;" + ";".join(COLS),
             "s;" + ";".join(FILE_UNIT[c][0] for c in COLS)]
    lines += [";".join(r) for r in _cells(frame, ",")]
    p = tmp_path / "plant.csv"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    got = load_sweep(p, rig=synthetic_rig())
    _assert_same(got, _reference(frame, tmp_path))


def test_gzip_with_bracket_units_and_tab_separator(frame, tmp_path):
    frame = frame.iloc[:600]
    lines = ["#comment without a blank", "TIME [s]\t" + "\t".join(f"{c} [{FILE_UNIT[c][0]}]" for c in COLS)]
    lines += ["\t".join(r) for r in _cells(frame, ",")]
    p = tmp_path / "plant.csv.gz"
    with gzip.open(p, "wt", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    _assert_same(load_sweep(p, rig=synthetic_rig()), _reference(frame, tmp_path))


@pytest.mark.parametrize("name", ["time", "Time", "TIME [s]", "t [s]"])
def test_time_column_names(name, tmp_path):
    p = tmp_path / "a.csv"
    p.write_text(f"{name},z [mm]\n0.0,1\n0.001,2\n0.002,3\n", encoding="utf-8")
    raw = read_csv(str(p))
    assert list(raw.columns) == ["t", "z"]
    assert raw.units["t"] in ("s", None)
    np.testing.assert_array_equal(raw.columns["t"], [0.0, 0.001, 0.002])


def test_units_row_disagreeing_with_brackets_is_refused(tmp_path):
    from rigid.exceptions import SweepFormatError

    p = tmp_path / "a.csv"
    p.write_text("t;z [mm]\ns;m\n0;1\n0,001;2\n", encoding="utf-8")
    with pytest.raises(SweepFormatError, match="units row"):
        read_csv(str(p))


def test_only_comments_is_one_clear_error(tmp_path):
    from rigid.exceptions import SweepFormatError

    p = tmp_path / "a.csv"
    p.write_text("# nothing\n# here\n", encoding="utf-8")
    with pytest.raises(SweepFormatError, match="no header row"):
        read_csv(str(p))


@pytest.mark.parametrize("text,expected", [
    ("2024-03-01T12:00:00.001+01:00", "2024-03-01T11:00:00.001"),      # offset -> UTC
    ("2024-03-01 12:00:00.001", "2024-03-01T12:00:00.001"),
    ("01.03.2024 12:00:00,001", "2024-03-01T12:00:00.001"),             # day first, decimal comma
])
def test_datetime_text_time_column_is_datetime64(text, expected, tmp_path):
    p = tmp_path / "a.csv"
    second = text.replace("00.001", "00.002").replace("00,001", "00,002")
    p.write_text(f"Time;z [mm]\n{text};1,5\n{second};2\n", encoding="utf-8")
    raw = read_csv(str(p))
    t = raw.columns["t"]
    assert t.dtype == np.dtype("datetime64[ns]")
    assert t[0] == np.datetime64(expected)
    assert (t[1] - t[0]) == np.timedelta64(1, "ms")
    np.testing.assert_array_equal(raw.columns["z"], [1.5, 2.0])


def test_a_text_cell_still_names_its_row(tmp_path):
    """The units-row and decimal detection must not swallow a bad data cell."""
    from rigid.exceptions import DataQualityError, SweepFormatError

    p = tmp_path / "a.csv"
    rows = "\n".join(f"0,{i:03d};{i % 7},5" for i in range(50))
    p.write_text("t;z [mm]\n" + rows + "\n0,050;abc\n", encoding="utf-8")
    with pytest.raises((DataQualityError, SweepFormatError), match="52|51"):
        load_sweep(p, rig=synthetic_rig(dof=1))
