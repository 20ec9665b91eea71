"""Export shapes plants write, each against the same log as rigid writes it: time stamps with a
decimal comma or day first, a preamble without ``#`` (the header found by its channel names),
an Excel workbook; and files cut mid-row, which load their complete rows with a note."""

from __future__ import annotations

import datetime as dt
import hashlib
import re
import warnings

import numpy as np
import pandas as pd
import pytest

from rigid.exceptions import DataQualityWarning, RigFileError, SweepFormatError
from rigid.io import load_sweep, save_sweep

N, RATE = 400, 200.0
T0 = dt.datetime(2026, 3, 14, 8, 15, 2, 123000)
UNITS = {"z": ("mm", 1e3), "p_a": ("bar", 1e-5), "p_b": ("bar", 1e-5)}


def _file_values() -> dict[str, np.ndarray]:
    """The values as a plant's file holds them (file units, 9 significant digits: every text
    form below and a workbook hold them exactly)."""
    rng = np.random.default_rng(11)
    t = np.arange(N) / RATE
    si = {"z": 0.003 * np.sin(2 * np.pi * 2 * t) + 1e-6 * rng.standard_normal(N),
          "p_a": 5e6 + 1e5 * np.sin(6 * t), "p_b": 5e6 - 1e5 * np.sin(6 * t)}
    return {k: np.array([float(f"{v * UNITS[k][1]:.9g}") for v in x]) for k, x in si.items()}


VALUES = _file_values()


@pytest.fixture
def reference(tmp_path):
    """The same log as rigid writes it (numeric time, bracket units)."""
    p = tmp_path / "reference.csv"
    _write(p, [",".join(["t [s]", *(f"{k} [{u}]" for k, (u, _) in UNITS.items())])],
           _rows([repr(i / RATE) for i in range(N)]), ",")
    return load_sweep(p)


def _stamp(i: int, fmt: str, comma: bool) -> str:
    s = (T0 + dt.timedelta(seconds=i / RATE)).strftime(fmt)[:-3]  # milliseconds
    return s[: s.rindex(".")] + "," + s[s.rindex(".") + 1 :] if comma and "%f" in fmt else s


def _write(path, lines: list[str], rows: list[list[str]], delim: str, *, end: str = "\n") -> None:
    path.write_text("\n".join(lines + [delim.join(r) for r in rows]) + end, encoding="utf-8")


def _rows(time_cells: list[str], decimal: str = ".") -> list[list[str]]:
    return [[time_cells[i]] + [repr(float(VALUES[k][i])).replace(".", decimal) for k in VALUES] for i in range(N)]


def _same(a, b, n: int | None = None, *, stamps: bool = False) -> None:
    """The same channels and values; a time read from date-time stamps within 1e-12 s (seconds
    from integer nanoseconds: an ulp off ``i / RATE``), else bit for bit."""
    assert set(a.channels) == set(b.channels)
    for c in b.channels:
        if c == "t" and stamps:
            np.testing.assert_allclose(a.t, b.t[:n], rtol=0, atol=1e-12)
        else:
            np.testing.assert_array_equal(a.channel(c), b.channel(c)[:n], err_msg=c)


HEADER = ["Time", "z [mm]", "p_a [bar]", "p_b [bar]"]


# -- time stamps --------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt,delim,decimal", [
    ("%Y-%m-%d %H:%M:%S.%f", ";", ","),     # ISO 8601 with a decimal comma, ';' and decimal-comma values
    ("%Y-%m-%dT%H:%M:%S.%f", "\t", ","),
    ("%Y-%m-%d %H:%M:%S.%f", ",", "."),     # unquoted in a comma-delimited file: the fraction is split off
    ("%d.%m.%Y %H:%M:%S.%f", ";", ","),     # day first, dotted
])
def test_decimal_comma_stamps_become_seconds_from_the_first(fmt, delim, decimal, tmp_path, reference):
    cells = [_stamp(i, fmt, comma=True) for i in range(N)]
    assert re.search(r":02,123$", cells[0])
    p = tmp_path / "plant.csv"
    _write(p, [delim.join(HEADER)], _rows(cells, decimal), delim)
    log = load_sweep(p)
    _same(log, reference, stamps=True)
    assert log.source.start_time == "2026-03-14T08:15:02.123000" and log.source.start_time_from == "column"


