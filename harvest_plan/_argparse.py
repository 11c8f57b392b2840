"""Argument parsing shared by the command lines: one-line errors, every default in --help."""

from __future__ import annotations

import argparse
from typing import NoReturn

__all__ = ["HelpFormatter", "OneLineErrorParser"]


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows each option's default, unless its help already says it ("(default: ...)")."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if "(default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


class OneLineErrorParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr (and exit status 2)."""

    def error(self, message: str) -> NoReturn:
        """Print ``<prog>: error: <message>`` and exit 2 (argparse's status for bad usage)."""
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")
