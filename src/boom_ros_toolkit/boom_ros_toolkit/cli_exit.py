"""Exit statuses of the command-line tools, and their quiet end when the output is closed.

Every tool (boom_graph, boom-sim, boom-report, boom-bag, boom-params) ends with one of these
statuses; each one's ``--help`` says what they mean for it:

    0    done
    1    the run failed for another reason than its input
    2    bad input: arguments, files or values; one line says what
    130  interrupted (Ctrl-C; 143 for SIGTERM)
    141  the output was closed early (e.g. piped into ``head``): nothing more is printed
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from contextlib import suppress

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_INTERRUPTED",
    "EXIT_OUTPUT_CLOSED",
    "quiet_when_output_closed",
    "run_command",
]

EXIT_FAILED, EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OUTPUT_CLOSED = 1, 2, 130, 141


def _stdout_to_devnull() -> None:
    """After a broken pipe: nothing more reaches the reader, the final flush must not fail."""
    with suppress(OSError, ValueError):  # ValueError: stdout is no file (in-process callers)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def quiet_when_output_closed(run: Callable[[], int]) -> int:
    """``run()``'s status, or EXIT_OUTPUT_CLOSED without a traceback if stdout was closed.

    Unix tools piped into ``head`` end quietly when the reader goes: the flush happens here,
    where a closed pipe shows, not at interpreter exit.
    """
    try:
        try:
            return run()
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        _stdout_to_devnull()
        return EXIT_OUTPUT_CLOSED


def run_command(prog: str, run: Callable[[], int],
                bad_input: tuple[type[BaseException], ...],
                interrupted: str = "interrupted") -> int:
    """``run()`` with the tools' common endings, one line on stderr for each.

    ``bad_input`` exceptions: ``<prog>: error: <message>``, EXIT_BAD_INPUT; Ctrl-C:
    ``<prog>: <interrupted>``, EXIT_INTERRUPTED; another OSError (a file that could not be
    written): EXIT_FAILED; stdout closed: EXIT_OUTPUT_CLOSED, quietly.
    """

    def guarded() -> int:
        try:
            return run()
        except bad_input as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt:
            print(f"\n{prog}: {interrupted}", file=sys.stderr)
            return EXIT_INTERRUPTED
        except OSError as exc:
            if isinstance(exc, BrokenPipeError):
                raise
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return EXIT_FAILED

    return quiet_when_output_closed(guarded)
