"""A folder inside --out where a match would write one of its files stops the match before it runs."""

import pytest

from robocon.cli import main as cli_main


def _tree(folder):
    return sorted((p.relative_to(folder).as_posix(), p.is_dir()) for p in folder.rglob("*"))


@pytest.mark.parametrize("name, video", [("trajectory.png", False), ("capture.rbcap", False),
                                         ("summary.json", False), ("fault.log", False), ("match.mp4", True)])
def test_a_folder_in_the_way_of_an_output_is_one_line_exit_2_and_nothing_changes(tmp_path, capsys, name, video):
    out = tmp_path / "out"
    out.mkdir()
    (out / name).mkdir()
    (out / "world.jsonl").write_text("from the previous run\n")  # not removed either: the run never starts
    before = _tree(out)
    argv = ["match", "--duration", "0.1", "--mode", "inprocess", "--no-progress", "--out", str(out)]
    assert cli_main(argv + (["--video"] if video else [])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(out / name) in err[0] and "--out" in err[0], err
    assert _tree(out) == before


def test_a_folder_named_like_a_file_the_match_does_not_write_is_not_in_the_way(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "match.mp4").mkdir()  # no --video
    (out / "bus.vcd").mkdir()  # the export's file, not the match's
    assert cli_main(["match", "--duration", "0.05", "--mode", "inprocess", "--no-progress", "--out", str(out)]) == 0
    assert (out / "match.mp4").is_dir() and (out / "bus.vcd").is_dir() and (out / "trajectory.png").is_file()


@pytest.mark.parametrize("command", [["match", "--duration", "0.05", "--mode", "inprocess", "--no-progress"],
                                     ["vision", "--pose", "1000,-4000,90"]])
@pytest.mark.parametrize("under", [False, True])
def test_an_out_folder_that_is_a_file_says_so_in_one_line(tmp_path, capsys, command, under):
    # a new user's run met "cannot write X: File exists" for an --out that is a file, or sits in one
    a_file = tmp_path / "notes.txt"
    a_file.write_text("mine\n")
    out = a_file / "sub" if under else a_file
    assert cli_main(command + ["--out", str(out)]) == 2
    assert capsys.readouterr().err == f"robocon: --out: {a_file} is a file, not a folder\n"
    assert a_file.read_text() == "mine\n"


def test_an_out_folder_that_is_a_broken_link_says_so(tmp_path, capsys):
    link = tmp_path / "gone"
    link.symlink_to(tmp_path / "nowhere")
    argv = ["match", "--duration", "0.05", "--mode", "inprocess", "--no-progress", "--out", str(link / "sub")]
    assert cli_main(argv) == 2
    assert capsys.readouterr().err == f"robocon: --out: {link} is a broken link, not a folder\n"