def test_stamps_with_an_offset_keep_it_in_the_start_time(tmp_path, reference):
    """Across a change of the offset (summer time starts) the seconds still count on."""
    cells = [_stamp(i, "%Y-%m-%dT%H:%M:%S.%f", comma=True) + "+01:00" for i in range(N)]
    for i in range(200, N):  # the same instants written in the next offset
        cells[i] = (T0 + dt.timedelta(seconds=i / RATE, hours=1)).strftime("%Y-%m-%dT%H:%M:%S,%f")[:-3] + "+02:00"
    p = tmp_path / "offset.csv"
    _write(p, [";".join(HEADER)], _rows(cells, ","), ";")
    log = load_sweep(p)
    _same(log, reference, stamps=True)
    assert log.source.start_time == "2026-03-14T08:15:02.123000+01:00"


@pytest.mark.parametrize("fmt,order", [
    ("%d/%m/%Y %H:%M:%S.%f", None),        # 14/03: the day is above 12
    ("%m/%d/%Y %H:%M:%S.%f", None),        # 03/14: month first, told by the column
    ("%d-%m-%Y %H:%M:%S.%f", None),
    ("%d/%m/%Y %H:%M:%S.%f", "day-first"),  # a declaration the column agrees with
])
def test_slashed_dates_take_their_order_from_the_column(fmt, order, tmp_path, reference):
    p = tmp_path / "slash.csv"
    _write(p, [",".join(HEADER)], _rows([_stamp(i, fmt, comma=False) for i in range(N)]), ",")
    if order:
        (tmp_path / "slash.rig.toml").write_text(f'[rig]\nname = "x"\ndof = 1\n[log]\ndate_order = "{order}"\n')
    log = load_sweep(p)
    _same(log, reference, stamps=True)
    assert log.source.start_time == "2026-03-14T08:15:02.123000"


def _ambiguous(tmp_path) -> object:
    p = tmp_path / "amb.csv"
    day = dt.datetime(2026, 4, 3, 8, 15, 2, 123000)   # 03/04/2026: 3 April or 4 March
    cells = [(day + dt.timedelta(seconds=i / RATE)).strftime("%d/%m/%Y %H:%M:%S.%f")[:-3] for i in range(N)]
    _write(p, [",".join(HEADER)], _rows(cells), ",")
    return p


def test_ambiguous_dates_are_one_line_saying_how_to_declare_them(tmp_path):
    p = _ambiguous(tmp_path)
    with pytest.raises(SweepFormatError) as e:
        load_sweep(p)
    msg = str(e.value)
    assert "\n" not in msg and "amb.csv" in msg and "03/04/2026" in msg
    assert '[log] date_order = "day-first"' in msg


@pytest.mark.parametrize("order,start", [("day-first", "2026-04-03"), ("month-first", "2026-03-04")])
def test_declared_date_order_reads_ambiguous_dates(order, start, tmp_path, reference):
    p = _ambiguous(tmp_path)
    (tmp_path / "amb.rig.toml").write_text(f'[rig]\nname = "x"\ndof = 1\n[log]\ndate_order = "{order}"\n')
    log = load_sweep(p)
    _same(log, reference, stamps=True)
    assert log.source.start_time == f"{start}T08:15:02.123000"


def test_a_declaration_the_dates_contradict_or_a_bad_log_table_is_refused(tmp_path):
    p = tmp_path / "a.csv"
    _write(p, [",".join(HEADER)], _rows([_stamp(i, "%d/%m/%Y %H:%M:%S.%f", False) for i in range(N)]), ",")
    side = tmp_path / "a.rig.toml"
    side.write_text('[rig]\nname = "x"\ndof = 1\n[log]\ndate_order = "month-first"\n')
    with pytest.raises(SweepFormatError, match="only reads day-first"):
        load_sweep(p)
    side.write_text('[rig]\nname = "x"\ndof = 1\n[log]\ndate_order = "dmy"\n')
    with pytest.raises(RigFileError, match=r"\[log\] date_order = 'dmy' is not one of"):
        load_sweep(p)
    side.write_text('[rig]\nname = "x"\ndof = 1\n[log]\nsheets = "Data"\n')
    with pytest.raises(RigFileError, match=r"\[log\] unknown key 'sheets'"):
        load_sweep(p)


# -- a preamble without "#" ----------------------------------------------------------------------
PREAMBLE = [
    "ACME DataLogger DL-3000 - measurement export",
    "Device;DL-3000;SN 41-0932",
    "Project;Caster 2 mold oscillator",
    "start_time;14.03.2026 08:15:02,123",
    "Time;08:15:02",                     # a time name in a key/value line: not the header
    "Sample rate;200;Hz",
    "Channels;4",
    "",
]


