"""The errors that the command line reports without a traceback, and their exit codes.

They live below every other module so that a library layer (the tuner's command, the study
runner) can raise them without importing the command line.
"""

from __future__ import annotations

__all__ = ["EXIT_DIFFER", "EXIT_FILES", "EXIT_INPUT", "InputError"]

#: Exit code of bad command-line input (argparse's own code for a usage error).
EXIT_INPUT = 2
#: Exit code when a file could not be read or written (or the scheduler not reached).
EXIT_FILES = 3
#: Exit code of ``flexhdp compare`` when the two studies differ.
EXIT_DIFFER = 4


class InputError(Exception):
    """Bad command-line input; reported without a traceback, exit code :data:`EXIT_INPUT`."""
