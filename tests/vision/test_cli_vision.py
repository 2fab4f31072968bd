"""`robocon vision` and `robocon calibrate-camera` as a user runs them."""

import json

from robocon.cli import main


def test_vision_writes_the_frame_every_stage_and_the_block_it_found(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["vision", "--pose", "2000,-3000,0", "--block", "3250,-2900", "--out", str(out)]) == 0
    result = json.loads((out / "result.json").read_text())
    # the block 1250 mm ahead and 100 mm to the left of a robot heading +x
    assert result["block"]["found"] and result["block"]["truth_mm"] == [1250.0, 100.0]
    assert result["block"]["error_mm"] < 50.0
    for name in result["files"].values():
        assert (out / name).stat().st_size > 0
    assert {"01_cvResize.png", "04_thresh.png", "10_YLongErode.png", "result.png"} <= set(result["files"].values())
    assert "block at x" in capsys.readouterr().out


def test_vision_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    for argv in (["vision", "--pose", "1,2", "--out", str(tmp_path)],
                 ["vision", "--pose", "1,2,nan", "--out", str(tmp_path)],
                 ["vision", "--pose=-5,0,0", "--out", str(tmp_path)],  # outside the field
                 ["vision", "--pose", "2000,-3000,0", "--block", "x,1", "--out", str(tmp_path)],
                 ["vision", "--pose", "2000,-3000,0", "--out", str(tmp_path)] + ["--block", "3000,-3000"] * 7):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("robocon: ") and err.count("\n") == 1, err


def test_calibrate_camera_check_says_the_package_table_is_current_and_out_writes_elsewhere(tmp_path, capsys):
    assert main(["calibrate-camera", "--check"]) == 0
    assert "up to date" in capsys.readouterr().out
    assert main(["calibrate-camera", "--out", str(tmp_path / "t.json")]) == 0
    data = json.loads((tmp_path / "t.json").read_text())
    assert data["format"] == "robocon-vision-reference" and len(data["floor"]) >= 60