def test_preamble_without_hash_header_found_by_channel_names(tmp_path, reference):
    p = tmp_path / "acme.csv"
    _write(p, PREAMBLE + ["Time;z;p_a;p_b", "s;mm;bar;bar"],
           _rows([repr(i / RATE).replace(".", ",") for i in range(N)], ","), ";")
    log = load_sweep(p)
    _same(log, reference)
    assert log.units == {"t": "s", "z": "mm", "p_a": "bar", "p_b": "bar"}
    # the preamble's start time is kept as a "#" preamble's is
    assert log.source.start_time == "2026-03-14T08:15:02.123000+00:00" and log.source.start_time_from == "metadata"


def test_preamble_whose_first_line_holds_a_time_name(tmp_path, reference):
    p = tmp_path / "first.csv"
    _write(p, ["Time;08:15:02", "Date;14.03.2026", "Time;z;p_a;p_b", "s;mm;bar;bar"],
           _rows([repr(i / RATE).replace(".", ",") for i in range(N)], ","), ";")
    _same(load_sweep(p), reference)


def test_preamble_before_vendor_names_mapped_in_the_rig_file(tmp_path, reference):
    p = tmp_path / "vendor.csv"
    _write(p, PREAMBLE + ["Zeit [s];Position [mm];Druck A [bar];Druck B [bar]"],
           _rows([repr(i / RATE).replace(".", ",") for i in range(N)], ","), ";")
    (tmp_path / "vendor.rig.toml").write_text('[rig]\nname = "x"\ndof = 1\n[channels]\n"Position" = "z"\n'
                                              '"Druck A" = "p_a"\n"Druck B" = "p_b"\n')
    _same(load_sweep(p), reference)


def test_unknown_names_after_a_preamble_are_one_line_saying_what_to_do(tmp_path):
    p = tmp_path / "unknown.csv"
    _write(p, ["Logger;ACME", "Device;DL-3000", "A;B;C;D"], _rows([repr(i / RATE) for i in range(N)]), ";")
    with pytest.raises(SweepFormatError) as e:
        load_sweep(p)
    msg = str(e.value)
    assert "\n" not in msg and re.search(r"has 2 columns but the first data row \(line \d\) has 4", msg)
    assert "start the lines before the header with #" in msg and "[channels]" in msg


# -- a file cut mid-row -------------------------------------------------------------------------
@pytest.mark.parametrize("cut", [7, 15, 30, 1])  # inside the last cell, a middle cell, the first, only the line end
def test_a_csv_cut_mid_row_loads_its_complete_rows_with_a_warning(cut, tmp_path, reference):
    full = tmp_path / "full.csv"
    _write(full, [",".join(["t [s]", *HEADER[1:]])], _rows([repr(i / RATE) for i in range(N)]), ",")
    text = full.read_bytes()
    p = tmp_path / "cut.csv"
    p.write_bytes(text[:-cut])
    with pytest.warns(DataQualityWarning, match=r"cut\.csv: the file ends inside data row 400 .*the 399 complete rows"):
        log = load_sweep(p)
    assert log.n_samples == N - 1
    _same(log, reference, N - 1)
    assert any("data row 400" in w for w in log.warnings)
    assert log.source.sha256 == hashlib.sha256(text[:-cut]).hexdigest()


def test_a_short_row_inside_the_file_is_one_line(tmp_path):
    p = tmp_path / "short.csv"
    rows = _rows([repr(i / RATE) for i in range(N)])
    rows[9] = rows[9][:2]
    _write(p, [",".join(["t [s]", *HEADER[1:]])], rows, ",")
    with pytest.raises(SweepFormatError, match=r"short\.csv: malformed CSV \(data row 10 has 2 fields, the header 4\)"):
        load_sweep(p)


def test_a_cut_csv_gz_is_one_line(tmp_path):
    import gzip

    p = tmp_path / "cut.csv.gz"
    body = "\n".join(["t,z"] + [f"{i / RATE!r},{i}" for i in range(N)]) + "\n"
    p.write_bytes(gzip.compress(body.encode())[:-30])
    with pytest.raises(SweepFormatError, match=r"cut\.csv\.gz: corrupt or truncated file"):
        load_sweep(p)


# -- Excel workbooks ----------------------------------------------------------------------------
openpyxl = pytest.importorskip("openpyxl")


