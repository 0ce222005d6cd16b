"""boom-params from the command line: its exit statuses for bad input, a closed output pipe."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from boom_bringup.param_tables import main


@pytest.mark.parametrize(("make", "words"), [
    (lambda p: p.mkdir(), "is not a file"),
    (lambda p: p.write_bytes(b"\x90\xff not text\n"), "not UTF-8 text"),
    (lambda p: None, "no such file"),
])
def test_update_of_a_bad_file_exits_2_with_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], make: Callable[[Path], object],
        words: str) -> None:
    target = tmp_path / "PARAMETERS.md"
    make(target)
    assert main(["update", str(target)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line == f"boom-params: error: {target}: {words}"


def test_help_states_the_exit_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "exit status:" in text and "  2    bad input" in text


def test_a_closed_output_pipe_ends_quietly() -> None:
    """boom-params table controller | head -1: no traceback, the status of SIGPIPE."""
    read, write = os.pipe()
    os.close(read)
    try:
        proc = subprocess.run([sys.executable, "-m", "boom_bringup.param_tables", "table",
                               "controller"], stdout=write, stderr=subprocess.PIPE, text=True,
                              timeout=120, check=False)
    finally:
        os.close(write)
    assert (proc.returncode, proc.stderr) == (141, "")
