"""The fast paths of rigid.io give exactly what the exact (previous) paths give.

Correctness only, no timing: the streaming MCAP decoder against the decoder that collects all
payloads first, its fallbacks (text cells, out-of-order messages, ragged blocks, per-sample
messages) and the exact-spacing test of the time column.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pandas as pd
import pytest

import rigid.io._mcap as M
from rigid.exceptions import DataQualityError, SweepFormatError
from rigid.io import check_sweep, load_sweep, save_sweep
from rigid.io.check import _check_time, channel_stats

from conftest import synthetic_frame


def _write(path, msgs, *, log_times=None, units=None, topic="/sweep"):
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        meta = {"units": json.dumps(units)} if units else {}
        ch = w.register_channel(topic=topic, message_encoding="json", schema_id=0, metadata=meta)
        for i, m in enumerate(msgs):
            lt = i * 1000 if log_times is None else log_times[i]
            w.add_message(ch, log_time=lt, publish_time=lt, data=m if isinstance(m, bytes) else json.dumps(m).encode(),
                          sequence=i)
        w.finish()


def _exact(path):
    """Columns from the previous decoder only (all payloads, sorted, decoded)."""
    seen = {}

    def sink(topic, data, lt, expect):
        pl, lts = seen.setdefault(topic, ([], []))
        pl.append(data)
        lts.append(lt)

    M._scan(str(path), sink, M._mcap_errors())
    out = {}
    for topic, (pl, lt) in seen.items():
        lt = np.asarray(lt, dtype=np.int64)
        order = np.argsort(lt, kind="stable")
        out.update(M._decode_topic(str(path), topic, [pl[i] for i in order], lt[order]))
    return out


def _same(a: dict, b: dict):
    assert list(a) == list(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape
        assert a[k].tobytes() == b[k].tobytes(), k


@pytest.mark.parametrize("block", [1, 7, 1000])
def test_stream_equals_exact_decoder(tmp_path, rng, block):
    df = synthetic_frame(rng, n=2500)
    df.loc[17, "z_left"] = np.nan  # a null in the JSON
    df.loc[40, "p_left_a"] = -0.0
    p = tmp_path / "s.mcap"
    M.write_mcap(str(p), {k: df[k].to_numpy() for k in df}, {"z_left": "mm"}, None, block_size=block)
    raw = M.read_mcap(str(p))
    _same(raw.columns, {k.split(" [")[0]: v for k, v in _exact(p).items()})
    assert raw.units["z_left"] == "mm"
    assert np.isnan(raw.columns["z_left"][17]) and np.signbit(raw.columns["p_left_a"][40])


def test_blocks_without_t_and_ragged_last_block(tmp_path, rng):
    n = 2050
    msgs, lts = [], []
    for i0 in range(0, n, 100):
        i1 = min(i0 + 100, n)
        msgs.append({"z": list(np.sin(np.arange(i0, i1) * 0.01)), "p_a": [5e6] * (i1 - i0),
                     "p_b": list(5e6 + np.arange(i0, i1, dtype=float))})
        lts.append(i0 * 1_000_000)
    p = tmp_path / "not.mcap"
    _write(p, msgs, log_times=lts)
    raw = M.read_mcap(str(p))
    _same(raw.columns, {k.split(" [")[0]: v for k, v in _exact(p).items()})
    assert raw.columns["t"].size == n


def test_out_of_order_messages_fall_back(tmp_path):
    msgs = [{"t": [float(i), i + 0.5], "z": [0.1 * i, 0.2]} for i in range(5)]
    lts = [0, 2000, 1000, 4000, 3000]
    p = tmp_path / "ooo.mcap"
    _write(p, msgs, log_times=lts)
    raw = M.read_mcap(str(p))
    _same(raw.columns, _exact(p))
    assert list(raw.columns["t"]) == [0.0, 0.5, 2.0, 2.5, 1.0, 1.5, 4.0, 4.5, 3.0, 3.5]


def test_text_cell_still_names_the_row(tmp_path):
    t = np.arange(300) / 1000.0
    msgs = [{"t": list(t[:150]), "z": [0.0] * 150, "p_a": [1e6] * 150, "p_b": [1e6] * 150},
            {"t": list(t[150:]), "z": [0.0] * 149 + ["oops"], "p_a": [1e6] * 150, "p_b": [1e6] * 150}]
    p = tmp_path / "text.mcap"
    _write(p, msgs)
    with pytest.raises(SweepFormatError, match=r"non-numeric value 'oops'") as e:
        load_sweep(p)
    assert "300" in str(e.value)


@pytest.mark.parametrize("bad, pattern", [
    ([{"t": [0.0], "z": [1.0]}, {"t": [1.0], "z": [1.0, 2.0]}], "another length"),
    ([{"t": [0.0], "z": [1.0]}, {"t": [1.0]}], "other fields than message 1"),
    ([{"t": [0.0], "z": [1.0]}, b"{not json"], "message 2 is not JSON"),
])
def test_errors_unchanged(tmp_path, bad, pattern):
    p = tmp_path / "bad.mcap"
    _write(p, bad)
    with pytest.raises(SweepFormatError, match=pattern):
        M.read_mcap(str(p))


def test_scalar_then_array_message_unchanged(tmp_path):
    p = tmp_path / "mix.mcap"
    _write(p, [{"t": 0.0, "z": 1.0}, {"t": [1.0], "z": 2.0}])
    raw = M.read_mcap(str(p))
    exact = _exact(p)
    assert list(raw.columns) == list(exact)
    for k in exact:
        assert raw.columns[k].dtype == exact[k].dtype and list(raw.columns[k]) == list(exact[k])


def test_summary_count_too_small_grows(tmp_path):
    msgs = [{"t": list(np.arange(i * 10, i * 10 + 10) / 100.0), "z": [float(i)] * 10} for i in range(30)]
    p = tmp_path / "grow.mcap"
    _write(p, msgs)
    st = M._Stream(1)  # as if the file had no summary: the arrays grow
    for i, m in enumerate(msgs):
        st.add(json.dumps(m).encode(), i)
    cols = st.finish(str(p), "/sweep")
    _same(cols, _exact(p))


def test_channel_stats_match_numpy(rng):
    x = np.round(rng.standard_normal(5000), 1)
    x[100:130] = x.max()
    has_nan, hi, lo, n_hi, n_lo = channel_stats(x)
    assert not has_nan and hi == x.max() and lo == x.min()
    assert n_hi == np.count_nonzero(x == x.max()) and n_lo == np.count_nonzero(x == x.min())
    x[7] = np.nan
    assert channel_stats(x)[0]


@pytest.mark.parametrize("t, resample", [
    (np.arange(5000) / 2000.0, False),  # float steps differ by ulps: uniform
    (np.arange(5000) * 0.001 + 1e9 * 0, False),
    (np.cumsum(0.001 * (1 + 2e-7 * np.sin(np.arange(5000)))), False),  # within the shortcut
    (np.cumsum(0.001 * (1 + 8e-7 * np.sin(np.arange(5000)))), False),  # median path, still uniform
])
def test_exact_spacing_shortcut(t, resample):
    notes: list[str] = []
    assert _check_time("x", t, notes)[0] is resample and not notes


def test_jitter_and_errors_still_reported(rng):
    t = np.arange(3000) / 1000.0
    jit = t + 2e-5 * rng.uniform(-1, 1, t.size)
    notes: list[str] = []
    assert _check_time("x", jit, notes)[0] and "irregular sampling" in notes[0]
    bad = t.copy()
    bad[10] = np.nan
    with pytest.raises(DataQualityError, match="time stamp missing"):
        _check_time("x", bad, [])
    dup = t.copy()
    dup[20] = dup[19]
    with pytest.raises(DataQualityError, match="duplicated time stamp"):
        _check_time("x", dup, [])
    hole = np.concatenate([t[:1000], t[1000:] + 0.5])
    with pytest.raises(DataQualityError, match="irregular sampling"):
        _check_time("x", hole, [])


def test_loaded_log_round_trips_in_every_fast_format(tmp_path, rng):
    log = check_sweep(synthetic_frame(rng, n=3000))
    for suffix in ("csv", "parquet", "mcap"):
        p = tmp_path / f"r.{suffix}"
        save_sweep(log, p)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            back = load_sweep(p)
        pd.testing.assert_frame_equal(back.data, log.data, check_exact=True)


def test_parquet_row_groups_types_and_nulls(tmp_path):
    """Several row groups (the columns are concatenated), float32 and int64 columns (converted),
    nulls (interpolated like NaN): the same values pyarrow gives; the loaded log is not a view of
    the file (rewriting the file afterwards leaves it unchanged)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = 3000
    t = np.arange(n) / 1000.0
    z = (0.004 * np.sin(2 * np.pi * 3 * t)).astype(np.float32)
    p_a = np.round(5e6 + 1e5 * np.sin(6 * t)).astype(np.int64)
    p_b = 5e6 - 1e5 * np.sin(6 * t)
    mask = np.zeros(n, bool)
    mask[[100, 101, 2500]] = True
    table = pa.table({"t": t, "z": z, "p_a": p_a, "p_b": pa.array(p_b, mask=mask)})
    path = tmp_path / "rg.parquet"
    pq.write_table(table, path, row_group_size=700)
    assert pq.ParquetFile(path).num_row_groups == 5
    with pytest.warns(Warning, match="2 gap"):
        log = load_sweep(path)
    np.testing.assert_array_equal(log.t, t)
    np.testing.assert_array_equal(log.channel("z"), z.astype(np.float64))
    np.testing.assert_array_equal(log.channel("p_a"), p_a.astype(np.float64))
    want = p_b.copy()
    want[[100, 101]] = np.interp(t[[100, 101]], t[[99, 102]], p_b[[99, 102]])
    want[2500] = 0.5 * (p_b[2499] + p_b[2501])
    np.testing.assert_allclose(log.channel("p_b"), want, rtol=1e-15)
    before = log.data.copy()
    pq.write_table(pa.table({"t": t, "z": z * 0, "p_a": p_a * 0, "p_b": p_b * 0}), path)
    pd.testing.assert_frame_equal(log.data, before, check_exact=True)


