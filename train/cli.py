"""What every command line of ``train`` shares: one-line usage errors and one-line failures."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import NoReturn

#: errors whose message is the whole story (no exception class name in front of it)
EXPECTED_ERRORS: tuple[type[BaseException], ...] = (ValueError, FileNotFoundError)


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line (exit code 2), not usage + message; an
    unrecognised option gets the close valid ones (``--epsiodes``: did you mean '--episodes')."""

    def error(self, message: str) -> NoReturn:
        from gantry_env.errors import did_you_mean

        if message.startswith("unrecognized arguments:"):
            given = [w.split("=", 1)[0] for w in message.split(":", 1)[1].split() if w.startswith("--")]
            message += did_you_mean(given, [o for o in self._option_string_actions if o.startswith("--")])
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def parser(prog: str, doc: str | None) -> OneLineParser:
    """A :class:`OneLineParser` named ``prog``, described by the first paragraph of ``doc``."""
    return OneLineParser(
        prog=prog, description=(doc or "").split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )


def report_failure(prog: str, e: BaseException, expected: tuple[type[BaseException], ...] = ()) -> int:
    """Print ``prog: error: <message>`` on one line of stderr and return the exit code 1.

    The message is the exception's text with its whitespace folded; an exception that is not one of
    the package's errors, :data:`EXPECTED_ERRORS` or ``expected`` gets its class name in front.
    """
    from gantry_env.errors import GantryError

    msg = " ".join(str(e).split()) or type(e).__name__
    if not isinstance(e, (GantryError, *EXPECTED_ERRORS, *expected)):
        msg = f"{type(e).__name__}: {msg}"
    print(f"{prog}: error: {msg}", file=sys.stderr)
    return 1


def run(prog: str, command: Callable[[], int], debug: bool = False) -> int:
    """``command()``'s exit code; Ctrl-C is 130 with one line, any failure one line and 1 (``debug``:
    the traceback instead)."""
    try:
        return command()
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        if debug:
            raise
        return report_failure(prog, e)
