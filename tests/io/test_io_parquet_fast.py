"""The fast Parquet path of :func:`rigid.io.load_sweep` gives exactly what the plain path gives.

The columns' validation facts are computed by several threads (forced here on small files) and
used by the checks (one pass over the values): the values must be pyarrow's bit for bit, the
hash the file's SHA-256, and every validation case must name the same channel and rows as
:func:`rigid.io.check_sweep` on the same data.  Correctness only.
"""

from __future__ import annotations

import hashlib
import os
import threading
import warnings

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import rigid.io._parquet as P
import rigid.io.check as C
from rigid.exceptions import DataQualityError, RigidError, SweepFormatError
from rigid.io import check_sweep, load_sweep, save_sweep
from rigid.io.sweeplog import CHANNEL_QUANTITY
from rigid.units import unit_factor

from conftest import synthetic_frame


@pytest.fixture(params=["parallel", "once"])
def path_kind(request, monkeypatch):
    """Both inspection paths: several threads (forced on small files) and the calling thread."""
    if request.param == "parallel":
        monkeypatch.setattr(P, "PARALLEL_MIN_VALUES", 0)
        monkeypatch.setattr(P, "_threads", lambda: 3)
    else:
        monkeypatch.setattr(P, "PARALLEL_MIN_VALUES", 1 << 62)
    return request.param


def _sha(path) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


@pytest.mark.parametrize("compression, dictionary, row_group", [
    ("snappy", True, None), ("none", False, 700), ("zstd", True, 333), ("none", True, 5000)])
def test_values_bit_identical_to_read_table(tmp_path, rng, path_kind, compression, dictionary, row_group):
    """Plain and dictionary pages, compressed or not, one or many row groups: the loaded values
    are read_table's bytes (NaN payloads and -0.0 included) and the digest is hashlib's."""
    df = synthetic_frame(rng, n=3001)
    df["p_left_a"] = np.round(df["p_left_a"], -2)  # few distinct values: dictionary pages
    df.loc[1000, "q_left_a"] = -0.0
    df["extra"] = rng.standard_normal(len(df))
    df.loc[[5, 6], "extra"] = np.nan
    p = tmp_path / "v.parquet"
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), p, compression=compression,
                   use_dictionary=dictionary, row_group_size=row_group)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the NaN pair in "extra" is interpolated (warned)
        log = load_sweep(p)
    ref = pq.read_table(p)
    for name in df.columns:
        want = ref.column(name).to_numpy()
        got = log.channel(name)
        if name == "extra":
            want = want.copy()
            want[[5, 6]] = np.interp(want[[4, 7]] * 0 + log.t[[5, 6]], log.t[[4, 7]], want[[4, 7]])
        assert got.dtype == np.float64 and got.tobytes() == want.tobytes(), name
    assert np.signbit(log.channel("q_left_a")[1000])
    assert log.source.sha256 == _sha(p)


def test_parallel_inspection_uses_threads_and_keeps_order(monkeypatch):
    """The columns inspected by two threads at once (a barrier that only two threads pass): each
    result belongs to its own column, in the columns' order; non-float64 and 1-value columns
    are not inspected."""
    monkeypatch.setattr(P, "_threads", lambda: 2)
    arrays = [np.arange(500 + 10 * i) * (i + 1.0) for i in range(9)]
    arrays += [np.array(["a", "b"], dtype=object), np.array([1.0])]
    names = [f"c{i}" for i in range(len(arrays))]
    gate = threading.Barrier(2, timeout=20)
    seen: set[int] = set()

    def inspect(name, x):
        if threading.get_ident() not in seen:
            seen.add(threading.get_ident())
            gate.wait()  # the first column of each thread waits for the other thread
        return name, float(x.sum())

    found = P._inspect_parallel(names, arrays, inspect)
    assert len(seen) == 2
    assert found[:9] == [(f"c{i}", float(arrays[i].sum())) for i in range(9)] and found[9:] == [None, None]


def test_failing_inspection_is_raised_after_every_thread_stopped(monkeypatch):
    """An error in one column's inspection reaches the caller; the other thread takes no
    further column after it."""
    monkeypatch.setattr(P, "_threads", lambda: 2)
    arrays = [np.arange(100.0) for _ in range(40)]
    done: list[str] = []

    def inspect(name, x):
        if name == "c3":
            raise ZeroDivisionError("boom")
        done.append(name)
        return 0

    with pytest.raises(ZeroDivisionError):
        P._inspect_parallel([f"c{i}" for i in range(40)], arrays, inspect)
    assert len(done) < 39


