"""The CSV parse in blocks (pyarrow's reader fed by rigid.io._csv._Reader): files cut into many
small blocks must read to exactly the values written (bit for bit), name a bad cell's row wherever
its block is, take quoted cells with line breaks and CRLF line ends cut anywhere, and hash exactly
the file's bytes.  The blocks are made small by patching ``BLOCK_SIZE`` (the parse is the same
code at any block size)."""

from __future__ import annotations

import gzip
import hashlib

import numpy as np
import pyarrow as pa
import pytest

import rigid.io._csv as C
from rigid.exceptions import SweepFormatError
from rigid.io import load_sweep, save_sweep
from tests.io.conftest import synthetic_frame, synthetic_rig


@pytest.fixture
def blocks(monkeypatch):
    """Small blocks (4096 bytes unless a test sets ``C.BLOCK_SIZE`` itself), and the sizes of
    the reads pyarrow made, once each; the tolerant whole-file reader is forbidden (the fast path
    must do the file on its own)."""
    seen: list[int] = []
    real = C._Reader.read

    def spy(self, n=-1):
        got = real(self, n)
        if got:
            seen.append(len(got))
        return got

    def no_fallback(*a, **k):
        raise AssertionError("the tolerant reader was used")

    monkeypatch.setattr(C, "BLOCK_SIZE", 4096)
    monkeypatch.setattr(C._Reader, "read", spy)
    monkeypatch.setattr(C, "_read_pandas", no_fallback)
    return seen


def _sha(p) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _values(rng, n: int, cols: int = 4) -> np.ndarray:
    """Awkward floats: all magnitudes, subnormal-free, negative, with 17 significant digits."""
    x = rng.standard_normal((n, cols)) * 10.0 ** rng.integers(-12, 12, (n, cols))
    x[::7, 1] = 0.0
    x[::11, -1] = -x[::11, -1]
    return x


def _write(p, x: np.ndarray, *, header="t,a,b,c", newline="\n", head="", fmt=repr, delim=",") -> None:
    lines = [head + header] + [delim.join(fmt(float(v)) for v in row) for row in x]
    p.write_bytes((newline.join(lines) + newline).encode())


def test_many_blocks_are_bit_identical_to_the_values_written(tmp_path, rng, blocks, monkeypatch):
    """Many blocks of 1000 bytes, each a chunk of pyarrow's columns (concatenated once)."""
    monkeypatch.setattr(C, "BLOCK_SIZE", 1000)
    x = _values(rng, 3000)
    x[:, 0] = np.arange(3000) / 1000.0
    p = tmp_path / "a.csv"
    _write(p, x)
    sha = hashlib.sha256()
    raw = C.read_csv(str(p), sha256=sha)
    assert len(blocks) > 20 and max(blocks) <= 1000  # pyarrow read the text a block at a time
    for j, name in enumerate(["t", "a", "b", "c"]):
        assert raw.columns[name].dtype == np.float64 and raw.columns[name].shape == (3000,)
        np.testing.assert_array_equal(raw.columns[name], x[:, j], strict=True)  # bit for bit (no NaN)
    assert sha.hexdigest() == _sha(p)


def test_a_saved_log_loads_the_same_in_blocks_as_in_one(tmp_path, rng, monkeypatch):
    from rigid.io import check_sweep

    log = check_sweep(synthetic_frame(rng, n=4000), rig=synthetic_rig())
    p = tmp_path / "s.csv"
    save_sweep(log, p, units={"z_left": "mm", "p_left_a": "bar"})
    one = load_sweep(p)
    monkeypatch.setattr(C, "BLOCK_SIZE", 3000)
    many = load_sweep(p, channels=["z_left", "p_left_a"])
    for c in ("t", "z_left", "p_left_a"):
        np.testing.assert_array_equal(many.channel(c), one.channel(c))
    assert set(many.channels) == {"t", "z_left", "p_left_a"}
    assert many.source.sha256 == one.source.sha256 == _sha(p)


