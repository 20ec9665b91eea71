"""Fuzzing every reader through ``rigid.io.load_sweep``.

Small valid logs (CSV, CSV.gz, Parquet, MCAP compressed and uncompressed, and the rig TOML
beside a CSV) are mutated by hypothesis: random byte changes, insertions, truncations, header
edits (CSV header line, Parquet column names and key-value metadata, MCAP field names and
channel metadata) and rig-file line edits.  Whatever the damage, ``load_sweep`` must either
return a log or raise the documented :class:`rigid.exceptions.RigidError` family: never another
exception type, never a numpy RuntimeWarning, never a hang.  Each load runs in a worker process
with a time limit.

``RIGID_FUZZ_EXAMPLES`` sets the number of examples per target (default 400; e.g. 10000 for a
long run: ``RIGID_FUZZ_EXAMPLES=10000 pytest tests/hardening/test_hard_fuzz.py``).
"""

from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from _hard_worker import load_outcome
from rigid.io import CylinderSpec, RigDescription, check_sweep, save_sweep

EXAMPLES = int(os.environ.get("RIGID_FUZZ_EXAMPLES", "400"))
#: a tiny log loads in milliseconds; anything near this is a hang
TIME_LIMIT_S = 20.0
N_SAMPLES = 160

#: bugs found by this fuzzer and reported to the lead, tolerated (so that CI stays green) until
#: fixed: (target, exception type, last rigid frame substring).  Remove an entry once fixed; the
#: test then fails again on the same input if the fix is incomplete.
# loader bugs the fuzzer found are fixed at the format boundary (rigid.io.load._guard turns any
# decoder error into SweepFormatError); keep this empty - a new finding is a failing test
KNOWN_BUGS: tuple[tuple[str, str, str], ...] = ()

_TARGETS = ("csv", "csv.gz", "parquet", "mcap", "mcap-raw", "rig")


def _frame(rng: np.random.Generator) -> pd.DataFrame:
    n = N_SAMPLES
    t = np.arange(n) / 1000.0
    ph = 2 * np.pi * np.cumsum(1.0 + 6.0 * t / t[-1]) / 1000.0
    d = {"t": t, "z_ref": 0.005 * np.sin(ph)}
    for s in ("left", "right"):
        d[f"z_{s}"] = 0.005 * np.sin(ph - 0.1) + 1e-6 * rng.standard_normal(n)
        d[f"p_{s}_a"] = 6e6 + 4e5 * np.sin(ph + 0.3) + 2e3 * rng.standard_normal(n)
        d[f"p_{s}_b"] = 6e6 - 4e5 * np.sin(ph + 0.3) + 2e3 * rng.standard_normal(n)
        d[f"q_{s}_a"] = 1e-4 * np.cos(ph) + 1e-7 * rng.standard_normal(n)
    return pd.DataFrame(d)


def _rig() -> RigDescription:
    cyl = CylinderSpec(piston_area_m2=0.016, chamber_volume_m3=1.15e-3)
    return RigDescription(name="fuzz oscillator", dof=2, cylinder_left=cyl, cylinder_right=cyl,
                          l_h_left_m=1.25, l_h_right_m=1.15, known={"mass_kg": 12000.0},
                          channels={"LVDT_L": "z_left"})


