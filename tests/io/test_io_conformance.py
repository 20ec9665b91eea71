"""The same synthetic SweepLog written in every format reads back identical."""

import gzip
import hashlib

import numpy as np
import pandas as pd
import pytest

from conftest import synthetic_frame, synthetic_rig
from rigid.io import check_sweep, load_sweep, save_sweep

FORMATS = ["csv", "csv.gz", "parquet", "mcap", "mf4", "tdms"]


def _optional(ext):
    if ext == "mf4":
        pytest.importorskip("asammdf")
    if ext == "tdms":
        pytest.importorskip("nptdms")


@pytest.mark.parametrize("ext", FORMATS)
def test_round_trip_bit_exact(tmp_path, log, ext):
    _optional(ext)
    p = tmp_path / f"sweep.{ext}"
    save_sweep(log, p)
    back = load_sweep(p)
    assert back.channels == log.channels
    for c in log.channels:
        np.testing.assert_array_equal(back.channel(c), log.channel(c), err_msg=c)  # bit-exact
    assert back.rig == log.rig
    assert back.source.format == ("mdf" if ext == "mf4" else ext)
    assert back.source.sha256 == hashlib.sha256(p.read_bytes()).hexdigest()  # the file's identity
    assert back.warnings == ()


def test_mcap_per_sample_equals_blocks(tmp_path, log):
    save_sweep(log, tmp_path / "a.mcap", block_size=1)
    save_sweep(log, tmp_path / "b.mcap", block_size=333)
    a, b = load_sweep(tmp_path / "a.mcap"), load_sweep(tmp_path / "b.mcap")
    for c in log.channels:
        np.testing.assert_array_equal(a.channel(c), log.channel(c))
        np.testing.assert_array_equal(b.channel(c), log.channel(c))


@pytest.mark.parametrize("ext", FORMATS)
def test_engineering_units_give_same_si(tmp_path, log, ext):
    _optional(ext)
    units = {"t": "ms", "z_left": "mm", "z_right": "um", "p_left_a": "bar", "p_left_b": "MPa",
             "p_right_a": "psi", "p_right_b": "kPa", "q_left_a": "l/min", "q_right_a": "cm3/s"}
    p = tmp_path / f"eng.{ext}"
    save_sweep(log, p, units=units)
    back = load_sweep(p)
    for c in log.channels:
        np.testing.assert_allclose(back.channel(c), log.channel(c), rtol=1e-14, atol=0, err_msg=c)


def test_csv_header_carries_units(tmp_path, log):
    p = tmp_path / "eng.csv"
    save_sweep(log, p, units={"z_left": "mm", "p_left_a": "bar"})
    header = p.read_text().splitlines()[0]
    assert "z_left [mm]" in header and "p_left_a [bar]" in header


@pytest.mark.parametrize("t_unit, z_unit, p_unit, q_unit", [
    ("s", "m", "Pa", "m3/s"), ("ms", "mm", "bar", "l/min"), ("us", "um", "MPa", "L/min"),
    ("ns", "µm", "psi", "cm3/s"),
])
def test_hand_written_csv_unit_variants(tmp_path, frame, t_unit, z_unit, p_unit, q_unit):
    from rigid.units import from_si

    f = synthetic_frame(np.random.default_rng(1), dof=1)
    out = pd.DataFrame({
        f"t [{t_unit}]": from_si(f["t"].to_numpy(), t_unit),
        f"z [{z_unit}]": from_si(f["z"].to_numpy(), z_unit),
        f"p_a [{p_unit}]": from_si(f["p_a"].to_numpy(), p_unit),
        f"p_b [{p_unit}]": from_si(f["p_b"].to_numpy(), p_unit),
        f"q_a [{q_unit}]": from_si(f["q_a"].to_numpy(), q_unit),
    })
    p = tmp_path / "var.csv"
    out.to_csv(p, index=False, float_format="%.17g", encoding="utf-8")
    back = load_sweep(p)
    for c in ("t", "z", "p_a", "p_b", "q_a"):
        np.testing.assert_allclose(back.channel(c), f[c].to_numpy(), rtol=1e-14, err_msg=c)
    assert back.dof == 1


