"""Progress of long work: a bar redrawn in place on a terminal, plain lines now and then in a log."""

from __future__ import annotations

import io

import pytest

from wayfinder.progress import ERASE, Progress

pytestmark = pytest.mark.unit


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def run(stream: io.StringIO, total: float | None, steps: int, dt_s: float, per_step: float = 1.0) -> Progress:
    clock = Clock()
    progress = Progress("walk", total, "s simulated", stream, clock)
    for i in range(1, steps + 1):
        clock.now = i * dt_s
        progress.update(i * per_step, "0.69x real time")
    return progress


def test_off_a_terminal_a_plain_line_every_10_s_and_one_when_done():
    log = io.StringIO()
    run(log, None, steps=120, dt_s=0.5).close()  # a minute, no total
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and len(lines) == 7
    assert lines[0] == "walk: 20 s simulated, 0.69x real time, 10 s elapsed"
    assert lines[-2].endswith(", 60 s elapsed") and lines[-1] == lines[-2]  # the last update, then done


def test_off_a_terminal_each_tenth_of_the_total_gets_a_line_but_not_more_than_one_a_second():
    log = io.StringIO()
    run(log, 100, steps=100, dt_s=0.5)  # 1 % each half second: 10 % every 5 s
    lines = log.getvalue().splitlines()
    assert [line.split(":")[1].split()[0] for line in lines] == [f"{p}%" for p in range(10, 101, 10)]
    assert lines[0] == "walk: 10% 10 of 100 s simulated, 0.69x real time, 5 s elapsed"
    fast = io.StringIO()
    run(fast, 100, steps=100, dt_s=0.05)  # all of it in 5 s: a line a second
    assert len(fast.getvalue().splitlines()) == 5


def test_on_a_terminal_the_bar_is_redrawn_in_place_at_most_4_times_a_second():
    terminal = Terminal()
    progress = run(terminal, 40, steps=40, dt_s=0.05, per_step=0.5)  # 2 s of updates, 20 a second
    drawn = terminal.getvalue()
    assert "\n" not in drawn and drawn.startswith(ERASE) and 8 <= drawn.count(ERASE) <= 9
    progress.close()
    bar = "[############............] 50% 20 of 40 s simulated, 0.69x real time, 2 s elapsed"
    assert terminal.getvalue().endswith(f"{ERASE}walk: {bar}\n")


def test_a_failed_task_erases_its_bar_and_adds_no_line():
    for stream in (Terminal(), io.StringIO()):
        with pytest.raises(RuntimeError), Progress("map build", None, "objects", stream, Clock()) as progress:
            progress.update(10)
            raise RuntimeError("cannot read")
        assert stream.getvalue() in ("", f"{ERASE}map build: 10 objects, 0 s elapsed{ERASE}")
        assert "\n" not in stream.getvalue()


def test_other_lines_on_the_terminal_go_above_the_bar():
    terminal = Terminal()
    progress = Progress("walk", 40, "s simulated", terminal, Clock())
    progress.update(4)
    emit = progress.wrap(lambda line: terminal.write(line + "\n"))
    emit("cue beep")
    bar = "walk: [##......................] 10% 4 of 40 s simulated, 0 s elapsed"
    assert terminal.getvalue() == f"{ERASE}{bar}{ERASE}cue beep\n{ERASE}{bar}"
    plain = io.StringIO()
    Progress("walk", 40, "s simulated", plain, Clock()).wrap(lambda line: plain.write(line + "\n"))("cue beep")
    assert plain.getvalue() == "cue beep\n"