def test_decoded_columns_are_not_views_of_the_file(tmp_path, rng, path_kind):
    """Uncompressed PLAIN float64 pages could be handed out as slices of the file's bytes: they
    are not (the log is unchanged when the file is rewritten in place afterwards)."""
    df = synthetic_frame(rng, n=2000)
    p = tmp_path / "plain.parquet"
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), p, compression="none", use_dictionary=False)
    log = load_sweep(p)
    before = log.data.copy()
    size = p.stat().st_size
    with open(p, "r+b") as f:  # same inode, same size: a shared mapping would see this
        f.write(b"\0" * size)
    pd.testing.assert_frame_equal(log.data, before, check_exact=True)


def test_validation_reads_each_column_once(tmp_path, rng, path_kind, monkeypatch):
    """The facts the reader found are the ones validation uses: channel_stats runs once per
    channel and the time steps are scanned once (a regression to a second pass fails here)."""
    log = check_sweep(synthetic_frame(rng, n=3000))
    p = tmp_path / "once.parquet"
    save_sweep(log, p)
    calls: list[int] = []
    steps: list[int] = []
    real_stats, real_steps = C.channel_stats, C._step_range
    monkeypatch.setattr(C, "channel_stats", lambda x: calls.append(x.size) or real_stats(x))
    monkeypatch.setattr(C, "_step_range", lambda t: steps.append(t.size) or real_steps(t))
    back = load_sweep(p)
    assert len(calls) == len(back.channels) - 1 and len(steps) == 1
    pd.testing.assert_frame_equal(back.data, log.data, check_exact=True)


def test_facts_of_another_array_are_not_used():
    """Facts are used for exactly the array they were found in: facts saying "no NaN, no step
    problem" for other arrays do not hide a gap or a duplicated time stamp."""
    t = np.arange(500) / 1000.0
    z = np.sin(t)
    z[100:107] = np.nan
    cols = {"t": t, "z": z, "p_a": np.full(500, 5e6) + t, "p_b": np.full(500, 4e6) - t}
    clean_z = np.sin(t)
    lying = {"z": (clean_z, C.inspect_column(clean_z, False)), "t": (t.copy(), C.inspect_column(t, True))}
    with pytest.raises(DataQualityError, match=r"gap of 7 missing samples \(rows 101-107\)"):
        C._check(cols, inspected=lying)
    dup = t.copy()
    dup[50] = dup[49]
    cols = {"t": dup, "z": np.sin(t), "p_a": cols["p_a"], "p_b": cols["p_b"]}
    with pytest.raises(DataQualityError, match="duplicated time stamp"):
        C._check(cols, inspected={"t": (t, C.inspect_column(t, True))})


def _case_frames(rng) -> dict[str, tuple[pd.DataFrame, dict]]:
    """One frame per validation case the fast path touches; the second item: file units."""
    n = 3000
    base = synthetic_frame(rng, n=n, dof=1)
    out: dict[str, tuple[pd.DataFrame, dict]] = {}

    def case(name, fn, units=None):
        d = base.copy()
        fn(d)
        out[name] = (d, units or {})

    case("nan in t", lambda d: d.__setitem__("t", d["t"].where(d.index != 77)))
    case("duplicated t", lambda d: d.loc.__setitem__((500, "t"), d.loc[499, "t"]))
    case("t backwards", lambda d: d.loc.__setitem__((900, "t"), d.loc[899, "t"] - 1e-4))
    case("jitter resampled", lambda d: d.__setitem__("t", d["t"] + 2e-5 * np.sin(np.arange(n))))
    case("jitter too large", lambda d: d.__setitem__("t", np.r_[d["t"][:1500], d["t"][1500:] + 0.5]))
    case("rate too fast", lambda d: d.__setitem__("t", d["t"] * 1e-3))
    case("short gap", lambda d: d.loc.__setitem__((slice(300, 303), "p_a"), np.nan))
    case("gap of 6", lambda d: d.loc.__setitem__((slice(200, 205), "p_b"), np.nan))
    case("edge gap", lambda d: d.loc.__setitem__((slice(0, 2), "z"), np.nan))
    case("empty optional", lambda d: d.__setitem__("q_a", np.nan))
    case("clipped max", lambda d: d.loc.__setitem__((slice(1000, 1039), "p_a"), d["p_a"].max() + 1.0))
    case("clipped min", lambda d: d.loc.__setitem__((slice(10, 49), "z"), d["z"].min() - 1e-3))
    case("constant", lambda d: d.__setitem__("z_ref", 0.25))
    case("pressure in bar", lambda d: d.__setitem__("p_b", d["p_b"] / 1e5))
    case("mm with a gap", lambda d: d.loc.__setitem__((slice(40, 47), "z"), np.nan), {"z": "mm"})
    case("mm clipped", lambda d: d.loc.__setitem__((slice(60, 99), "z"), d["z"].max() + 1e-3), {"z": "mm"})
    case("ms time", lambda d: None, {"t": "ms"})
    return out


