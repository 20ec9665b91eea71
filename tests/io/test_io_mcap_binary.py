"""MCAP ``rigid-f64le`` messages (little-endian float64 blocks): round trips, agreement with the
JSON encoding of the same samples, and damaged payloads (one clear error, never a traceback)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pandas as pd
import pytest

import rigid.io._mcap as M
from rigid.exceptions import RigidError, SweepFormatError
from rigid.io import check_sweep, load_sweep, save_sweep

from conftest import synthetic_frame, synthetic_rig


def _write(path, blocks, *, fields, log_times=None, units=None, topic="/sweep", metadata=None, json_topic=None):
    """Binary blocks (2-D arrays, one row per field, or raw bytes) written with mcap's writer."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="test")
        meta = dict(metadata) if metadata is not None else {"fields": json.dumps(fields)}
        if units:
            meta["units"] = json.dumps(units)
        ch = w.register_channel(topic=topic, message_encoding=M.BINARY_ENCODING, schema_id=0, metadata=meta)
        for i, b in enumerate(blocks):
            lt = i * 1_000_000 if log_times is None else log_times[i]
            data = b if isinstance(b, bytes) else np.ascontiguousarray(b, dtype="<f8").tobytes()
            w.add_message(ch, log_time=lt, publish_time=lt, data=data, sequence=i)
        if json_topic is not None:
            name, msgs = json_topic
            jc = w.register_channel(topic=name, message_encoding="json", schema_id=0, metadata={})
            for i, m in enumerate(msgs):
                lt = i * 1_000_000 if log_times is None else log_times[i]
                w.add_message(jc, log_time=lt, publish_time=lt, data=json.dumps(m).encode(), sequence=i)
        w.finish()


