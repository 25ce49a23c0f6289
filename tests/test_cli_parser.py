"""The argument parser's own errors are one line like every other bad input: the
subcommand named, a "did you mean" where a command, an option or a choice is close, status 2."""

import pytest

from drake_clamp.cli import main


@pytest.mark.parametrize("argv, line", [
    (["lern"], "drake-clamp: argument command: invalid choice: 'lern'"),
    (["learn", "--ot", "x"], "drake-clamp learn: the following arguments are required: --out "
                             "(unknown option --ot; did you mean --out?)"),
    (["learn", "--out", "x", "--algoritm", "stiffness"],
     "drake-clamp learn: unrecognized arguments: --algoritm stiffness (unknown option "
     "--algoritm; did you mean --algorithm?)"),
    (["learn", "--out", "x", "--algorithm", "stifness"],
     "drake-clamp learn: argument --algorithm: invalid choice: 'stifness'"),
    (["fit"], "drake-clamp fit: the following arguments are required: --log, --out"),
])
def test_a_parser_error_is_one_line_naming_the_subcommand(argv, line, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith(line)


def test_a_misspelt_command_or_choice_gets_the_close_one(capsys):
    for argv, meant in ((["lern"], "learn"), (["learn", "--out", "x", "--algorithm", "stifness"],
                                              "stiffness")):
        with pytest.raises(SystemExit):
            main(argv)
        assert f"did you mean {meant}?" in capsys.readouterr().err


def test_a_word_far_from_every_choice_gets_no_guess(capsys):
    with pytest.raises(SystemExit):
        main(["zzzzzz"])
    assert "did you mean" not in capsys.readouterr().err


@pytest.mark.parametrize("command", [["pose-map"], ["compare-stiffness"], ["fidelity"],
                                     ["compare-control"]])
def test_a_command_refuses_a_station_kind_it_does_not_run_on_before_anything_starts(
        command, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([*command, "--set", "station.kind=spatial"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"drake-clamp: scenario field 'station.kind': drake-clamp {command[0]} runs "
                   f"on the planar station, not 'spatial'"]
    assert list(tmp_path.iterdir()) == []  # nothing made


def test_the_commands_of_both_stations_accept_the_spatial_one():
    from drake_clamp.commands import module
    for name in ("calibrate", "push", "bench", "drill", "learn"):
        assert module(name).STATION_KINDS == ("planar", "spatial")


def test_panel_map_runs_on_the_spatial_station_only(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["panel-map", "--out", "x"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "drake-clamp: scenario field 'station.kind': drake-clamp panel-map runs on the spatial "
        "station, not 'planar'"]
    assert list(tmp_path.iterdir()) == []