def _write_mcap(path: Path, fields: dict[str, list], units_meta: str, rig_text: str | None,
                *, compressed: bool, block: int = 40) -> None:
    """An MCAP log written directly with mcap's writer, so field names can be anything."""
    from mcap.writer import CompressionType, Writer

    n = len(next(iter(fields.values())))
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD if compressed else CompressionType.NONE)
        w.start(profile="", library="rigid-fuzz")
        ch = w.register_channel(topic="sweep", message_encoding="json", schema_id=0,
                                metadata={"units": units_meta})
        for seq, i0 in enumerate(range(0, n, block)):
            msg = {k: v[i0:i0 + block] for k, v in fields.items()}
            w.add_message(ch, log_time=i0 * 1_000_000, publish_time=i0 * 1_000_000,
                          data=json.dumps(msg).encode(), sequence=seq)
        if rig_text is not None:
            w.add_metadata("rig", {"toml": rig_text})
        w.finish()


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> dict[str, bytes]:
    """Valid files (bytes) for every target, all loading without error."""
    from rigid.io import load_sweep
    from rigid.io.rig import rig_to_toml

    d = tmp_path_factory.mktemp("fuzz_src")
    log = check_sweep(_frame(np.random.default_rng(20240801)), rig=_rig())
    units = {"z_left": "mm", "p_left_a": "bar", "t": "ms"}
    out: dict[str, bytes] = {}
    for fmt in ("csv", "csv.gz", "parquet", "mcap"):
        p = d / f"s.{fmt}"
        save_sweep(log, p, units=units)
        out[fmt] = p.read_bytes()
    out["rig"] = (d / "s.rig.toml").read_bytes()
    fields = {k: log.data[k].tolist() for k in log.channels}
    _write_mcap(d / "raw.mcap", fields, json.dumps({}), rig_to_toml(_rig()), compressed=False)
    out["mcap-raw"] = (d / "raw.mcap").read_bytes()
    for name in ("s.csv", "s.csv.gz", "s.parquet", "s.mcap", "raw.mcap"):
        load_sweep(d / name)  # the unmutated sources are valid
    return out


@pytest.fixture(scope="module")
def worker():
    """One spawned worker process; replaced when a load overruns its time limit."""
    ctx = multiprocessing.get_context("spawn")
    box = {"pool": ctx.Pool(1)}

    def run(path: str) -> dict:
        res = box["pool"].apply_async(load_outcome, (path,))
        try:
            return res.get(timeout=TIME_LIMIT_S)
        except multiprocessing.TimeoutError:
            box["pool"].terminate()
            box["pool"] = ctx.Pool(1)
            return {"kind": "hang", "elapsed_s": TIME_LIMIT_S, "runtime_warnings": []}
    run("/nonexistent.csv")  # warm up: import rigid in the worker before the first timed case
    yield run
    box["pool"].terminate()


# -- mutations ---------------------------------------------------------------------------
_TOKENS = [b"", b",", b";", b"\t", b"\"", b"[", b"]", b"[mm]", b"[bar]", b"[xx]", b"[ms]", b"[kN]", b"nan",
           b"NaN", b"inf", b"-inf", b"1e999", b"-1", b"0", b"1e-320", b"z_left", b"t", b"z_left [mm]",
           b"\x00", b"\xff\xfe", b"\xc3\xa9", b"\r", b"\n", b" ", b"=", b"dof = 3", b"dof = 1",
           b"[channels]", b"\"LVDT_L\" = \"t\"", b"piston_area_m2 = -1", b"[known]", b"mass_kg = \"x\"",
           b"chamber_volume_m3 = 0", b"'''", b"{", b"}", b"1" * 40]

byte_edit = st.tuples(st.just("set"), st.integers(0, 1 << 30), st.integers(0, 255))
insert = st.tuples(st.just("insert"), st.integers(0, 1 << 30), st.binary(min_size=1, max_size=16))
delete = st.tuples(st.just("delete"), st.integers(0, 1 << 30), st.integers(1, 64))
truncate = st.tuples(st.just("truncate"), st.floats(0.0, 1.0), st.just(0))
line_edit = st.tuples(st.just("line"), st.integers(0, 40),
                      st.one_of(st.sampled_from(_TOKENS), st.binary(max_size=12)))
mutations = st.lists(st.one_of(byte_edit, insert, delete, truncate, line_edit), min_size=1, max_size=6)


