"""The progress bar: drawn on a terminal, quiet in a log."""
import io

from drill_plant.progress import Progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_quiet_when_not_a_terminal():
    out = io.StringIO()
    p = Progress("job", 10, "runs", stream=out)
    for _ in range(10):
        p.advance()
    assert out.getvalue() == "" and p.done == 10


def test_counts_rate_and_finishes_the_line_on_a_terminal():
    out = _Tty()
    p = Progress("atlas", 4, "runs", stream=out)
    p.advance(4)
    text = out.getvalue()
    assert "atlas [" in text and "4/4 runs" in text and "runs/s" in text and text.endswith("\n")


def test_fractions_show_percent():
    out = _Tty()
    Progress("WOB 20 kN", stream=out)(1.0)
    assert "100%" in out.getvalue()
