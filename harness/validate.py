"""Run the validation harness from a clone: ``python harness/validate.py [ARGS]`` is ``tmpjump validate [ARGS]``."""

from __future__ import annotations

import sys

from tmpjump.cli import entry_point

if __name__ == "__main__":
    sys.argv[1:1] = ["validate"]
    entry_point()
