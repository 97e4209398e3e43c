"""Bad input and "did you mean": a leaf module every other one may import."""

from __future__ import annotations

import difflib

# the command line's exit codes (signals stopping a run: 128 + the signal, see stop.EXIT_CODES)
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_OUTSIDE_TOLERANCE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130

MAX_PROBLEM_LINES = 10  # one line per problem, but not a screenful: the first ones, then how many more


class ScenarioError(ValueError):
    """Bad input; ``problems`` holds one line per problem."""

    def __init__(self, problems: list[str]):
        self.problems = problems
        super().__init__("\n".join(problems))

    def shown(self) -> list[str]:
        """The lines to print: every problem, or the first ones and a line that counts the rest."""
        if len(self.problems) <= MAX_PROBLEM_LINES:
            return self.problems
        more = len(self.problems) - MAX_PROBLEM_LINES + 1
        return [*self.problems[:MAX_PROBLEM_LINES - 1], f"... and {more:,} more problems"]


def suggest(key, known) -> str:
    """" (did you mean 'x'?)" for the closest known name, or ""."""
    close = difflib.get_close_matches(str(key), sorted(map(str, known)), n=1)
    if close and close[0] == str(key):  # '4' for the number 4: the type is what is wrong
        same = next(k for k in known if str(k) == str(key))
        return f" (a text: write {same!r} without quotes)" if isinstance(key, str) else \
            f" (a number: write '{same}' in quotes)"
    return f" (did you mean '{close[0]}'?)" if close else ""