def test_csv_parse_blocks_and_typed_time(tmp_path, rng, monkeypatch):
    """A CSV parsed in many small blocks (several chunks per column, concatenated) gives the
    same arrays as one block; an integer time column parsed as float64 at once equals the
    integers; the loaded log is not a view of the file: rewriting the file
    afterwards leaves it unchanged; a text cell in a later block of the time column still
    names its row."""
    import hashlib

    import pyarrow.csv as pacsv

    import rigid.io._csv as C

    log = check_sweep(synthetic_frame(rng, n=3000))
    p = tmp_path / "b.csv"
    save_sweep(log, p, units={"z_left": "mm"})
    one = load_sweep(p)
    monkeypatch.setattr(C, "BLOCK_SIZE", 4096)
    assert pacsv.read_csv(p, read_options=pacsv.ReadOptions(block_size=C.BLOCK_SIZE)).column(1).num_chunks > 10
    many = load_sweep(p)
    pd.testing.assert_frame_equal(many.data, one.data, check_exact=True)
    assert many.source.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()
    before = many.data.copy()
    p.write_text(p.read_text().replace("1", "2"))
    pd.testing.assert_frame_equal(many.data, before, check_exact=True)

    ints = tmp_path / "i.csv"
    z = np.round(1e-3 * np.sin(np.arange(3000) / 50.0), 9)
    ints.write_text("t [ms],z_left\n" + "".join(f"{i},{float(v)!r}\n" for i, v in enumerate(z)))
    raw = C.read_csv(str(ints))
    assert raw.columns["t"].dtype == np.float64
    np.testing.assert_array_equal(raw.columns["t"], np.arange(3000, dtype=np.float64))
    np.testing.assert_array_equal(raw.columns["z_left"], z)
    lines = ints.read_text().splitlines(keepends=True)
    lines[2500] = "oops," + lines[2500].split(",", 1)[1]
    ints.write_text("".join(lines))
    with pytest.raises(SweepFormatError, match=r"channel t, row 2500: non-numeric value 'oops'"):
        load_sweep(ints)  # data row 2500 (line 2501 of the file)


