"""The bounded YAML loader reads numbers as YAML 1.2 does (1e-5 is a float) and keeps its refusals."""

import os
import threading

import pytest
from segame_common.bounded_load import LoadError, load_yaml, read_bounded


@pytest.mark.parametrize(("text", "value"), [("1e-5", 1e-5), ("-2E+3", -2000.0), ("1.5e3", 1500.0), ("+3e0", 3.0),
                                             ("1.0e-4", 1e-4), ("0.5", 0.5), ("7", 7)])
def test_numbers_with_an_exponent_are_floats(text, value):
    loaded = load_yaml(f"x: {text}", "input", 1024)["x"]
    assert loaded == value and type(loaded) is type(value)


@pytest.mark.parametrize("text", ["1e", "e5", "1e-", "1e5x", "'1e-5'", "1.2.3e4"])
def test_what_is_not_a_number_stays_text(text):
    assert isinstance(load_yaml(f"x: {text}", "input", 1024)["x"], str)


def test_a_repeated_key_is_still_refused():
    with pytest.raises(LoadError, match="given twice"):
        load_yaml("x: 1e-5\nx: 2e-5", "input", 1024)


def test_a_fifo_or_a_device_is_refused_without_blocking(tmp_path):
    """Opening a FIFO for reading blocks until a writer comes; /dev/zero never ends: both are one error."""
    fifo = tmp_path / "creds.yaml"
    os.mkfifo(fifo)
    result = {}

    def read(path):
        try:
            read_bounded(path, "credentials_file", 4096)
        except LoadError as exc:
            result[str(path)] = str(exc)

    for path in (fifo, "/dev/zero", tmp_path):
        reader = threading.Thread(target=read, args=(path,), daemon=True)
        reader.start()
        reader.join(5.0)
        assert not reader.is_alive(), f"read_bounded blocked on {path}"
        assert "credentials_file" in result[str(path)] and "not a regular file" in result[str(path)]
