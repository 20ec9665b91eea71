"""Outputs never destroy anything: an output that is an input (or the other output) is refused
before the analysis with exit status 2; special files are written in place; a failed write leaves
no temporary file; a JSON/HTML pair is written under one lock."""

from __future__ import annotations

import hashlib
import os
import stat
import threading
from pathlib import Path

import pytest

from rigid.cli import main


def _digest(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def _refused(argv: list[str], protected: Path, capsys) -> str:
    before = _digest(protected)
    rc = main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert _digest(protected) == before
    assert err.count("\n") == 1 and "choose" in err
    return err


def test_html_onto_the_rig_file_is_refused(plant_log, capsys):
    rig = plant_log.with_name("sweep.rig.toml")
    err = _refused(["analyze", str(plant_log), "--rig", str(rig), "--html", str(rig)], rig, capsys)
    assert "rig file" in err


def test_html_onto_the_sidecar_rig_file_is_refused(plant_log, capsys):
    rig = plant_log.with_name("sweep.rig.toml")
    _refused(["analyze", str(plant_log), "--html", str(rig)], rig, capsys)


def test_json_onto_the_baseline_is_refused(plant_log, plant_baseline, capsys):
    base = plant_baseline
    err = _refused(["analyze", str(plant_log), "--baseline", str(base), "--json", str(base)], base, capsys)
    assert "baseline" in err


def test_json_onto_a_hard_link_of_the_log_is_refused(plant_log, capsys):
    link = plant_log.with_name("alias.json")
    os.link(plant_log, link)
    _refused(["analyze", str(plant_log), "--json", str(link)], plant_log, capsys)


def test_html_onto_a_symlink_to_the_baseline_is_refused(plant_log, plant_baseline, capsys):
    base = plant_baseline
    link = plant_log.with_name("new.html")
    link.symlink_to(base)
    _refused(["analyze", str(plant_log), "--baseline", str(base), "--html", str(link)], base, capsys)


def test_json_and_html_onto_the_same_file_are_refused(plant_log, capsys):
    out = plant_log.with_name("r.json")
    assert main(["analyze", str(plant_log), "--json", str(out), "--html", str(out)]) == 2
    assert "same file" in capsys.readouterr().err
    assert not out.exists()


def test_calibrate_onto_the_rig_file_is_refused(plant_log, capsys):
    rig = plant_log.with_name("sweep.rig.toml")
    _refused(["calibrate", str(plant_log), "-o", str(rig)], rig, capsys)


def test_simulate_truth_file_onto_its_own_params_is_refused(plant_log, capsys):
    truth = plant_log.with_name("sweep.truth.toml")  # sweep.csv's truth: -o sweep.csv would rewrite it
    _refused(["simulate", "--params", str(truth), "--duration", "2", "-o", str(plant_log)], truth, capsys)


def test_whatif_html_onto_the_model_is_refused(plant_log, capsys):
    truth = plant_log.with_name("sweep.truth.toml")
    _refused(["whatif", str(truth), "--html", str(truth)], truth, capsys)


def test_demo_into_a_file_is_refused(tmp_path, capsys):
    f = tmp_path / "notadir"
    f.write_text("keep me")
    assert main(["demo", "-o", str(f)]) == 2
    assert f.read_text() == "keep me"


def test_output_into_a_directory_is_refused(plant_log, capsys):
    d = plant_log.with_name("adir")
    d.mkdir()
    assert main(["analyze", str(plant_log), "--json", str(d)]) == 2
    assert "directory" in capsys.readouterr().err
    assert d.is_dir()


def test_json_onto_dev_null_and_html_onto_a_fifo_are_written_in_place(plant_log, capsys):
    fifo = plant_log.with_name("pipe.html")
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()), daemon=True)
    reader.start()
    rc = main(["analyze", str(plant_log), "--json", os.devnull, "--html", str(fifo)])
    reader.join(timeout=60)
    assert rc == 0, capsys.readouterr().err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)  # still a FIFO, not replaced by a regular file
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
    assert got and got[0].startswith(b"<!DOCTYPE html>") and b"</html>" in got[0]
    assert not [p for p in plant_log.parent.iterdir() if p.name.startswith(".tmp-")]


def test_a_failed_write_leaves_the_old_file_and_no_temporary_file(tmp_path):
    from rigid._atomic import write_atomic

    target = tmp_path / "r.json"
    target.write_text("old")

    def writer(p: Path) -> None:
        p.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_atomic(target, writer)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]


def test_a_symlinked_output_keeps_the_link(tmp_path):
    from rigid._atomic import write_text_atomic

    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    write_text_atomic(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