def test_renamed_channels_map_through_rig(tmp_path, rng):
    f = synthetic_frame(rng, dof=1)
    rig = synthetic_rig(dof=1, channels={"LVDT": "z", "PA": "p_a", "PB": "p_b", "time": "t"})
    raw = f.rename(columns={"z": "LVDT [mm]", "p_a": "PA [bar]", "p_b": "PB", "t": "time"})
    raw["LVDT [mm]"] *= 1e3
    raw["PA [bar]"] /= 1e5
    p = tmp_path / "renamed.csv"
    raw.to_csv(p, index=False, float_format="%.17g")
    from rigid.io import write_rig

    write_rig(rig, tmp_path / "renamed.rig.toml")  # found beside the log
    back = load_sweep(p)
    assert set(back.channels) == {"t", "z_ref", "z", "p_a", "p_b", "q_a"}
    np.testing.assert_allclose(back.channel("z"), f["z"].to_numpy(), rtol=1e-14)
    np.testing.assert_allclose(back.channel("p_a"), f["p_a"].to_numpy(), rtol=1e-14)
    assert back.rig == rig


def test_sidecar_stem_of_csv_gz(tmp_path, log):
    p = tmp_path / "a.csv.gz"
    save_sweep(log, p)
    assert (tmp_path / "a.rig.toml").is_file()
    with gzip.open(p, "rt") as fh:
        assert fh.readline().startswith('"t"')
    assert load_sweep(p).rig == log.rig


def test_explicit_rig_wins(tmp_path, log):
    p = tmp_path / "s.parquet"
    save_sweep(log, p)
    other = synthetic_rig(dof=2)
    other = type(other)(name="other", dof=2)
    assert load_sweep(p, other).rig.name == "other"
    assert load_sweep(p).rig == log.rig  # embedded


@pytest.mark.parametrize("ext", ["csv", "parquet", "mcap"])
def test_channels_subset(tmp_path, log, ext):
    p = tmp_path / f"s.{ext}"
    save_sweep(log, p)
    back = load_sweep(p, channels=["z_left", "p_left_a"])
    assert back.channels == ("t", "z_left", "p_left_a")
    np.testing.assert_array_equal(back.channel("p_left_a"), log.channel("p_left_a"))


def test_parquet_reads_only_requested_columns(tmp_path, log, monkeypatch):
    import pyarrow.parquet as pq

    p = tmp_path / "s.parquet"
    save_sweep(log, p)
    seen = []
    real = pq.ParquetFile.read

    def spy(self, columns=None, **kw):
        seen.append(columns)
        return real(self, columns=columns, **kw)

    monkeypatch.setattr(pq.ParquetFile, "read", spy)
    back = load_sweep(p, channels=["z_left"])
    assert seen == [["t", "z_left"]]  # one read, of the two columns only
    assert back.channels == ("t", "z_left")


def test_mcap_without_t_uses_log_time(tmp_path, rng):
    import json

    from mcap.writer import Writer

    f = synthetic_frame(rng, n=500, dof=1)
    p = tmp_path / "lt.mcap"
    t0 = 1_700_000_000_000_000_000
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        ch = w.register_channel("/s", "json", 0, metadata={"units": json.dumps({"z": "mm"})})
        for i in range(len(f)):
            msg = {"z": f["z"][i] * 1e3, "p_a [bar]": f["p_a"][i] / 1e5, "p_b": f["p_b"][i]}
            w.add_message(ch, log_time=t0 + i * 1_000_000, publish_time=0, data=json.dumps(msg).encode())
        w.finish()
    back = load_sweep(p)
    np.testing.assert_allclose(back.t, np.arange(500) * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(back.channel("z"), f["z"].to_numpy(), rtol=1e-14)
    np.testing.assert_allclose(back.channel("p_a"), f["p_a"].to_numpy(), rtol=1e-14)


def test_mcap_blocks_without_t(tmp_path, rng):
    import json

    from mcap.writer import Writer

    f = synthetic_frame(rng, n=1000, dof=1)
    p = tmp_path / "blk.mcap"
    with open(p, "wb") as fh:
        w = Writer(fh)
        w.start()
        ch = w.register_channel("/s", "json", 0)
        for b in range(10):
            sl = slice(100 * b, 100 * (b + 1))
            msg = {k: f[k].to_numpy()[sl].tolist() for k in ("z", "p_a", "p_b")}
            w.add_message(ch, log_time=b * 100_000_000, publish_time=0, data=json.dumps(msg).encode())
        w.finish()
    back = load_sweep(p)
    np.testing.assert_allclose(back.t, np.arange(1000) * 1e-3, atol=1e-12)
    np.testing.assert_array_equal(back.channel("p_a"), f["p_a"].to_numpy())


def test_input_file_not_modified(tmp_path, log):
    p = tmp_path / "s.csv"
    save_sweep(log, p)
    before = p.read_bytes()
    load_sweep(p)
    assert p.read_bytes() == before


def test_check_sweep_on_frame_and_log(frame):
    a = check_sweep(frame)
    b = check_sweep(a)
    assert a.dof == 2 and b.n_samples == len(frame)
    np.testing.assert_array_equal(b.channel("z_left"), frame["z_left"].to_numpy())
