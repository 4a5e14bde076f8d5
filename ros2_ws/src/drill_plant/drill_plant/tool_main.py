"""How every command-line tool of the project (not a node) ends on Ctrl-C and SIGTERM.

A tool's ``main`` is wrapped with :func:`interruptible`: SIGTERM is turned into
``KeyboardInterrupt`` (unless rclpy or the tool installed a handler of its own; rclpy's
ends in ``ExternalShutdownException``), so the tool's ``finally`` blocks stop the processes
it started and close what it writes; the tool then prints one line saying what is kept
and exits with 130. A second signal while it cleans up is ignored.
"""
from __future__ import annotations

import functools
import signal
import sys
import threading
from typing import Callable, Sequence

#: exit code of a tool stopped by Ctrl-C or SIGTERM (as a shell reports a SIGINT)
EXIT_INTERRUPTED = 130


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _is_shutdown(exc: BaseException) -> bool:
    """rclpy's answer to a signal: the context was shut down under a spinning call."""
    executors = sys.modules.get("rclpy.executors")
    return executors is not None and isinstance(exc, executors.ExternalShutdownException)


def interruptible(prog: str, kept: str = "") -> Callable[[Callable[..., int]], Callable[..., int]]:
    """Wrap a tool's ``main(argv) -> int``: a signal ends it in one line (``prog: stopped by a
    signal; kept``)."""
    def wrap(main: Callable[..., int]) -> Callable[..., int]:
        @functools.wraps(main)
        def run(argv: Sequence[str] | None = None) -> int:
            main_thread = threading.current_thread() is threading.main_thread()
            installed = main_thread and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
            if installed:
                signal.signal(signal.SIGTERM, _interrupt)
            try:
                return main(argv)
            except KeyboardInterrupt:
                pass
            except Exception as exc:
                if not _is_shutdown(exc):
                    raise
            finally:
                if installed:
                    signal.signal(signal.SIGTERM, signal.SIG_DFL)
            if main_thread:
                for sig in (signal.SIGINT, signal.SIGTERM):
                    signal.signal(sig, signal.SIG_IGN)
            print(f"{prog}: stopped by a signal" + (f"; {kept}" if kept else ""), file=sys.stderr)
            return EXIT_INTERRUPTED
        return run
    return wrap


def tool_description(doc: str | None) -> str:
    """The first paragraph of a module docstring on one line: a tool's ``--help`` description."""
    return " ".join((doc or "").strip().split("\n\n")[0].split())
