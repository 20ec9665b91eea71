"""`rigid export MODEL.toml --format {statespace-npz,mat,csv}` (docs/cli.md)."""

import numpy as np
import pytest
import scipy.io

from rigid.cli import main
from rigid.model import get_preset
from rigid.model.linear import linear_model, read_linear_model
from rigid.model.paramfile import write_params


@pytest.fixture
def model_toml(tmp_path):
    path = tmp_path / "model.toml"
    write_params(get_preset("plant"), path)
    return path


def test_the_parser_offers_the_writer_formats():
    from rigid import _export_cli
    from rigid.model import linear

    assert _export_cli.EXPORT_FORMATS == linear.EXPORT_FORMATS


def test_export_npz_beside_the_model(model_toml, capsys):
    assert main(["export", str(model_toml), "--format", "statespace-npz"]) == 0
    out = capsys.readouterr().out
    path = model_toml.with_name("model.statespace.npz")
    assert f"wrote {path}" in out and "q_left_a" in out and "44.89" in out
    back = read_linear_model(path)
    np.testing.assert_array_equal(back.A, linear_model(get_preset("plant")).A)


def test_export_mat_and_mechanical(model_toml, tmp_path, capsys):
    out = tmp_path / "mech.mat"
    assert main(["export", str(model_toml), "--format", "mat", "--kind", "mechanical", "-o", str(out)]) == 0
    m = scipy.io.loadmat(out)
    np.testing.assert_array_equal(m["A"], linear_model(get_preset("plant"), kind="mechanical").A)
    assert [str(s[0]) for s in m["inputs"].ravel()] == ["force_left", "force_right"]


def test_export_csv_folder(model_toml, capsys):
    assert main(["export", str(model_toml), "--format", "csv"]) == 0
    folder = model_toml.with_name("model.statespace")
    assert sorted(p.name for p in folder.iterdir()) == ["A.csv", "B.csv", "C.csv", "D.csv", "operating_point.csv"]
    # a second export replaces the files (atomically), as every rigid output does
    assert main(["export", str(model_toml), "--format", "csv"]) == 0


@pytest.mark.parametrize(("argv", "status", "needle"), [
    (["export", "{d}/missing.toml", "--format", "mat"], 1, "missing.toml: cannot read"),
    (["export", "{m}", "--format", "npz"], 2, "invalid choice: 'npz'"),
    (["export", "{m}"], 2, "--format"),
    (["export", "{m}", "--format", "mat", "-o", "{m}"], 2, "is the parameter file; choose another output file"),
    (["export", "{m}", "--format", "mat", "-o", "-"], 2, "-o -"),
    (["export", "{m}", "--format", "mat", "-o", "{d}/no/such/x.mat"], 2, "does not exist"),
    (["export", "{m}", "--format", "csv", "-o", "{m}"], 2, "is a file; csv writes a folder"),
    (["export", "{d}/ss/A.csv", "--format", "csv", "-o", "{d}/ss"], 2, "A.csv is the parameter file"),
    (["export", "{d}/bad.toml", "--format", "mat"], 1, "bad.toml: bad TOML"),
])
def test_bad_input_is_one_line_and_an_exit_status(argv, status, needle, model_toml, tmp_path, capsys):
    (tmp_path / "bad.toml").write_text("not = [toml", encoding="utf-8")
    (tmp_path / "ss").mkdir()
    write_params(get_preset("plant"), tmp_path / "ss" / "A.csv")
    before = model_toml.read_bytes()
    argv = [a.format(d=tmp_path, m=model_toml) for a in argv]
    assert main(argv) == status
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err
    assert model_toml.read_bytes() == before