def test_a_bad_cell_in_a_later_block_names_its_row(tmp_path, rng, monkeypatch):
    """The message's row is the data row of the whole file (preamble, header and units row not
    counted), though the cell sits in the 5th block or later; the hash still covers the whole
    file (the blocks after the bad one too, read after pyarrow stopped)."""
    monkeypatch.setattr(C, "BLOCK_SIZE", 4096)
    x = _values(rng, 4000, cols=2)
    x[:, 0] = np.arange(4000) / 1000.0
    p = tmp_path / "bad.csv"
    lines = ["# exported by logger", "# note", "t,z [mm]", "s,mm"] + [f"{a!r},{b!r}" for a, b in x.tolist()]
    lines[4 + 1499] = f"{float(x[1499, 0])!r},12.5x"
    p.write_text("\n".join(lines) + "\n")
    at = p.read_bytes().index(b"12.5x")
    assert 4 * 4096 < at < len(p.read_bytes()) - 4 * 4096
    with pytest.raises(SweepFormatError, match=r"channel z, row 1500: non-numeric value '12.5x'"):
        load_sweep(p, rig=synthetic_rig(dof=1), channels=["z"])
    sha = hashlib.sha256()
    raw = C.read_csv(str(p), sha256=sha)  # the tolerant reader: the text cell kept for validation
    assert raw.columns["z"][1499] == "12.5x" and sha.hexdigest() == _sha(p)


def _quoted(p, x) -> None:
    _write(p, x, header='"t";"a [mm]";"b"\r\n"s";"mm";"bar"', newline="\r\n", head='# a 5" stroke\r\n',
           fmt=lambda v: '"' + repr(v).replace(".", ",") + '"', delim=";")


@pytest.mark.parametrize("size", [97, 128, 211, 4096])
def test_crlf_quoted_cells_and_an_odd_quote_in_the_preamble(tmp_path, rng, blocks, monkeypatch, size):
    """CRLF line ends (a block may end between CR and LF), every cell quoted with a decimal
    comma, a preamble comment with one double quote; blocks of little more than a line too."""
    monkeypatch.setattr(C, "BLOCK_SIZE", size)
    x = _values(rng, 400, cols=3)
    x[:, 0] = np.arange(400) / 1000.0
    p = tmp_path / "q.csv"
    _quoted(p, x)
    sha = hashlib.sha256()
    raw = C.read_csv(str(p), sha256=sha)
    assert len(blocks) >= len(p.read_bytes()) // size  # the quotes did not stop the cuts
    assert raw.units == {"t": "s", "a": "mm", "b": "bar"}
    for j, name in enumerate(["t", "a", "b"]):
        np.testing.assert_array_equal(raw.columns[name], x[:, j], strict=True)
    assert sha.hexdigest() == _sha(p)


@pytest.mark.parametrize("size", [61, 64])
def test_blocks_smaller_than_a_line(tmp_path, rng, monkeypatch, size):
    """Blocks shorter than a line (73 bytes): pyarrow refuses them, and the tolerant reader reads
    the same values; the hash is still the file's."""
    monkeypatch.setattr(C, "BLOCK_SIZE", size)
    x = _values(rng, 400, cols=3)
    x[:, 0] = np.arange(400) / 1000.0
    p = tmp_path / "q.csv"
    _quoted(p, x)
    sha = hashlib.sha256()
    raw = C.read_csv(str(p), sha256=sha)
    assert raw.units == {"t": "s", "a": "mm", "b": "bar"}
    for j, name in enumerate(["t", "a", "b"]):
        np.testing.assert_array_equal(raw.columns[name].astype(np.float64), x[:, j], strict=True)
    assert sha.hexdigest() == _sha(p)