def test_csv_gz_bomb_is_counted_from_the_reading_stream(tmp_path, monkeypatch):
    """A .csv.gz whose first 8 MB decompress at more than 50:1 is counted to the budget (in
    constant memory) once the reading stream has decompressed those 8 MB, not by a separate
    sampling pass first; the refusal is the budget's one line."""
    import zlib

    import rigid.io._budget as budget
    from rigid.exceptions import DataQualityError

    block = b"0.5,1.25,50.5,49.5\n" * ((8 << 20) // 19)
    c = zlib.compressobj(9, zlib.DEFLATED, 31)
    member = c.compress(block) + c.flush()
    p = tmp_path / "bomb.csv.gz"
    c = zlib.compressobj(9, zlib.DEFLATED, 31)
    p.write_bytes(c.compress(b"t,z [mm],p_a [bar],p_b [bar]\n") + c.flush() + member * 6)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "256M")  # at most 2 097 152 rows x 4 columns (of 2.6 M)
    counted = []
    real = budget.gzip_text_stats

    def spy(path, stop_at_lines, **k):
        counted.append(stop_at_lines)
        return real(path, stop_at_lines, **k)

    monkeypatch.setattr(budget, "gzip_text_stats", spy)
    streams = []
    real_fill = budget.CappedGzip._fill
    monkeypatch.setattr(budget.CappedGzip, "_fill", lambda self: streams.append(self) or real_fill(self))
    with pytest.raises(DataQualityError, match=r"would need .*decompressed: more than"):
        load_sweep(p)
    assert len(counted) == 1 and counted[0] == pytest.approx(256 * 2**20 / (4 * 8 * budget.ANALYSIS_FACTOR))
    assert budget._SAMPLE_OUT <= streams[-1].total <= budget._SAMPLE_OUT + (1 << 20)  # stopped at the sample
