"""`arena plot-training` on logs it cannot draw as they are (docs/rules.md sections 8 and 9): a
FIFO or a device, a file over the size limit, steps that are no step count, values that
overflow an axis. Each gives one line, never a traceback or a hang."""

from __future__ import annotations

import contextlib
import os
import threading
import time

import pytest
from typer.testing import CliRunner

from arena_cli.cli.app import app
from tests.helpers import invoke, one_error_line

runner = CliRunner()
HEADER = "steps,mean_episode_reward,mean_loss,mean_td_error,eval_2v1_rate\n"


def plot(tmp_path, *logs):
    out = tmp_path / "c.png"
    result = runner.invoke(app, ["plot-training", *map(str, logs), "--out", str(out)])
    assert "Traceback" not in result.output, result.output
    return result, out


def lines_starting(result, word: str) -> list[str]:
    return [x for x in result.output.splitlines() if x.startswith(word)]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs are POSIX")
def test_a_fifo_is_refused_without_waiting_for_a_writer(tmp_path):
    fifo = tmp_path / "log.csv"
    os.mkfifo(fifo)
    done = threading.Event()

    def unblock() -> None:  # if the command waits on the FIFO, end its wait, so the test fails
        while not done.wait(3):
            with contextlib.suppress(OSError):  # no reader is waiting
                os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))

    threading.Thread(target=unblock, daemon=True).start()
    start = time.monotonic()
    try:
        result, out = plot(tmp_path, fifo)
    finally:
        done.set()
    assert time.monotonic() - start < 2.5
    assert result.exit_code == 2 and not out.exists()
    (line,) = lines_starting(result, "error")
    assert "not a regular file" in line and str(fifo) in line, line


@pytest.mark.parametrize("where", ["/dev/zero", "folder"])
def test_a_device_or_a_folder_is_refused_unread(tmp_path, where):
    path = tmp_path if where == "folder" else where
    if where != "folder" and not os.path.exists(where):
        pytest.skip("no /dev/zero here")
    result, out = plot(tmp_path, path)
    assert result.exit_code == 2 and not out.exists()
    (line,) = lines_starting(result, "error")
    assert "not a regular file" in line, line


def test_a_log_over_the_size_limit_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr("arena_cli.base.limits.MAX_LOG_BYTES", 1000)
    log = tmp_path / "big.csv"
    log.write_text(HEADER + "100,1,1,1,0.5\n" * 100)
    result, out = plot(tmp_path, log)
    assert result.exit_code == 2 and not out.exists()
    (line,) = lines_starting(result, "error")
    assert "over the 1,000-byte limit" in line, line


@pytest.mark.parametrize("cell", ["1e308", "-1e308", "inf", "1e400", "nan"])
def test_values_that_would_overflow_an_axis_are_left_out_with_one_warning(tmp_path, cell):
    log = tmp_path / "m.csv"
    log.write_text(HEADER + f"100,{cell},-1e308,1,0.5\n200,{cell},1e308,2,0.6\n300,1,2,3,0.7\n")
    result, out = plot(tmp_path, log)
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:4] == b"\x89PNG"
    (line,) = lines_starting(result, "warning")
    assert "left out of the plot" in line and "row 2, column mean_" in line, line


def test_empty_and_nan_cells_are_gaps_without_a_warning(tmp_path):
    log = tmp_path / "m.csv"
    log.write_text(HEADER + "100,nan,,1,\n200,1,2,2,0.5\n")
    result, out = plot(tmp_path, log)
    assert result.exit_code == 0 and out.is_file(), result.output
    assert not lines_starting(result, "warning"), result.output


@pytest.mark.parametrize("steps", ["1e308", "inf", "-5", "nan", "2e12"])
def test_steps_that_are_not_a_step_count_are_refused(tmp_path, steps):
    log = tmp_path / "m.csv"
    log.write_text(HEADER + f"100,1,1,1,0.5\n{steps},1,1,1,0.5\n")
    result, out = plot(tmp_path, log)
    assert result.exit_code == 2 and not out.exists(), result.output
    (line,) = lines_starting(result, "error")
    assert "row 3, column steps" in line and "0 to 1,000,000,000,000" in line, line


@pytest.mark.parametrize(
    "content,needle",
    [
        (b"\x89PNG\r\n\x1a\n\x00\xff\xfe", "not a text CSV"),
        (b"steps,mean_episode_reward,mean_loss,mean_td_error\n1,2\n", "row 2 has 2 cells"),
    ],
)
def test_plot_training_refuses_a_file_that_is_not_a_log(tmp_path, content, needle):
    bad = tmp_path / "x.csv"
    bad.write_bytes(content)
    result = invoke("plot-training", str(bad), "--out", str(tmp_path / "c.png"))
    assert result.exit_code == 2 and needle in one_error_line(result)
