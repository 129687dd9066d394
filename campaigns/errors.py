"""The two ways a campaign command fails: a bad input, or a run that cannot proceed."""
from __future__ import annotations

from cosim.ssd import ProblemsError


class CampaignError(ProblemsError):
    """Problems in a campaign file or a command's arguments, each naming its key and value
    (reported all at once; the command line exits with status 2)."""

    heading = "invalid campaign"

    def __init__(self, problems: list[str], path=None):
        if path is not None:
            self.heading = f"invalid campaign {path}"
        super().__init__(problems)


class RunError(RuntimeError):
    """A campaign that cannot run or finish: the scheduler is unreachable, every run failed
    (one line; the command line exits with status 1)."""
