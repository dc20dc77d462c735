"""One task from start (or a checkpoint) to its end: episodes in chunks, exact evaluations, checkpoints, as events.

`run_task` emits typed events in the order the writer must apply them: `Rows` for every chunk of episodes (and
the method's own logs) and every evaluation point, now and then a `Checkpoint` after the rows it covers, and at
the end the final policy's rows and `Done`. Rows are formatted here, so that parallel workers, not the main
process, do that work; a checkpoint never runs ahead of the rows emitted before it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, NamedTuple

from mwurl_cli.config.load import Config
from mwurl_cli.config.plan import Task, config_of, eval_points, prepare_mdp, seed_sequence, setting_of
from mwurl_cli.folder.csvs import format_episode_rows, format_rows
from mwurl_cli.folder.layout import (
    EPISODE_COLUMNS,
    EPISODES_CSV,
    EVAL_COLUMNS,
    EVALS_CSV,
    KEY_COLUMNS,
    POLICY_COLUMNS,
    POLICY_TABLE_COLUMNS,
    POLICY_TABLE_CSV,
)
from mwurl_cli.folder.state import restore_state, save_state
from mwurl_cli.methods import EPISODE_FIELDS, Method, MethodSpec, spec_of
from mwurl_cli.model.jit import compile_seconds, mark_warm
from mwurl_cli.model.maze import ACTIONS
from mwurl_cli.model.mdp import TabularMDP, evaluate_policy, optimal_values, stationary_reference
from mwurl_cli.signals import check as check_signals
from mwurl_cli.trace import moment


class Pace(NamedTuple):
    """How a task's work is cut, never what it computes (`runner.RunOptions.pace`): a running task checkpoints its
    method at most every `checkpoint_seconds` of its own compute (kernels and exact evaluations), after the rows of
    a chunk (0: after every chunk and evaluation point); the episodes between evaluation points run in calls of
    about `chunk_seconds` of compute (0: one episode a call; the rows must not depend on how a stretch is cut)."""

    checkpoint_seconds: float = 2.0
    chunk_seconds: float = 0.5


@dataclass(frozen=True)
class Rows:
    """Rows for one file, already CSV text; `episodes`: how many episodes they finish (for the progress bar)."""

    file: str
    columns: tuple[str, ...]
    text: str
    count: int
    episodes: int = 0


@dataclass(frozen=True)
class Checkpoint:
    """The method's whole state after `episodes` episodes; covers every row emitted before it."""

    episodes: int
    state: bytes
    #: the task's compute so far (as `Done.timing`), for a task continued elsewhere from this checkpoint
    timing: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Done:
    """The task ended; its timing for the manifest."""

    timing: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Warmed:
    """A process's kernels are ready for the tasks it will run (see `warm_up`): the seconds that took, and of them
    the seconds numba spent compiling (0 when every kernel came from its cache)."""

    seconds: float
    compile_seconds: float
    methods: int


Event = Rows | Checkpoint | Done | Warmed
Emit = Callable[[Event], None]
#: rater(task, mdp) -> the rater of a task a person rates (see MethodSpec.person).
Rater = Callable[[Task, TabularMDP], Any]


#: Rows are held back and merged per file for at most this long (and this many characters), then sent on: a short
#: task's few dozen chunks and evaluation points reach the writer as a handful of events, not one each.
BATCH_SECONDS, BATCH_CHARS = 0.25, 4_000_000


class Batched:
    """An emitter that merges Rows per file until a checkpoint, the task's end, BATCH_SECONDS or BATCH_CHARS. The
    merged text is the rows' text in order (so files and their hashes are what they were); a checkpoint still comes
    after every row it covers; rows held back when the task is stopped were covered by no checkpoint, and a resume
    would drop them anyway."""

    def __init__(self, emit: Emit):
        self.emit, self.pending, self.chars, self.since = emit, {}, 0, time.monotonic()

    def __call__(self, event: Event) -> None:
        if isinstance(event, Rows):
            self.pending.setdefault(event.file, []).append(event)
            self.chars += len(event.text)
            if self.chars > BATCH_CHARS or time.monotonic() - self.since > BATCH_SECONDS:
                self.flush()
            return
        self.flush()
        self.emit(event)

    def flush(self) -> None:
        for group in self.pending.values():
            self.emit(group[0] if len(group) == 1 else _merged(group))
        self.pending, self.chars, self.since = {}, 0, time.monotonic()