def _channels(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return list(summary.channels.values())


@pytest.mark.parametrize("block", [1, 7, 1000])
def test_binary_round_trip_is_bit_exact_and_equals_json(tmp_path, rng, block):
    df = synthetic_frame(rng, n=2500)
    df.loc[40, "p_left_a"] = -0.0
    log = check_sweep(df, rig=synthetic_rig())
    save_sweep(log, tmp_path / "b.mcap", block_size=block, units={"z_left": "mm", "p_left_a": "bar"})
    save_sweep(log, tmp_path / "j.mcap", block_size=block, units={"z_left": "mm", "p_left_a": "bar"},
               mcap_encoding="json")
    (ch,) = _channels(tmp_path / "b.mcap")
    assert ch.message_encoding == M.BINARY_ENCODING and json.loads(ch.metadata["fields"])[0] == "t"
    assert _channels(tmp_path / "j.mcap")[0].message_encoding == "json"
    b, j = load_sweep(tmp_path / "b.mcap"), load_sweep(tmp_path / "j.mcap")
    pd.testing.assert_frame_equal(b.data, j.data, check_exact=True)
    assert b.rig == log.rig and b.warnings == j.warnings
    plain = tmp_path / "si.mcap"
    save_sweep(log, plain, block_size=block)
    pd.testing.assert_frame_equal(load_sweep(plain).data, log.data, check_exact=True)  # SI: bit-exact
    assert np.signbit(load_sweep(plain).channel("p_left_a")[40])


def test_nan_gap_is_handled_as_in_json(tmp_path, rng):
    df = synthetic_frame(rng, n=3000)
    df.loc[100:103, "z_left"] = np.nan  # a short gap: interpolated, with a warning
    log = pd.DataFrame(df)
    from rigid.io import SweepLog

    raw = SweepLog(data=log)
    save_sweep(raw, tmp_path / "b.mcap")
    save_sweep(raw, tmp_path / "j.mcap", mcap_encoding="json")
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        b, j = load_sweep(tmp_path / "b.mcap"), load_sweep(tmp_path / "j.mcap")
    pd.testing.assert_frame_equal(b.data, j.data, check_exact=True)
    assert not np.isnan(b.channel("z_left")).any()
    assert [w.replace("b.mcap", "") for w in b.warnings] == [w.replace("j.mcap", "") for w in j.warnings]
    assert any("missing samples" in w for w in b.warnings)
    df.loc[100:120, "z_left"] = np.nan  # a long gap: the same error from both encodings
    save_sweep(SweepLog(data=df), tmp_path / "b2.mcap")
    save_sweep(SweepLog(data=df), tmp_path / "j2.mcap", mcap_encoding="json")
    msgs = []
    for name in ("b2.mcap", "j2.mcap"):
        with pytest.raises(RigidError) as e:
            load_sweep(tmp_path / name)
        msgs.append(str(e.value).replace(name, ""))
    assert msgs[0] == msgs[1] and "gap of 21 missing samples" in msgs[0]


def test_ragged_blocks_out_of_order_and_without_t(tmp_path):
    n, step = 2050, 100
    x = np.sin(np.arange(n) * 0.01)
    blocks, jmsgs, lts = [], [], []
    for i0 in range(0, n, step):
        i1 = min(i0 + step, n)
        blocks.append(np.vstack([x[i0:i1], 5e6 + np.arange(i0, i1, dtype=float)]))
        jmsgs.append({"z": list(x[i0:i1]), "p_a": list(5e6 + np.arange(i0, i1, dtype=float))})
        lts.append(i0 * 1_000_000)
    order = list(range(len(blocks)))
    order[3], order[4] = order[4], order[3]  # two blocks written out of log-time order
    bp, jp = tmp_path / "b.mcap", tmp_path / "j.mcap"
    _write(bp, [blocks[i] for i in order], fields=["z", "p_a"], log_times=[lts[i] for i in order])
    from test_io_speed_paths import _write as write_json

    write_json(jp, [jmsgs[i] for i in order], log_times=[lts[i] for i in order])
    b, j = M.read_mcap(str(bp)), M.read_mcap(str(jp))
    assert list(b.columns) == list(j.columns) == ["t", "z", "p_a"]
    for k in b.columns:
        assert b.columns[k].tobytes() == j.columns[k].tobytes(), k
    np.testing.assert_array_equal(b.columns["z"], x)  # back in log-time order
    assert b.units["t"] == "ns" and b.columns["t"].size == n


def test_binary_and_json_topics_merge(tmp_path):
    t = np.arange(300) / 1000.0
    blocks = [np.vstack([t[:150], np.zeros(150)]), np.vstack([t[150:], np.ones(150)])]
    jmsgs = [{"t": list(t[:150]), "p_a": [1e6] * 150}, {"t": list(t[150:]), "p_a": [2e6] * 150}]
    p = tmp_path / "mix.mcap"
    _write(p, blocks, fields=["t", "z [mm]"], json_topic=("/pressures", jmsgs))
    raw = M.read_mcap(str(p))
    assert list(raw.columns) == ["t", "z", "p_a"] and raw.units["z"] == "mm"
    np.testing.assert_array_equal(raw.columns["p_a"], np.r_[[1e6] * 150, [2e6] * 150])


@pytest.mark.parametrize("blocks, meta, pattern", [
    ([np.zeros((2, 10)), np.zeros((2, 10)).tobytes()[:-3]], None, r"message 2: 157 bytes are not a whole number"),
    ([np.zeros((2, 10)).tobytes() + b"\0" * 8], None, r"message 1: 168 bytes are not a whole number of samples of 2"),
    ([np.zeros((2, 10))], {}, r"needs the metadata entry 'fields'"),
    ([np.zeros((2, 10))], {"fields": "not json"}, r"needs the metadata entry 'fields'"),
    ([np.zeros((2, 10))], {"fields": json.dumps(["t", "t"])}, r"distinct field names"),
    ([np.zeros((2, 10))], {"fields": json.dumps(["t", 3])}, r"distinct field names"),
    ([np.zeros((2, 10))], {"fields": json.dumps([])}, r"distinct field names"),
])
def test_damaged_payloads_name_topic_and_message(tmp_path, blocks, meta, pattern):
    p = tmp_path / "bad.mcap"
    _write(p, blocks, fields=["t", "z"], metadata=meta)
    with pytest.raises(SweepFormatError, match=pattern) as e:
        load_sweep(p)
    assert "bad.mcap" in str(e.value) and "/sweep" in str(e.value)


def test_truncated_and_flipped_binary_files_fail_cleanly(tmp_path, rng):
    log = check_sweep(synthetic_frame(rng, n=3000), rig=synthetic_rig())
    good = tmp_path / "good.mcap"
    save_sweep(log, good)
    data = good.read_bytes()
    for frac in (0.2, 0.5, 0.9, 0.999):
        p = tmp_path / f"cut{frac}.mcap"
        p.write_bytes(data[: int(len(data) * frac)])
        with pytest.raises(SweepFormatError, match=r"cut.*mcap"):
            load_sweep(p)
    fuzz = np.random.default_rng(7)
    outcomes = set()
    for i in range(25):  # byte flips anywhere: a clear rigid error or a log, never anything else
        b = bytearray(data)
        for pos in fuzz.integers(0, len(b), size=3):
            b[pos] ^= int(fuzz.integers(1, 256))
        p = tmp_path / f"flip{i}.mcap"
        p.write_bytes(bytes(b))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                load_sweep(p)
            outcomes.add("loaded")
        except RigidError as e:
            assert f"flip{i}.mcap" in str(e)
            outcomes.add("error")
    assert "error" in outcomes  # CRCs catch most flips


def test_declared_size_of_binary_file_is_checked(tmp_path, monkeypatch):
    from rigid.exceptions import DataQualityError
    from rigid.io import SweepLog

    t = np.arange(20_000) / 1000.0
    p = tmp_path / "s.mcap"
    save_sweep(SweepLog(data=pd.DataFrame({"t": t, "z": 1e-3 * np.sin(t), "p_a": 5e6 + t, "p_b": 5e6 - t})), p)
    monkeypatch.setenv("RIGID_MEMORY_LIMIT", "2M")  # 80 000 values x 32 B = 2.6 MB (JSON's /20 would say 1 MB)
    with pytest.raises(DataQualityError, match="MCAP summary"):
        load_sweep(p)


def test_bad_encoding_option(tmp_path, log):
    with pytest.raises(ValueError, match="mcap_encoding"):
        save_sweep(log, tmp_path / "x.mcap", mcap_encoding="cbor")
    assert not (tmp_path / "x.mcap").exists()
