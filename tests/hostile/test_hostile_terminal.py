"""Control characters (terminal escape sequences) in file and channel names are shown escaped in
everything the command line prints: errors, warnings and the summary."""

from __future__ import annotations

import shutil

from rigid.cli import main

ESC_NAME = "evil\x1b[2J\x1b]0;owned\x07\r"  # a file name
ESC_CHANNEL = "evil\x1b[2J\x1b]0;owned\x07"  # a column name (CSV keeps no bare \r in a header)


def test_escape_controls_keeps_text_and_newlines():
    from rigid._terminal import escape_controls

    assert escape_controls("a\x1b[31mb\n\tc\x9b\u202e") == "a\\x1b[31mb\n\tc\\x9b\\u202e"
    assert escape_controls("z_left [mm] µm ü") == "z_left [mm] µm ü"


def test_escape_sequences_in_an_error_are_escaped(tmp_path, capsys):
    log = tmp_path / f"{ESC_NAME}.csv"
    log.write_text(f"t,{ESC_CHANNEL} [mm]\n" + "".join(f"{i / 1000},{i}\n" for i in range(200)))
    assert main(["analyze", str(log), "--json", str(tmp_path / "r.json")]) == 1
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\x07" not in err and "\r" not in err
    assert err.count("\\x1b[2J") == 2  # the file name and the channel name, both visible
    assert err.count("\n") == 1


def test_escape_sequences_in_warnings_and_the_summary_are_escaped(plant_log, tmp_path, capsys):
    log = tmp_path / f"{ESC_NAME}.csv"
    shutil.copy2(plant_log, log)
    shutil.copy2(plant_log.with_name("sweep.rig.toml"), tmp_path / f"{ESC_NAME}.rig.toml")
    text = log.read_text()
    header, rest = text.split("\n", 1)
    # an extra, constant channel whose name carries escapes: a warning names it
    log.write_text(header + f',"{ESC_CHANNEL}"\n' + "".join(ln + ",1.0\n" for ln in rest.splitlines()))
    assert main(["analyze", str(log), "--json", str(tmp_path / "r.json")]) == 0
    cap = capsys.readouterr()
    for stream in (cap.out, cap.err):
        assert "\x1b" not in stream and "\x07" not in stream and "\r" not in stream
    assert "evil\\x1b[2J" in cap.out  # the summary names the log
