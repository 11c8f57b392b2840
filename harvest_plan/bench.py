"""``harvest-plan bench``: the planner benchmark of ``benchmarks/runner.py`` behind the CLI.

The benchmark code lives in the repository's ``benchmarks/`` package (it sits on top of
harvest_plan and the PyPI ``ompl`` peer). This shim finds it next to the installed package (a
source checkout or an in-place editable install) and runs its command line.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path

from harvest_plan.exceptions import HarvestPlanError

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``harvest-plan bench`` with ``argv`` (``--help`` lists the options).

    Raises:
        HarvestPlanError: The ``benchmarks`` package is not importable (a wheel install
            without the repository).
    """
    if importlib.util.find_spec("benchmarks") is None:
        root = Path(__file__).resolve().parent.parent
        if (root / "benchmarks" / "runner.py").is_file():
            sys.path.insert(0, str(root))
    try:
        from benchmarks.runner import main as runner_main
    except ImportError as e:
        raise HarvestPlanError(
            "harvest-plan bench needs the repository's benchmarks/ package: run it from a "
            f"source checkout of harvest_plan (pip install -e .) ({e})"
        ) from e
    return runner_main(argv)