def test_a_quoted_newline_is_never_a_block_end(tmp_path, blocks):
    """A text column (not read) whose quoted cells hold line breaks and ``""``: the blocks are
    cut only between rows, so the numbers read are exactly the ones written."""
    n = 600
    rows = [f'{i / 1000!r},"line one\nline ""two"",\n{i}",{i * 0.5!r}' for i in range(n)]
    p = tmp_path / "notes.csv"
    p.write_text("t,note,z\n" + "\n".join(rows) + "\n")
    raw = C.read_csv(str(p), select=lambda name: name != "note")
    assert len(blocks) > 5
    np.testing.assert_array_equal(raw.columns["t"], np.arange(n) / 1000)
    np.testing.assert_array_equal(raw.columns["z"], np.arange(n) * 0.5)


@pytest.mark.parametrize("long_first", [True, False])
def test_rows_of_changing_length_and_empty_cells(tmp_path, blocks, long_first):
    """Long first rows then short ones (and the other way round): every row in its place, the
    columns exactly as long as the file; empty cells anywhere are NaN at their own rows."""
    n, k = 5000, 300
    z = np.array([np.pi * 10.0 ** (i % 9 - 4) for i in range(n)])
    z[:k] = z[:k] if long_first else 0.0
    z[k:] = z[k:] if not long_first else np.arange(k, n) % 7
    lines = [f"{i},{v!r}" for i, v in enumerate(z.tolist())]
    lines[4300] = "4300,"
    p = tmp_path / "g.csv"
    p.write_text("t,z\n" + "\n".join(lines) + "\n")
    raw = C.read_csv(str(p))
    got = raw.columns["z"]
    assert got.shape == (n,) and len(blocks) > 5
    np.testing.assert_array_equal(raw.columns["t"], np.arange(n, dtype=float))
    assert np.isnan(got[4300]) and np.count_nonzero(np.isnan(got)) == 1
    z[4300] = np.nan
    np.testing.assert_array_equal(got, z)


def test_gzip_in_blocks_equals_plain(tmp_path, rng, blocks):
    x = _values(rng, 2000, cols=3)
    x[:, 0] = np.arange(2000) / 1000.0
    p = tmp_path / "a.csv"
    _write(p, x, header="t,a,b")
    gz = tmp_path / "a.csv.gz"
    gz.write_bytes(gzip.compress(p.read_bytes()))
    raw = C.read_csv(str(gz))
    assert len(blocks) > 20
    for j, name in enumerate(["t", "a", "b"]):
        np.testing.assert_array_equal(raw.columns[name], x[:, j], strict=True)
    with pytest.raises(ValueError, match="plain CSV"):
        C.read_csv(str(gz), sha256=hashlib.sha256())


def test_hash_of_every_path(tmp_path, rng, monkeypatch):
    """Source.sha256 is the file's SHA-256 on every CSV path: blocks (from the file or from a
    buffer of its bytes; many of them), a date-time time column (its type inferred), no column
    selected."""
    monkeypatch.setattr(C, "BLOCK_SIZE", 2048)
    x = _values(rng, 500, cols=2)
    x[:, 0] = np.arange(500) / 1000.0
    p = tmp_path / "a.csv"
    _write(p, x, header="t,z")
    for kw in ({}, {"select": lambda name: False}, {"source": pa.py_buffer(p.read_bytes())}):
        sha = hashlib.sha256()
        raw = C.read_csv(str(p), sha256=sha, **kw)
        assert sha.hexdigest() == _sha(p)
        if "select" not in kw:
            np.testing.assert_array_equal(raw.columns["z"], x[:, 1])
    d = tmp_path / "d.csv"
    d.write_text("Time,z\n" + "".join(f"2024-03-01 12:00:{i // 1000:02d}.{i % 1000:03d},{i}\n" for i in range(500)))
    sha = hashlib.sha256()
    raw = C.read_csv(str(d), sha256=sha)
    assert raw.columns["t"].dtype == np.dtype("datetime64[ns]") and sha.hexdigest() == _sha(d)
