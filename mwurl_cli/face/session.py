"""The terminal session of reward-experts (§4.3): a person sees each round's behaviour and rates it in [-1, 1]."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

from rich.console import Console

from mwurl_cli import signals
from mwurl_cli.face.render import episode_facts, render_episode, render_weights
from mwurl_cli.methods.feedback import RoundInfo, SessionPaused, parse_rating

QUESTION = "How satisfied are you, from -1 (completely unsatisfied) to 1 (completely satisfied)?"
ACCEPTED = "type a number from -1 to 1 (such as 0.5, -1, +.3), s to skip this round, q to quit, ? for help"
HELP = """\
Your rating H steers the weights of the reward strategies. Strategies whose weight is above the average gain
weight when you are satisfied (H > 0) and lose it when you are not (H < 0); those below the average do the
opposite. The agent is then trained for a few more episodes on the new mix of strategies, and you rate again.
  a number in [-1, 1]   your rating: -1 completely unsatisfied, 0 indifferent, 1 completely satisfied
  s                     skip this round: no weight changes
  q  (or Ctrl-D)        save the session and quit; `mwurl resume FOLDER` continues exactly here
  Ctrl-C                the same, at any moment
"""


class TerminalRater:
    """Asks a person for one rating per round: with the drawing on a terminal, one plain line per round otherwise."""

    def __init__(self, label: str, stdin: TextIO | None = None, console: Console | None = None):
        self.label = label
        self.stdin = stdin or sys.stdin
        self.interactive = self.stdin.isatty()
        self.console = console or Console(highlight=False, soft_wrap=not self.interactive)
        self._stamp = ""
        self._introduced = False

    def stamp(self) -> str:
        """When the last rating was given (ISO 8601), for feedback.csv."""
        return self._stamp

    def rate(self, info: RoundInfo) -> float | None:
        if self.interactive:
            if not self._introduced:
                self._intro(info)
            self._show(info)
        while True:
            text = self._ask(info)
            answer = text.strip().lower()
            if answer == "?":
                self.console.print(HELP)
                continue
            if answer == "q":
                raise SessionPaused()
            if answer in ("s", "skip"):
                self._stamp = time.strftime("%Y-%m-%dT%H:%M:%S%z")
                return None
            try:
                if answer == "":
                    raise ValueError("an empty answer")
                h = parse_rating(text)
            except ValueError as e:
                self.console.print(f"not accepted ({e}): {ACCEPTED}", style="yellow")
                continue
            self._stamp = time.strftime("%Y-%m-%dT%H:%M:%S%z")
            return h

    def _ask(self, info: RoundInfo) -> str:
        prompt = f"rating for round {info.round}/{info.total} [-1..1, s, q, ?]: "
        try:
            if self.interactive:
                self.console.print(prompt, end="")
                with signals.interruptible():  # blocked on the person: nothing else runs, so Ctrl-C acts at once
                    return input()
            print(prompt, end="", flush=True)
            with signals.interruptible():
                line = self.stdin.readline()
            if line == "":
                raise EOFError
            print(line.rstrip("\n"))
            return line
        except EOFError:
            raise SessionPaused() from None

    def _intro(self, info: RoundInfo) -> None:
        self._introduced = True
        self.console.rule(f"mwurl: rate the agent ({self.label})")
        self.console.print(
            f"The agent learns the maze from a mix of reward strategies. After every round of episodes you see its "
            f"latest episode and rate it; {info.total} rounds in all.\n{ACCEPTED}.\n"
        )

    def _show(self, info: RoundInfo) -> None:
        mdp, trace = info.mdp, info.trace
        facts = episode_facts(mdp, trace)
        self.console.rule(f"round {info.round} of {info.total} · after episode {info.episode}")
        self.console.print(render_episode(mdp, trace, self.console.width), end="")
        hazards = f"{facts['holes']} hole(s), {facts['cliff_falls']} cliff fall(s)"
        goal = "reached the goal" if facts["goal"] else "did not reach the goal"
        self.console.print(
            f"latest episode: {facts['steps']} steps, {goal}, hazards: {hazards}, {facts['bumps']} "
            f"bump(s) into walls; return {info.episode_return:g} in the maze's own reward"
        )
        legend = (
            "each step: the state, the action taken, the state it led to"
            if mdp.source is not None
            else "arrows: last move tried in a cell; !: bumped into a wall there; *: entered"
        )
        self.console.print(f"{legend}\nstrategy weights:")
        self.console.print(render_weights(info.weights or {}), end="")
        self.console.print(QUESTION)


def terminal_rater(task: Any, mdp: Any) -> TerminalRater:
    """The rater of one task of a human session (the runner calls this when the task starts)."""
    return TerminalRater(task.label)
