"""What every command line of the package shares: ``--version`` and the exit codes in ``--help``."""

from __future__ import annotations

import argparse

from controller import __version__


def command_parser(prog: str, description: str, exit_codes: dict[int, str]) -> argparse.ArgumentParser:
    """An ArgumentParser with ``--version`` whose ``--help`` ends with the command's exit codes."""
    epilog = "exit status:\n" + "\n".join(f"  {code:<4} {meaning}" for code, meaning in exit_codes.items())
    parser = argparse.ArgumentParser(prog=prog, description=description, epilog=epilog,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return parser