def _outcome(fn):
    """("error", type, message without the path) or ("ok", warnings, data)."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        try:
            log = fn()
        except RigidError as e:
            return "error", type(e).__name__, str(e).split(": ", 1)[1]
    return "ok", [str(w.message).split(": ", 1)[1] for w in rec], log.data


@pytest.mark.parametrize("case", list(_case_frames(np.random.default_rng(1))))
def test_every_case_names_the_same_channel_and_rows(tmp_path, path_kind, case):
    """Each validation case on a Parquet log (fast path) ends as check_sweep ends on the same
    values: the same error naming the same channel and row(s), or the same warnings and data."""
    df, units = _case_frames(np.random.default_rng(1))[case]
    p = tmp_path / "case.parquet"
    headers = {c: f"{c} [{units[c]}]" if c in units else c for c in df.columns}
    scale = {"mm": 1e3, "ms": 1e3}
    file_df = pd.DataFrame({headers[c]: df[c] * scale[units[c]] if c in units else df[c] for c in df.columns})
    pq.write_table(pa.Table.from_pandas(file_df, preserve_index=False), p)
    factor = {c: unit_factor(u, quantity=CHANNEL_QUANTITY[c]) for c, u in units.items()}  # as the loader converts
    si = pd.DataFrame({c: file_df[headers[c]] * factor[c] if c in units else file_df[c] for c in df.columns})
    fast = _outcome(lambda: load_sweep(p))
    ref = _outcome(lambda: check_sweep(si, path=str(p), units=units))
    assert fast[:2] == ref[:2] if fast[0] == "error" else fast[0] == ref[0]
    if fast[0] == "ok":
        assert fast[1] == ref[1]
        pd.testing.assert_frame_equal(fast[2], ref[2], check_exact=True)
    else:
        assert fast[2] == ref[2]


def test_damaged_column_is_one_line_in_both_paths(tmp_path, rng, path_kind):
    """A column chunk damaged in the middle of the file: SweepFormatError, and the file can be
    replaced and loaded again at once."""
    log = check_sweep(synthetic_frame(rng, n=3000))
    p = tmp_path / "bad.parquet"
    save_sweep(log, p)
    meta = pq.read_metadata(p)
    col = meta.row_group(0).column(5)
    start = col.dictionary_page_offset or col.data_page_offset
    raw = bytearray(p.read_bytes())
    raw[start + 20: start + 200] = b"\xff" * 180  # page header and data of one column
    p.write_bytes(bytes(raw))
    with pytest.raises(SweepFormatError, match="bad.parquet"):
        load_sweep(p)
    save_sweep(log, p)
    assert load_sweep(p).source.sha256 == _sha(p)


def test_selected_channels_and_sha(tmp_path, rng, path_kind):
    """Only the selected columns (t always): their values, facts and the whole file's hash."""
    log = check_sweep(synthetic_frame(rng, n=2500))
    p = tmp_path / "sel.parquet"
    save_sweep(log, p)
    wanted = {"t", "z_left", "z_right", "p_left_a", "p_left_b", "p_right_a", "p_right_b"}
    part = load_sweep(p, channels=sorted(wanted - {"t"}))
    assert part.channels == tuple(c for c in log.channels if c in wanted)  # in the file's order
    for c in part.channels:
        assert part.channel(c).tobytes() == log.channel(c).tobytes()
    assert part.source.sha256 == _sha(p)