def _merged(group: list[Rows]) -> Rows:
    first = group[0]
    return Rows(
        first.file,
        first.columns,
        "".join(g.text for g in group),
        sum(g.count for g in group),
        sum(g.episodes for g in group),
    )


@dataclass
class _Clock:
    """Compute time of a task (kernels and exact evaluations): all of it, since the last checkpoint, and the time
    numba spent compiling during it, which is left out of both (a kernel compiles once per machine, not per task)."""

    busy: float = 0.0
    since: float = 0.0
    steps: int = 0
    compiling: float = 0.0

    def add(self, steps: int, took: float, compiled: float) -> None:
        self.busy += took - compiled
        self.since += took - compiled
        self.steps += steps
        self.compiling += compiled

    def timing(self) -> dict[str, float]:
        return {"steps": self.steps, "seconds": self.busy, "compile_seconds": self.compiling}


def timed(fn: Callable[[], Any]) -> tuple[Any, float, float]:
    """fn(), the seconds it took and the seconds of them numba spent compiling."""
    c0, t0 = compile_seconds(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, compile_seconds() - c0


def build_method(config: Config, task: Task, mdp: TabularMDP, rater: Rater | None) -> tuple[MethodSpec, Method]:
    """The task's method, fresh from its seed; with a rater when a person rates it."""
    spec, params = spec_of(task.method), config.params_of(task.method)
    extra = {"rater": rater(task, mdp)} if rater and spec.person(params) else {}
    return spec, spec.build(mdp, params, setting_of(config), seed_sequence(config, task.seed), **extra)


def run_task(
    config: Config,
    task: Task,
    emit: Emit,
    start: tuple[int, bytes] | None = None,
    rater: Rater | None = None,
    pace: Pace = Pace(),
) -> None:
    """Run one task, or continue it from a checkpoint `start` = (episodes done, method state), at `pace`; see the
    module. Its rows come in batches (`Batched`)."""
    _run_task(config, task, Batched(emit), (start, rater, pace))


def _run_task(config: Config, task: Task, emit: Emit, how: tuple[Any, Rater | None, Pace]) -> None:
    start, rater, pace = how
    mdp = prepare_mdp(config := config_of(config, task), task.maze)
    spec, method = build_method(config, task, mdp, rater)
    done = 0
    if start is not None:
        done = start[0]
        restore_state(method, mdp, start[1])
    evaluate = _Evaluator(config, mdp, task)
    clock, chunk = _Clock(), 1  # episodes per call, grown to about pace.chunk_seconds (rows do not depend on it)
    evals, syncs = set(eval_points(config)), set(method.sync_points())
    for point in sorted(p for p in evals | syncs if p > done or (p == 0 and start is None)):
        while done < point:
            # A long stretch between evaluations is run in chunks, so that its rows, the progress bar and the
            # checkpoints keep coming; a session with sync points (a person rating) runs its rounds whole.
            count = point - done if syncs else min(point - done, chunk)
            took = _chunk(spec, method, task, done, count, clock, emit)
            check_signals()  # after every compiled call, whatever the batch holds back (a resume redoes it)
            done += count
            chunk = _grown(chunk, took, pace.chunk_seconds)
            if done < point and clock.since >= pace.checkpoint_seconds:
                _checkpoint(method, mdp, done, clock, evaluate, emit)
        if point in evals:
            before = evaluate.seconds
            emit(evaluate.point(method, done))
            clock.since += evaluate.seconds - before  # an exact evaluation is compute a checkpoint saves too
        due = clock.since >= pace.checkpoint_seconds or (point in syncs and method.checkpoint_at_sync)
        if due and done < config.episodes:
            _checkpoint(method, mdp, done, clock, evaluate, emit)
    emit(evaluate.final_policy())
    emit(Done(_timing(clock, evaluate)))


def _grown(chunk: int, took: float, seconds: float) -> int:
    """The next call's episodes: doubled while a call takes under half of `seconds`, halved over twice it."""
    return chunk * 2 if took < seconds / 2 else max(1, chunk // 2) if took > 2 * seconds else chunk


def _chunk(spec: MethodSpec, method: Method, task: Task, done: int, count: int, clock: _Clock, emit: Emit) -> float:
    """Run `count` episodes from `done`; emit their rows and the method's log rows; returns the seconds taken."""
    moment("kernel call")
    out, took, compiled = timed(lambda: method.run_episodes(done, count))
    moment("kernel returned")
    clock.add(int(out["steps"].sum()), took, compiled)
    key = task.key
    text = format_episode_rows(key, done, [out[f].tolist() for f in EPISODE_FIELDS])
    emit(Rows(EPISODES_CSV, task.keyed(EPISODE_COLUMNS), text, count, episodes=count))
    logs = {log.file: log for log in spec.logs}
    for name, rows in method.drain_logs().items():
        if rows:
            full = task.keyed((*KEY_COLUMNS[:3], *logs[name].names))
            emit(Rows(name, full, format_rows([(*key, *row) for row in rows]), len(rows)))
    return took - compiled


def _checkpoint(method: Method, mdp: TabularMDP, done: int, clock: _Clock, evaluate: _Evaluator, emit: Emit) -> None:
    emit(Checkpoint(done, save_state(method, mdp), _timing(clock, evaluate)))
    clock.since = 0.0


def _timing(clock: _Clock, evaluate: _Evaluator) -> dict[str, float]:
    """A task's compute so far, as the manifest records it: its kernels' and its exact evaluations', and apart from
    both the seconds numba spent compiling during the task (0 where the process was warmed up first)."""
    timing = clock.timing()
    return {
        **timing,
        "eval_seconds": evaluate.seconds,
        "compile_seconds": timing["compile_seconds"] + evaluate.compiled,
    }


def representatives(jobs: list[tuple[Config, Task, Any]]) -> list[tuple[Config, Task]]:
    """One job per method (its first) of `jobs`: what `warm_up` runs."""
    first: dict[str, tuple[Config, Task]] = {}
    for config, task, *_ in jobs:
        first.setdefault(task.method, (config, task))
    return list(first.values())


def warm_up(jobs: list[tuple[Config, Task]]) -> Warmed:
    """Each method of `jobs` run for one episode on its maze with a state of its own that is then dropped, evaluated
    exactly, its final policy taken: every kernel its tasks call is compiled (or loaded from numba's cache) now, so
    that no task's time holds it and a progress display's estimate starts after it. No row comes of it."""
    c0, t0 = compile_seconds(), time.perf_counter()
    for config, task in jobs:
        check_signals()  # between methods: compiling one method's kernels takes seconds on an empty cache
        config = config_of(config, task)
        mdp = prepare_mdp(config, task.maze)
        spec, params = spec_of(task.method), config.params_of(task.method)
        if spec.person(params):  # nobody is asked: the simulated person stands in
            params = spec.rate_with(params, "oracle")
        method = spec.build(mdp, params, setting_of(config), seed_sequence(config, task.seed))
        method.run_episodes(0, 1)
        method.drain_logs()
        check_signals()
        evaluate = _Evaluator(config, mdp, task)
        evaluate.point(method, 1)
        evaluate.final_policy()
    mark_warm()
    return Warmed(time.perf_counter() - t0, compile_seconds() - c0, len(jobs))


@lru_cache(maxsize=32)
def references(mdp: TabularMDP, gamma: float, horizon: int) -> tuple[float, float]:
    """The optimum and the stationary reference from the start: once per model and setting in a process (a model is
    one object per maze, dynamics and rewards, see `plan.prepare_mdp`)."""
    v_star, q_star = optimal_values(mdp, gamma, horizon)
    return mdp.from_start(v_star), float(stationary_reference(mdp, gamma, horizon, q_star))


class _Evaluator:
    """The exact evaluation of a task's policy at each point, against the optimum and the stationary reference."""

    def __init__(self, config: Config, mdp: TabularMDP, task: Task):
        self.config, self.mdp, self.task, self.key = config, mdp, task, task.key
        #: the exact computations (optimum, reference, every evaluation) and the compiling they caused
        (self.optimal, self.stationary), took, self.compiled = timed(
            lambda: references(mdp, config.gamma, config.max_steps)
        )
        self.seconds = took - self.compiled
        self.last: tuple[Any, Any] | None = None
        self.memo: dict[str, tuple[bytes, Any]] = {}

    def evaluate(self, policy: Any, which: str) -> Any:
        """The exact evaluation of `policy`; when it is bitwise the policy `which` had at the last point (late in
        training a greedy policy rarely changes), the numbers of then: the same rows, without the work."""
        key = policy.tobytes()
        if which in self.memo and self.memo[which][0] == key:
            return self.memo[which][1]
        ev, took, compiled = timed(lambda: evaluate_policy(self.mdp, policy, self.config.gamma, self.config.max_steps))
        self.seconds += took - compiled
        self.compiled += compiled
        self.memo[which] = (key, ev)
        return ev

    def point(self, method: Method, done: int) -> Rows:
        policy = method.policy()
        ev = self.evaluate(policy, "deployed")
        self.last = (policy, ev)
        gap = self.optimal - ev.value
        row = (
            *self.key,
            done,
            ev.value,
            ev.success_probability,
            self.optimal,
            gap,
            self.stationary,
            *self.behaviour(method, done, ev),
        )
        return Rows(EVALS_CSV, self.task.keyed(EVAL_COLUMNS), format_rows([row]), 1)

    def behaviour(self, method: Method, done: int, deployed: Any) -> tuple[float, float, float | str]:
        """(value, success, standard error or "" when exact) of what the method does while it learns."""
        gamma, horizon = self.config.gamma, self.config.max_steps
        estimate = method.behaviour_estimate(gamma, horizon, done)
        if estimate is not None:
            value, success, se = estimate
            return value, success, "" if se is None else se
        acting = method.behaviour(done)
        ev = deployed if acting is None else self.evaluate(acting, "behaviour")
        return ev.value, ev.success_probability, ""

    def final_policy(self) -> Rows:
        """The last evaluated policy with its exact state values: on a grid whose actions are the four moves,
        policies.csv (one row per state with a cell, the moves' probabilities by name); on any other model,
        policy-table.csv (one row per state: its label, value, most probable action and that action's probability)."""
        policy, ev = self.last
        m = self.mdp
        if m.maze is not None and sorted(m.actions) == sorted(ACTIONS):
            order = [m.actions.index(name) for name in ACTIONS]
            rows = [
                (*self.key, s, int(r), int(c), float(ev.values[s]), *map(float, policy[s, order]))
                for s, (r, c) in enumerate(m.cells)
                if r >= 0
            ]
            columns = self.task.keyed((*KEY_COLUMNS[:3], *POLICY_COLUMNS))
            return Rows("policies.csv", columns, format_rows(rows), len(rows))
        best = policy.argmax(axis=1)
        rows = [
            (*self.key, s, m.label(s), float(ev.values[s]), m.actions[a], float(policy[s, a]))
            for s, a in enumerate(best)
        ]
        columns = self.task.keyed((*KEY_COLUMNS[:3], *POLICY_TABLE_COLUMNS))
        return Rows(POLICY_TABLE_CSV, columns, format_rows(rows), len(rows))