def _workbook(path, *, sheets=("Data",), preamble=True, datetimes=False, info=True) -> None:
    wb = openpyxl.Workbook()
    wb.remove(wb.active)
    if info:
        ws = wb.create_sheet("Info")
        ws.append(["Logger", "ACME DL-3000"])
        ws.append(["Operator", "M. Huber"])
    for name in sheets:
        ws = wb.create_sheet(name)
        if preamble:
            ws.append(["ACME DataLogger export"])
            ws.append(["Device", "DL-3000"])
            ws.append([])
        ws.append(["Time", "z", "p_a", "p_b"])
        ws.append(["s", "mm", "bar", "bar"] if not datetimes else [None, "mm", "bar", "bar"])
        for i in range(N):
            t = T0 + dt.timedelta(seconds=i / RATE) if datetimes else i / RATE
            ws.append([t, *(float(VALUES[k][i]) for k in VALUES)])
    wb.save(str(path))


def test_xlsx_round_trip_against_the_same_log_in_csv(tmp_path, reference):
    p = tmp_path / "plant.xlsx"
    _workbook(p)
    log = load_sweep(p)
    _same(log, reference)
    assert log.units == {"t": "s", "z": "mm", "p_a": "bar", "p_b": "bar"}
    assert log.source.format == "xlsx" and log.source.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()


def test_xlsx_vendor_names_mapped_in_the_rig_file(tmp_path, reference):
    p = tmp_path / "vendor.xlsx"
    wb = openpyxl.Workbook()
    ws = wb.active
    ws.append(["Export", "DL-3000"])
    ws.append(["Zeit [s]", "Position [mm]", "Druck A [bar]", "Druck B [bar]"])
    for i in range(N):
        ws.append([i / RATE, *(float(VALUES[k][i]) for k in VALUES)])
    wb.save(str(p))
    (tmp_path / "vendor.rig.toml").write_text('[rig]\nname = "x"\ndof = 1\n[channels]\n"Position" = "z"\n'
                                              '"Druck A" = "p_a"\n"Druck B" = "p_b"\n')
    _same(load_sweep(p), reference)


def test_xlsx_datetime_cells_are_the_time(tmp_path, reference):
    p = tmp_path / "dates.xlsx"
    _workbook(p, datetimes=True, preamble=False, info=False)
    log = load_sweep(p)
    _same(log, reference, stamps=True)
    assert log.source.start_time == "2026-03-14T08:15:02.123000"


def test_xlsx_with_several_data_sheets_names_them_and_the_rig_file_chooses(tmp_path, reference):
    p = tmp_path / "two.xlsx"
    _workbook(p, sheets=("Run 1", "Run 2"))
    with pytest.raises(SweepFormatError) as e:
        load_sweep(p)
    msg = str(e.value)
    assert "\n" not in msg and "2 sheets hold log data ('Run 1', 'Run 2')" in msg and "[log] sheet = 'Run 1'" in msg
    side = tmp_path / "two.rig.toml"
    side.write_text('[rig]\nname = "x"\ndof = 1\n[log]\nsheet = "Run 2"\n')
    _same(load_sweep(p), reference)
    side.write_text('[rig]\nname = "x"\ndof = 1\n[log]\nsheet = "Run 3"\n')
    with pytest.raises(SweepFormatError, match=r"\[log\] sheet = 'Run 3' is not a sheet .*sheets: Info, Run 1, Run 2"):
        load_sweep(p)


def test_xlsx_budget_is_checked_before_reading(tmp_path, monkeypatch):
    from rigid.exceptions import DataQualityError

    p = tmp_path / "big.xlsx"
    _workbook(p)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "100k")
    with pytest.raises(DataQualityError, match=r"big\.xlsx: this log would need .* \(workbook sheet of .* MB of XML\)"):
        load_sweep(p)


# -- the decoders' own messages -----------------------------------------------------------------
def test_decoder_log_records_become_notes_not_output(capfd):
    import logging

    from rigid.io._quiet import quiet_decoders

    pytest.importorskip("asammdf")  # which sets its logger to ERROR on import: its warnings are heard all the same
    with quiet_decoders(collect=False) as said:
        logging.getLogger("asammdf").warning("Channel address %X is outside the file size", 4096)
        logging.getLogger("nptdms.reader").warning("Last segment metadata is incomplete")
        logging.getLogger("elsewhere").info("not a decoder's")
    assert said == ["WARNING: Channel address 1000 is outside the file size",
                    "WARNING: Last segment metadata is incomplete"]
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert logging.getLogger("asammdf").level == logging.ERROR  # put back


