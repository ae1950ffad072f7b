"""Progress: a bar on a terminal for runs longer than ~2 s; in a pipe or log one plain line
per 5 % of the run (no carriage returns); nothing with --quiet."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import subprocess
import sys
import termios
from pathlib import Path

TETHERDYN = str(Path(sys.executable).with_name("tetherdyn"))
# about 3-4 s of wall time: long enough for the bar's 2-s delay
LONG_RUN = ["run", "deploy", "--set", "run.duration=12h"]


def _run_on_terminal(args, tmp_path):
    """Run with stderr on a pseudo-terminal (120 columns); return what the terminal saw."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = subprocess.Popen(
        [TETHERDYN, *args, "--out", str(tmp_path / "r.nc")],
        stdout=subprocess.DEVNULL,
        stderr=slave,
    )
    os.close(slave)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    proc.wait(timeout=120)
    os.close(master)
    assert proc.returncode == 0
    return seen.decode(errors="replace")


def test_progress_bar_on_a_terminal(tmp_path):
    seen = _run_on_terminal(LONG_RUN, tmp_path)
    assert "simulated" in seen and "real time" in seen and " h |" in seen


def test_no_progress_bar_with_quiet_on_a_terminal(tmp_path):
    seen = _run_on_terminal([*LONG_RUN, "--quiet"], tmp_path)
    assert "real time" not in seen and "simulated" not in seen


def test_progress_lines_in_a_pipe(tmp_path):
    proc = subprocess.run(
        [TETHERDYN, *LONG_RUN, "--out", str(tmp_path / "r.nc")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "\r" not in proc.stderr  # no bar redrawing in a log
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("simulated ")]
    percents = [int(ln.split("(")[1].split(" %")[0]) for ln in lines]
    # one line per 5 % of the 12-h run, in order, ending at 100 %
    assert percents == list(range(5, 101, 5)), percents
    assert all("real time" in ln and "left" in ln for ln in lines)


def test_no_progress_lines_with_quiet_in_a_pipe(tmp_path):
    proc = subprocess.run(
        [TETHERDYN, *LONG_RUN, "--out", str(tmp_path / "r.nc"), "--quiet"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "simulated" not in proc.stderr and "real time" not in proc.stderr


def test_progress_line_at_the_end_never_says_minus_zero_seconds_left(capsys):
    """The last line (t a hair past the total by round-off) reports 0 s left, not -0 s."""
    from tetherdyn import cli

    lines = cli._Lines(total=7200.0)
    clock = iter([5.0])
    lines._time = lambda: next(clock)
    lines.t0 = 0.0
    lines.update(7200.0 * (1.0 + 1e-15), 7200.0)
    err = capsys.readouterr().err
    assert "about 0 s left" in err and "-0" not in err