def _mutate(data: bytes, ops: list[tuple]) -> bytes:
    b = bytearray(data)
    for op, a, c in ops:
        if op == "truncate":
            b = b[: int(a * len(b))]
            continue
        if not b:
            continue
        i = a % len(b)
        if op == "set":
            b[i] = c
        elif op == "insert":
            b[i:i] = c
        elif op == "delete":
            del b[i:i + c]
        else:  # line: replace a field (or the whole line) of one of the first lines with a token
            lines = bytes(b).split(b"\n")
            k = a % min(len(lines), 12)
            parts = lines[k].split(b",") if b"," in lines[k] else lines[k].split(b" ")
            parts[(a * 7 + len(c)) % len(parts)] = c
            lines[k] = (b"," if b"," in lines[k] else b" ").join(parts)
            b = bytearray(b"\n".join(lines))
    return bytes(b)


def _gz_inner_mutation(data: bytes, ops: list[tuple]) -> bytes:
    """Mutate the CSV text inside a .csv.gz, then compress it again (valid gzip, bad CSV)."""
    import gzip

    return gzip.compress(_mutate(gzip.decompress(data), ops), mtime=0)


# -- checking ------------------------------------------------------------------------------
def _check(out: dict, target: str, case: bytes | str) -> None:
    if out["kind"] == "other":
        for tgt, typ, where in KNOWN_BUGS:
            if tgt == target.split("-")[0].replace(".gz", "") and out["type"].endswith(typ) and where in out["where"]:
                return
    assert out["kind"] in ("ok", "rigid"), (
        f"{target}: load_sweep raised {out.get('type')} instead of a RigidError: {out.get('message')}\n"
        f"at {out.get('where')}\ninput (first 400 bytes): {case[:400]!r}\n{out.get('traceback', '')}")
    assert not out["runtime_warnings"], f"{target}: RuntimeWarning escaped: {out['runtime_warnings']}"
    assert out["elapsed_s"] < TIME_LIMIT_S / 2, f"{target}: load took {out['elapsed_s']:.1f} s"


def _write_case(d: Path, target: str, data: bytes, sources: dict[str, bytes]) -> Path:
    for old in d.iterdir():
        old.unlink()
    if target == "rig":
        (d / "x.rig.toml").write_bytes(data)
        (d / "x.csv").write_bytes(sources["csv"])
        return d / "x.csv"
    suffix = "mcap" if target.startswith("mcap") else target
    p = d / f"x.{suffix}"
    p.write_bytes(data)
    return p


_FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=bool(os.environ.get("CI")),
                 suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                        HealthCheck.data_too_large], database=None)


@pytest.mark.parametrize("target", _TARGETS)
def test_mutated_bytes_raise_only_rigid_errors(target, sources, worker, tmp_path_factory):
    d = tmp_path_factory.mktemp(f"fuzz_{target.replace('.', '_')}")

    @_FUZZ
    @given(ops=mutations, inner=st.booleans())
    def case(ops, inner):
        if target == "csv.gz" and inner:
            data = _gz_inner_mutation(sources[target], ops)
        else:
            data = _mutate(sources[target], ops)
        _check(worker(str(_write_case(d, target, data, sources))), target, data)

    case()


# header edits at the table level: any text as a column name, any units metadata
_HEADER_WORDS = st.sampled_from(["t", "t [ms]", "t [s]", "t [days]", "z_left", "z_left [mm]", "z_left [bar]",
                                 "z_right [um]", "p_left_a [psi]", "p_left_a [kPa]", "q_left_a [l/min]",
                                 "LVDT_L", "LVDT_L [mm]", "temp [degC]", "", " ", "[mm]", "z_left [",
                                 "z_left ]mm[", "z_left [mm] [mm]", "p_right_b", "force [kN]", "z", "p_a"])
header_text = st.one_of(_HEADER_WORDS, st.text(max_size=12))
header_edits = st.lists(st.tuples(st.integers(0, 20), header_text), min_size=1, max_size=4)
units_meta = st.one_of(st.just("{}"), st.sampled_from(['{"z_left": "mm"}', '{"z_left": 5}', '[1, 2]', '"mm"',
                                                      'null', '{"t": "ns"}', '{"z_left": "bar"}', '{']),
                       st.text(max_size=20))