@pytest.mark.parametrize("into,note", [
    (60, "the TDMS decoder said: WARNING: Last segment metadata is incomplete"),     # into its metadata
    (10, "the file ends 10 bytes into the lead-in of segment 2"),                    # npTDMS says nothing
])
def test_tdms_whose_last_segment_is_cut_says_so_in_the_notes(into, note, tmp_path):
    nptdms = pytest.importorskip("nptdms")
    t = np.arange(2 * N) / RATE
    cols = {"t": t, "z": 1e-3 * np.sin(7 * t), "p_a": 5e6 + 1e5 * np.cos(t), "p_b": 5e6 - 1e5 * np.cos(t)}
    p = tmp_path / "two.tdms"
    with nptdms.TdmsWriter(str(p)) as w:
        for k in range(2):
            sl = slice(k * N, (k + 1) * N)
            w.write_segment([nptdms.RootObject(), nptdms.GroupObject("sweep"),
                             *(nptdms.ChannelObject("sweep", n, v[sl]) for n, v in cols.items())])
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2 + into])   # into the second segment
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        log = load_sweep(p)
    assert log.n_samples == N                      # the first segment: no longer silently
    said = [w for w in log.warnings if w.startswith(f"{p}: {note}")]
    assert len(said) == 1, log.warnings
    assert any(str(w.message) == said[0] for w in caught)


def test_a_damaged_mdf4_prints_nothing_after_its_one_line(tmp_path):
    """asammdf's half-built reader is finalized inside the quiet block, not later on stderr."""
    pytest.importorskip("asammdf")
    import subprocess
    import sys

    from rigid.io import SweepLog

    p = tmp_path / "a.mf4"
    t = np.arange(4000) / 1000.0
    save_sweep(SweepLog(data=pd.DataFrame({"t": t, "z": np.sin(t), "p_a": 5e6 + t, "p_b": 5e6 - t})), p)
    p.write_bytes(p.read_bytes()[:-5000])
    code = ("import sys\nfrom rigid.io import load_sweep\ntry:\n    load_sweep(sys.argv[1])\n"
            "except Exception as e:\n    print(type(e).__name__)\n")
    r = subprocess.run([sys.executable, "-c", code, str(p)], capture_output=True, text=True, timeout=300)
    assert r.stdout.strip() == "SweepFormatError" and r.stderr == "", r.stderr


# -- MCAP: an LZ4 frame that declares no content size ---------------------------------------------
def _lz4_mcap(path, n: int) -> None:
    """An MCAP file of one LZ4 chunk holding ``n`` zero bytes in a frame without a content size,
    whose chunk record declares 1000 bytes; no summary."""
    import struct

    import lz4.frame

    c = lz4.frame.LZ4FrameCompressor()
    frame = bytearray(c.begin())  # no source size: none in the header
    piece = bytes(1 << 20)
    for _ in range(n // len(piece)):
        frame += c.compress(piece)
    frame += c.flush()
    assert lz4.frame.get_frame_info(bytes(frame[:32]))["content_size"] == 0

    def rec(op: int, body: bytes) -> bytes:
        return struct.pack("<BQ", op, len(body)) + body

    def text(x: str) -> bytes:
        return struct.pack("<I", len(x)) + x.encode()

    chunk = rec(0x06, struct.pack("<QQQI", 0, 0, 1000, 0) + text("lz4") + struct.pack("<Q", len(frame)) + bytes(frame))
    magic = b"\x89MCAP0\r\n"
    path.write_bytes(magic + rec(0x01, text("") + text("bomb")) + chunk + rec(0x0F, struct.pack("<I", 0))
                     + rec(0x02, struct.pack("<QQI", 0, 0, 0)) + magic)


def test_lz4_chunk_without_content_size_is_counted_in_bounded_pieces(tmp_path, monkeypatch):
    import tracemalloc

    from rigid.exceptions import DataQualityError
    from rigid.io._mcap import declared_chunks

    p = tmp_path / "lz4.mcap"
    n = 64 << 20
    _lz4_mcap(p, n)
    assert p.stat().st_size < 1_000_000
    tracemalloc.start()
    try:
        assert declared_chunks(str(p)) == (float(n), float(n), 1)     # the frame's true size
        assert 8e6 < declared_chunks(str(p), stop_at=8e6)[0] < 8e6 + (8 << 20)  # stopped past the budget
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 24 << 20                                           # pieces, not the 64 MiB frame
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "16M")
    with pytest.raises(DataQualityError, match=r"lz4\.mcap: this log would need .*MCAP summary and chunk records"):
        load_sweep(p)
