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
    out = capsys.readouterr().out
    assert "block at x" in out and "packet: ff 01" in out
    # the RESULT packet (3.6.3) the laptop would send, read back by the main board's parser
    decoded = result["packet"]["decoded"]
    assert decoded["type"] == "RESULT" and decoded["lines"] == result["lines"]
    assert decoded["block"] == [round(result["block"]["x_mm"]), round(result["block"]["y_mm"])]
    assert decoded["obstacles"] == [[round(o["x_mm"]), round(o["y_mm"])] for o in result["obstacles"]]
    assert result["packet"]["bytes"].startswith("ff 01 ")


def test_vision_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    for argv in (["vision", "--pose", "1,2", "--out", str(tmp_path)],
                 ["vision", "--pose", "1,2,nan", "--out", str(tmp_path)],
                 ["vision", "--pose=-5,0,0", "--out", str(tmp_path)],  # outside the field
                 ["vision", "--pose", "2000,-3000,0", "--block", "x,1", "--out", str(tmp_path)],
                 ["vision", "--pose", "2000,-3000,0", "--out", str(tmp_path)] + ["--block", "3000,-3000"] * 7,
                 ["vision", "--pose", "2000,-3000,0", "--block", "1e12,5", "--out", str(tmp_path)],
                 ["vision", "--pose", "2000,-3000,0", "--time-s", "1e300", "--out", str(tmp_path)],
                 ["vision", "--pose", "2000,-3000,0", "--seed", "-1", "--out", str(tmp_path)]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("robocon: ") and err.count("\n") == 1, err


def test_calibrate_camera_builds_the_packaged_table_and_check_tells_stale_from_current(tmp_path, capsys, monkeypatch):
    """--out writes what the package holds (so the packaged table is what the command builds
    today: a change to the camera model that forgets `robocon calibrate-camera` fails here);
    --check compares without writing."""
    from robocon.sim import camera_calibration as cc

    assert main(["calibrate-camera", "--out", str(tmp_path / "t.json")]) == 0
    built = json.loads((tmp_path / "t.json").read_text())
    assert built == json.loads(cc.table_path().read_text())
    assert built["format"] == "robocon-vision-reference" and len(built["floor"]) >= 400
    capsys.readouterr()
    monkeypatch.setattr(cc, "build", lambda: built)
    assert main(["calibrate-camera", "--check"]) == 0 and "up to date" in capsys.readouterr().out
    monkeypatch.setattr(cc, "build", lambda: {**built, "min_px": built["min_px"] + 1})
    assert main(["calibrate-camera", "--check"]) == 1 and "stale" in capsys.readouterr().err
    assert json.loads(cc.table_path().read_text()) == built  # --check wrote nothing
    assert main(["calibrate-camera", "--check", "--out", str(tmp_path / "x.json")]) == 2
