"""A tool ended by a signal: its clean-up runs, one line, exit 130."""
import os
import signal
import time

from drill_plant.tool_main import EXIT_INTERRUPTED, interruptible


def test_sigterm_runs_the_tools_clean_up_and_ends_in_one_line(capsys):
    cleaned = []

    @interruptible("demo", "what it wrote stays")
    def main(argv=None):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the signal interrupts this
            return 0
        finally:
            cleaned.append(True)

    try:
        assert main([]) == EXIT_INTERRUPTED
        assert cleaned == [True]
        assert capsys.readouterr().err == "demo: stopped by a signal; what it wrote stays\n"
        # while on its way out, a further signal is ignored
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)


def test_a_tool_that_ends_normally_keeps_its_code_and_the_default_handler():
    @interruptible("demo")
    def main(argv=None):
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        return 3

    assert main([]) == 3
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_other_errors_pass_through():
    @interruptible("demo")
    def main(argv=None):
        raise ValueError("a bug")

    try:
        main([])
    except ValueError as exc:
        assert str(exc) == "a bug"
    else:
        raise AssertionError("the error was swallowed")
