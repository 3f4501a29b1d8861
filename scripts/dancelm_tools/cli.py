"""What the commands that a farm or a pipeline drives (scripts/batch.py,
scripts/blender/generate.py) share: errors as one line, "PROG: error: MESSAGE", with exit code 2
and no usage text, so a log names the problem in its last line. Standard library only (batch.py
runs on a farm worker's own python3, generate.py inside Blender)."""

from __future__ import annotations

import argparse
import sys

EXIT_BAD_INPUT = 2


def drop_mp_main() -> None:
    """Before a Blender --python script exits: one that imported multiprocessing (torch does)
    makes Blender segfault at exit (rc 139) unless __mp_main__ is dropped first."""
    sys.modules.pop("__mp_main__", None)


def fail(prog: str, message: str):
    print(f"{prog}: error: {message}", file=sys.stderr, flush=True)
    drop_mp_main()
    sys.exit(EXIT_BAD_INPUT)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors go through fail()."""

    def error(self, message):
        fail(self.prog, message)


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number of at least 1, got {value}")
    return value
