"""ptz_calibrate refuses a number it cannot measure with, by its flag, before it touches a camera."""

import pytest
from segame_ptz.calibration_cli import main


@pytest.mark.parametrize(("flag", "value"), [("--up-to-speed", "-5"), ("--up-to-speed", "nan"),
                                             ("--up-to-speed", "1e9"), ("--run-seconds", "inf"),
                                             ("--run-seconds", "0"), ("--run-seconds", "ten")])
def test_a_bad_number_is_refused_by_its_flag(flag, value, capsys, tmp_path):
    argv = ["--camera-id", "x", flag, value, "--address", "http://127.0.0.1:9",
            "--credentials-file", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "cal.json")]
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and f"argument {flag}" in err and "Traceback" not in err, err