rig_meta = st.one_of(st.none(), st.just("[rig]\ndof = 2\n"), st.text(max_size=40),
                     st.sampled_from(["[rig]\ndof = 1\n", "[channels]\n\"LVDT_L\" = \"t\"\n", "[rig\n",
                                      "[cylinder]\npiston_area_m2 = -1\n"]))


@pytest.mark.parametrize("fmt", ["csv", "parquet", "mcap"])
def test_header_and_metadata_edits_raise_only_rigid_errors(fmt, worker, tmp_path_factory):
    from rigid.io.rig import rig_to_toml

    d = tmp_path_factory.mktemp(f"fuzz_hdr_{fmt}")
    frame = _frame(np.random.default_rng(7))
    good_rig = rig_to_toml(_rig())

    @_FUZZ
    @given(edits=header_edits, units=units_meta, rig=rig_meta, raw_bytes=st.booleans())
    def case(edits, units, rig, raw_bytes):
        names = list(frame.columns)
        for i, text in edits:
            names[i % len(names)] = text
        for old in d.iterdir():
            old.unlink()
        p = d / f"x.{fmt}"
        if fmt == "csv":
            body = frame.to_csv(index=False, header=False).encode()
            header = ",".join(names).encode("utf-8", "surrogatepass") if not raw_bytes else \
                ",".join(names).encode("utf-8", "replace") + b"\xff"
            p.write_bytes(header + b"\n" + body)
            if rig is not None:
                (d / "x.rig.toml").write_text(rig, encoding="utf-8", errors="surrogatepass")
        elif fmt == "parquet":
            meta = {b"units": units.encode("utf-8", "surrogatepass")}
            if rig is not None:
                meta[b"rig"] = rig.encode("utf-8", "surrogatepass") if not raw_bytes else b"\xa0\xff"
            cols = [pa.array(frame[c].to_numpy()) for c in frame.columns]
            try:
                table = pa.Table.from_arrays(cols, names=names).replace_schema_metadata(meta)
                pq.write_table(table, p)
            except (pa.ArrowException, UnicodeError):
                return  # not writable: not a case
        else:
            fields: dict[str, list] = {}
            for name, c in zip(names, frame.columns):
                fields[name] = frame[c].tolist()
            try:
                _write_mcap(p, fields, units, rig if rig is not None else good_rig, compressed=not raw_bytes)
            except UnicodeError:
                return
        _check(worker(str(p)), fmt, p.read_bytes()[:400])

    case()


# -- the command line on mutated files ---------------------------------------------------
_CLI_CASES = [
    ("csv", [("line", 0, b"z_left [furlong]")]),
    ("csv", [("truncate", 0.3, 0)]),
    ("csv.gz", [("truncate", 0.5, 0)]),
    ("parquet", [("set", 200, 0), ("set", 201, 255), ("delete", 400, 30)]),
    ("mcap", [("truncate", 0.6, 0)]),
    ("rig", [("line", 1, b"dof = 3")]),
]


@pytest.mark.parametrize(("target", "ops"), _CLI_CASES, ids=[f"{t}-{i}" for i, (t, _) in enumerate(_CLI_CASES)])
def test_analyze_on_a_mutated_file_exits_1_with_one_line(target, ops, sources, tmp_path):
    data = _mutate(sources[target], ops)
    p = _write_case(tmp_path, target, data, sources)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "rigid.cli", "analyze", str(p), "--json", str(tmp_path / "r.json")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, (r.returncode, r.stdout[-500:], r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr, r.stderr
    assert str(p.name) in lines[0] or "x." in lines[0], lines[0]  # names the file
    assert not (tmp_path / "r.json").exists()
    assert time.perf_counter() - t0 < 120
