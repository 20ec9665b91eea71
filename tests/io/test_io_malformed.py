"""A corpus of malformed files: each raises the documented error, naming the file (and channel/row)."""

import gzip
import os
import re

import numpy as np
import pytest

from conftest import synthetic_frame
from rigid.exceptions import (
    DataQualityError,
    MissingChannelError,
    OptionalDependencyError,
    RigFileError,
    SweepFormatError,
    UnitError,
)
from rigid.io import check_sweep, load_sweep, save_sweep


def _csv(path, df, **kw):
    df.to_csv(path, index=False, float_format="%.17g", **kw)
    return path


def _frame(n=300, dof=1):
    return synthetic_frame(np.random.default_rng(7), n=n, dof=dof)


def make_truncated_gzip(d):
    p = d / "trunc.csv.gz"
    data = gzip.compress(_frame(3000).to_csv(index=False).encode())
    p.write_bytes(data[: len(data) // 2])
    return p


def make_bad_crc_gzip(d):
    p = d / "crc.csv.gz"
    data = bytearray(gzip.compress(_frame(3000).to_csv(index=False).encode()))
    data[-8] ^= 0xFF
    p.write_bytes(bytes(data))
    return p


def make_no_header(d):
    p = d / "noheader.csv"
    _csv(p, _frame(), header=False)
    return p


def make_empty_header_name(d):
    p = d / "emptyname.csv"
    f = _frame()
    f.columns = ["t", "", "z", "p_a", "p_b", "q_a"]
    return _csv(p, f)


def make_duplicate_column(d):
    p = d / "dup.csv"
    f = _frame()
    f.columns = ["t", "z", "z [mm]", "p_a", "p_b", "q_a"]
    return _csv(p, f)


def make_text_cell(d):
    p = d / "text.csv"
    f = _frame().astype(object)
    f.loc[41, "p_a"] = "n/a?"
    return _csv(p, f)


def make_reversed_time(d):
    p = d / "reversed.csv"
    f = _frame()
    f["t"] = f["t"].to_numpy()[::-1].copy()
    return _csv(p, f)


def make_duplicated_time(d):
    p = d / "duptime.csv"
    f = _frame()
    t = f["t"].to_numpy().copy()
    t[120] = t[119]
    f["t"] = t
    return _csv(p, f)


def make_huge_jitter(d):
    p = d / "jitter.csv"
    f = _frame()
    t = f["t"].to_numpy().copy()
    t[200:] += 0.01  # a 10-sample hole in time
    f["t"] = t
    return _csv(p, f)


def make_long_nan_gap(d):
    p = d / "gap.csv"
    f = _frame()
    f.loc[50:59, "z"] = np.nan
    return _csv(p, f)


def make_unknown_unit(d):
    p = d / "unknownunit.csv"
    f = _frame().rename(columns={"z": "z [furlong]"})
    return _csv(p, f)


def make_wrong_quantity(d):
    p = d / "wrongq.csv"
    f = _frame().rename(columns={"z": "z [bar]"})
    return _csv(p, f)


def make_missing_channel(d):
    p = d / "missing.csv"
    f = _frame(dof=2).drop(columns=["z_right"])
    return _csv(p, f)


def make_empty_file(d):
    p = d / "empty.csv"
    p.write_bytes(b"")
    return p


def make_header_only(d):
    p = d / "headeronly.csv"
    p.write_text("t,z,p_a,p_b\n")
    return p


def make_one_row(d):
    p = d / "onerow.csv"
    return _csv(p, _frame().iloc[:1])


def make_too_short(d):
    p = d / "short.csv"
    return _csv(p, _frame().iloc[:50])


def make_ragged_rows(d):
    p = d / "ragged.csv"
    text = _frame().to_csv(index=False).splitlines()
    text[10] += ",1.0,2.0"
    p.write_text("\n".join(text) + "\n")
    return p


def make_corrupt_parquet(d):
    p = d / "corrupt.parquet"
    save_sweep(check_sweep(_frame()), p)
    data = bytearray(p.read_bytes())
    p.write_bytes(bytes(data[: len(data) - 40]))
    return p


def make_garbage_parquet(d):
    p = d / "garbage.parquet"
    p.write_bytes(b"this is not parquet at all" * 10)
    return p


def make_truncated_mcap(d):
    p = d / "trunc.mcap"
    save_sweep(check_sweep(_frame(3000)), p, block_size=100)
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    return p


def make_garbage_mcap(d):
    p = d / "garbage.mcap"
    p.write_bytes(b"\x89MCAP0\r\n" + os.urandom(64))
    return p


def make_bad_rig_toml(d):
    p = d / "badrig.csv"
    _csv(p, _frame())
    (d / "badrig.rig.toml").write_text("[rig\nname = 1\n")
    return p


def make_negative_area(d):
    p = d / "negarea.csv"
    _csv(p, _frame())
    (d / "negarea.rig.toml").write_text("[rig]\ndof = 1\n[cylinder]\npiston_area_m2 = -0.016\n")
    return p


def make_unknown_suffix(d):
    p = d / "log.xls"  # the binary Excel of before 2007 (.xlsx is read)
    p.write_bytes(b"PK")
    return p


def make_garbage_xlsx(d):
    pytest.importorskip("openpyxl")
    p = d / "log.xlsx"
    p.write_bytes(b"PK")
    return p


def make_nan_in_time(d):
    p = d / "nantime.csv"
    f = _frame()
    f.loc[77, "t"] = np.nan
    return _csv(p, f)


def make_mapped_twice(d):
    p = d / "twice.csv"
    f = _frame().rename(columns={"z": "LVDT"})
    f["z"] = f["LVDT"]
    _csv(p, f)
    (d / "twice.rig.toml").write_text('[rig]\ndof = 1\n[channels]\n"LVDT" = "z"\n')
    return p


def make_mcap_not_json(d):
    from mcap.writer import Writer

    p = d / "notjson.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        ch = w.register_channel("/s", "json", 0)
        w.add_message(ch, log_time=0, publish_time=0, data=b"{not json")
        w.finish()
    return p


# (maker, error type, regex the message must match besides the file name)
CORPUS = [
    (make_truncated_gzip, SweepFormatError, r"corrupt or truncated"),
    (make_bad_crc_gzip, SweepFormatError, r"corrupt or truncated"),
    (make_no_header, SweepFormatError, r"no column names"),
    (make_empty_header_name, SweepFormatError, r"column 2 of the header has no name"),
    (make_duplicate_column, SweepFormatError, r"'z' appears twice"),
    (make_text_cell, SweepFormatError, r"channel p_a, row 42: non-numeric value 'n/a\?'"),
    (make_reversed_time, DataQualityError, r"channel t, row 2: time goes backwards"),
    (make_duplicated_time, DataQualityError, r"channel t, row 121: duplicated time stamp"),
    (make_huge_jitter, DataQualityError, r"irregular sampling.*by up to 1000% at rows 201;"),
    (make_long_nan_gap, DataQualityError, r"channel z: gap of 10 missing samples \(rows 51-60\)"),
    (make_unknown_unit, UnitError, r"channel z: unit \[furlong\] is unknown"),
    (make_wrong_quantity, UnitError, r"channel z: unit \[bar\] is a pressure unit"),
    (make_missing_channel, MissingChannelError, r"z_right missing in .*; found: t, z_ref, z_left"),
    (make_empty_file, SweepFormatError, r"file is empty"),
    (make_header_only, DataQualityError, r"no data rows; at least 100 samples"),
    (make_one_row, DataQualityError, r"only one data row"),
    (make_too_short, DataQualityError, r"only 50 samples; at least 100"),
    (make_ragged_rows, SweepFormatError, r"malformed CSV"),
    (make_corrupt_parquet, SweepFormatError, r"corrupt or truncated Parquet"),
    (make_garbage_parquet, SweepFormatError, r"corrupt or truncated Parquet"),
    (make_truncated_mcap, SweepFormatError, r"corrupt or truncated MCAP"),
    (make_garbage_mcap, SweepFormatError, r"corrupt or truncated MCAP"),
    (make_bad_rig_toml, RigFileError, r"not valid TOML"),
    (make_negative_area, RigFileError, r"\[cylinder\] piston_area_m2 = -0.016 must be a positive"),
    (make_unknown_suffix, SweepFormatError, r"unknown log format"),
    (make_garbage_xlsx, SweepFormatError, r"damaged or not an Excel .xlsx workbook"),
    (make_nan_in_time, DataQualityError, r"channel t, row 78: time stamp missing"),
    (make_mapped_twice, SweepFormatError, r"channel z appears twice"),
    (make_mcap_not_json, SweepFormatError, r"message 1 is not JSON"),
]


@pytest.mark.parametrize("maker, error, pattern", CORPUS, ids=[m.__name__[5:] for m, _, _ in CORPUS])
def test_malformed_file(tmp_path, maker, error, pattern):
    p = maker(tmp_path)
    before = p.read_bytes()
    with pytest.raises(error) as info:
        load_sweep(p)
    msg = str(info.value)
    named = p.stem + ".rig.toml" if error is RigFileError else p.name  # the bad file is the rig file
    assert named in msg, msg
    assert re.search(pattern, msg), msg
    assert "\n" not in msg
    assert p.read_bytes() == before  # input never modified


def test_corpus_is_large_enough():
    assert len(CORPUS) >= 20


def test_missing_file(tmp_path):
    with pytest.raises(SweepFormatError, match=r"nothere\.csv: file not found"):
        load_sweep(tmp_path / "nothere.csv")


def test_requested_channel_missing(tmp_path):
    p = _csv(tmp_path / "s.csv", _frame())
    with pytest.raises(MissingChannelError, match=r"z_left missing"):
        load_sweep(p, channels=["z_left"])


def test_optional_dependency_message(monkeypatch, tmp_path):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **kw):
        if name.startswith("asammdf"):
            raise ImportError("no asammdf")
        return real(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", fake)
    p = tmp_path / "x.mf4"
    p.write_bytes(b"MDF     ")
    with pytest.raises(OptionalDependencyError, match=r"pip install '\.\[mdf\]'"):
        load_sweep(p)


def test_bad_save_options(tmp_path):
    log = check_sweep(_frame())
    with pytest.raises(ValueError, match="`format` must be one of"):
        save_sweep(log, tmp_path / "a.csv", format="xls")
    with pytest.raises(ValueError, match="not a channel"):
        save_sweep(log, tmp_path / "a.csv", units={"nope": "mm"})