def test_concurrent_loads_share_the_inspecting_threads(tmp_path, rng, monkeypatch):
    """Several threads loading at once (the inspecting pool busy with the others' columns): each
    load finishes with its own file's values and hash."""
    from concurrent.futures import ThreadPoolExecutor

    monkeypatch.setattr(P, "PARALLEL_MIN_VALUES", 0)
    monkeypatch.setattr(P, "_threads", lambda: 3)
    logs, paths = [], []
    for i in range(4):
        lg = check_sweep(synthetic_frame(np.random.default_rng(i), n=2000 + 500 * i))
        paths.append(tmp_path / f"c{i}.parquet")
        save_sweep(lg, paths[-1])
        logs.append(lg)
    with ThreadPoolExecutor(4) as ex:
        got = list(ex.map(load_sweep, paths * 3))
    for k, back in enumerate(got):
        pd.testing.assert_frame_equal(back.data, logs[k % 4].data, check_exact=True)
        assert back.source.sha256 == _sha(paths[k % 4])


# -- the digest: computed from the bytes parsed, known at the return -----------------------------

def _open_by_us(p) -> tuple[int, int]:
    """(descriptors of this process open on p, mappings of p) - Linux /proc."""
    target = os.path.realpath(p)
    fds = 0
    for fd in os.listdir("/proc/self/fd"):
        try:
            fds += os.readlink(f"/proc/self/fd/{fd}") == target
        except OSError:
            pass
    with open("/proc/self/maps") as f:
        maps = sum(line.rstrip().endswith(target) for line in f)
    return fds, maps


needs_proc = pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs Linux /proc")


def test_digest_is_a_plain_string_at_the_return(tmp_path, rng):
    """``Source.sha256`` is the file's digest as a str when load_sweep returns; equality,
    pickling and dataclasses.replace keep it."""
    import dataclasses
    import pickle

    log0 = check_sweep(synthetic_frame(rng, n=3000))
    p = tmp_path / "now.parquet"
    save_sweep(log0, p)
    log = load_sweep(p)
    assert type(object.__getattribute__(log.source, "sha256")) is str and log.source.sha256 == _sha(p)
    pd.testing.assert_frame_equal(log.data, log0.data, check_exact=True)
    back = pickle.loads(pickle.dumps(log.source))
    assert back == log.source and hash(back) == hash(log.source) and back.sha256 == _sha(p)
    assert dataclasses.replace(log.source, path="x").sha256 == _sha(p)


@needs_proc
def test_file_truncated_or_replaced_after_the_load(tmp_path, rng):
    """The file rewritten in place (same inode, truncated) or replaced after the load: the log
    and its digest are the ones of the file that was read (nothing of the file is held)."""
    log0 = check_sweep(synthetic_frame(rng, n=4000))
    p = tmp_path / "rewritten.parquet"
    save_sweep(log0, p)
    first = _sha(p)
    log = load_sweep(p)
    assert _open_by_us(p) == (0, 0)
    ino = p.stat().st_ino
    pq.write_table(pa.table({"t": np.arange(10.0)}), p)  # truncates the same file
    assert p.stat().st_ino == ino and _sha(p) != first
    assert log.source.sha256 == first
    pd.testing.assert_frame_equal(log.data, log0.data, check_exact=True)
    save_sweep(check_sweep(synthetic_frame(np.random.default_rng(99), n=2000)), p)  # a new file
    assert log.source.sha256 == first


@needs_proc
def test_descriptor_released_after_a_load_and_after_a_failed_one(tmp_path, rng):
    """No descriptor or mapping of the file is left after a load, nor after a load that fails
    after decoding (time going backwards)."""
    p = tmp_path / "fd.parquet"
    save_sweep(check_sweep(synthetic_frame(rng, n=3000)), p)
    log = load_sweep(p)
    assert _open_by_us(p) == (0, 0)
    assert log.source.sha256 == _sha(p)
    df = synthetic_frame(rng, n=3000)
    df.loc[900, "t"] = df.loc[899, "t"] - 1e-4
    bad = tmp_path / "backwards.parquet"
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), bad)
    with pytest.raises(DataQualityError, match="backwards.parquet"):
        load_sweep(bad)
    assert _open_by_us(bad) == (0, 0)
