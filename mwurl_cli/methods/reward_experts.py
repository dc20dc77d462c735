"""§4.3 reward-strategy experts: MWU over K reward strategies, an inner learner trained on their combination, and
one rating H in [-1, 1] per round of `feedback_every` episodes."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mwurl_cli.errors import MwurlError
from mwurl_cli.methods import actor_critic, q_learning
from mwurl_cli.methods.base import DIAGNOSTICS, FigureSpec, Log, Method, MethodSpec, Setting, episode_buffers
from mwurl_cli.methods.feedback import FeedbackSource, Oracle, Replay, RoundInfo, read_ratings
from mwurl_cli.methods.mwu import RULES, eta_warnings
from mwurl_cli.methods.q_learning import QLearningParams
from mwurl_cli.methods.reward_strategies import STRATEGIES, strategy_rewards
from mwurl_cli.model.jit import kernel_module
from mwurl_cli.model.mdp import TabularMDP
from mwurl_cli.params import Check, param, prob

#: One row per round and strategy: the rating H (empty: skipped), the strategy's loss and weight before and after.
FEEDBACK = Log(
    "feedback.csv",
    (
        ("round", "int"),
        ("episode", "int"),
        ("rating", "optional"),
        ("strategy", "text"),
        ("loss", "float"),
        ("weight_before", "float"),
        ("weight_after", "float"),
        ("time", "text"),
    ),
)
#: The inner learners, by the name `learner` takes.
LEARNERS = {spec.name: spec for spec in (q_learning.SPEC, actor_critic.SPEC)}
AT_AVERAGE = 1e-12  # |w_k / sum w - 1/K| at or below this counts as "at 1/K" (the loss-0 case)


@dataclass(frozen=True)
class RewardExpertsParams:
    """Hyperparameters of reward-strategy experts."""

    eta: float = param(0.1, "MWU learning rate in (0, 1)", Check(0.0, 1.0, lo_open=True, hi_open=True))
    strategies: tuple[tuple[str, float], ...] = param(
        (("task", 1.0), ("progress", 1.0), ("safety", 1.0)),
        "the strategies R_k and their scales: " + "; ".join(f"{k}: {v}" for k, v in STRATEGIES.items()),
        Check(choices=tuple(STRATEGIES)),
    )
    combine: str = param(
        "normalized",
        "R = sum_k (w_k / sum_j w_j) R_k (normalized), or the paper's raw sum_k w_k R_k",
        Check(choices=("normalized", "raw")),
    )
    update: str = param("linear", "linear: w(1 - eta l) (the paper's); exp: w exp(-eta l)", Check(choices=tuple(RULES)))
    init_weights: tuple[float, ...] | None = param(
        None,
        "initial weights, one positive number per strategy (null: all 1)",
        Check(0.0, None, lo_open=True),
    )
    perturbation: float = param(
        1e-3,
        "log-weights start at log(init) + perturbation * U(-1, 1), seeded: equal weights never move (every loss is 0)",
        Check(0.0, None),
    )
    feedback_every: int = param(10, "episodes of the inner learner per round; then one rating H", Check(1, 100_000_000))
    feedback: str = param(
        "oracle",
        "who rates: oracle (a simulated person, exact), replay (ratings from replay_file) or human (you, at the "
        "terminal)",
        Check(choices=("oracle", "replay", "human")),
    )
    noise: float = prob(0.0, "oracle: standard deviation of Gaussian noise added to H before clipping")
    replay_file: str | None = param(
        None,
        "replay: a feedback.csv of an earlier run, or a text file with one rating per line",
        Check(path=True),
    )
    learner: str = param(
        "q-learning",
        "the inner learner trained on the combined reward",
        Check(choices=("q-learning", "actor-critic")),
    )
    learner_params: Any = param(
        QLearningParams(),
        "parameters of the inner learner (see its own entry)",
        Check(kind="section", section_of="learner"),
    )


def strategy_losses(p: np.ndarray, h: float) -> np.ndarray:
    """§4.3: l_k = H below the average weight 1/K, -H above it, 0 at it; p (K,) normalized weights."""
    k = len(p)
    above = p - 1.0 / k
    return np.where(above > AT_AVERAGE, -h, np.where(above < -AT_AVERAGE, h, 0.0))


class RewardExperts(Method):
    """Strategy log-weights logw (K,), their reward arrays (K, S, A, 3), the inner learner and the rater."""

    def __init__(
        self,
        mdp: TabularMDP,
        params: RewardExpertsParams,
        setting: Setting,
        seq: np.random.SeedSequence,
        rater: FeedbackSource | None = None,
    ):
        self.mdp, self.params, self.setting = mdp, params, setting
        learner_seq, init_seq, rater_seq = seq.spawn(3)
        self.names = [name for name, _ in params.strategies]
        self.R = np.stack([scale * strategy_rewards(mdp, name) for name, scale in params.strategies])
        init = np.ones(len(self.names)) if params.init_weights is None else np.asarray(params.init_weights, float)
        noise = np.random.Generator(np.random.PCG64(init_seq)).uniform(-1.0, 1.0, len(self.names))
        self.logw = np.log(init) + params.perturbation * noise
        learner = LEARNERS[params.learner]
        inner = params.learner_params if isinstance(params.learner_params, learner.params) else learner.params()
        self.learner = learner.build(mdp, inner, setting, learner_seq)
        rng = np.random.Generator(np.random.PCG64(rater_seq))
        if rater is not None:
            self.feedback = rater
        elif params.feedback == "human":
            raise MwurlError(
                "methods.reward-experts: feedback: human needs a person at a terminal; start it with mwurl run"
            )
        elif params.feedback == "replay":
            self.feedback = Replay(Path(params.replay_file or ""), mdp.name, _seed_index(seq))
        else:
            self.feedback = Oracle(mdp, setting.gamma, setting.max_steps, params.noise, rng)
        self.round = 0
        self.rounds = setting.episodes // params.feedback_every
        self._feedback_rows: list[tuple] = []
        self._diag_rows: list[tuple] = []

    @property
    def derived(self) -> tuple[str, ...]:
        """A person at the terminal is not part of a checkpoint; a resumed session gets the terminal anew."""
        return ("feedback",) if self.params.feedback == "human" else ()

    @property
    def checkpoint_at_sync(self) -> bool:
        """A human session saves after every rating."""
        return self.params.feedback == "human"

    def sync_points(self) -> list[int]:
        """Episode counts at which the runner writes rows (and a checkpoint): every round, for a human session."""
        every = self.params.feedback_every
        return list(range(every, self.setting.episodes + 1, every)) if self.params.feedback == "human" else []

    def combined_reward(self) -> np.ndarray:
        """R^t(s, a, s') = sum_k c_k R_k with c = w / sum w (normalized) or c = w (raw), shape (S, A, 3)."""
        mwu = kernel_module("mwurl_cli.methods.kernels.mwu")

        c = mwu.probabilities(self.logw) if self.params.combine == "normalized" else np.exp(self.logw)
        return (c @ self.R.reshape(len(c), -1)).reshape(self.R.shape[1:])

    def run_episodes(self, first: int, count: int) -> dict[str, np.ndarray]:
        every = self.params.feedback_every
        parts, e = [], first
        while e < first + count:
            block = min(first + count - e, every - e % every)
            self.learner.train_reward[:] = self.combined_reward()
            parts.append(self.learner.run_episodes(e, block))
            e += block
            if e % every == 0:
                self._rate(e, parts[-1])
        out = {k: np.concatenate([p[k] for p in parts]) for k in episode_buffers(0)}
        self._diag_rows.append((first, out["train_return"]))  # made into rows by drain_logs
        return out

    def _rate(self, episode: int, last: dict[str, np.ndarray]) -> None:
        mwu = kernel_module("mwurl_cli.methods.kernels.mwu")

        before = mwu.probabilities(self.logw)
        steps = int(last["steps"][-1])
        info = RoundInfo(
            self.round + 1,
            episode,
            self.learner.policy,
            total=self.rounds,
            mdp=self.mdp,
            trace=self.learner.trace[:steps].copy(),
            episode_return=float(last["return"][-1]),
            weights=dict(zip(self.names, before.tolist(), strict=True)),
        )
        h = self.feedback.rate(info)
        self.round += 1
        loss = np.zeros(len(before)) if h is None else strategy_losses(before, h)
        if h is not None:
            mwu.update(self.logw, loss, self.params.eta, RULES[self.params.update])
        after = mwu.probabilities(self.logw)
        rating = "" if h is None else h
        stamp = getattr(self.feedback, "stamp", lambda: "")()
        self._feedback_rows += [
            (self.round, episode, rating, *row, stamp)
            for row in zip(self.names, loss.tolist(), before.tolist(), after.tolist(), strict=True)
        ]

    def policy(self) -> np.ndarray:
        return self.learner.policy()

    def behaviour(self, episode: int) -> np.ndarray | None:
        """The inner learner's behaviour (its episodes are the method's)."""
        return self.learner.behaviour(episode)

    def drain_logs(self) -> dict[str, list[tuple]]:
        diagnostics = [
            (first + i, "train_return", v) for first, values in self._diag_rows for i, v in enumerate(values.tolist())
        ]
        out = {FEEDBACK.file: self._feedback_rows, DIAGNOSTICS.file: diagnostics}
        self._feedback_rows, self._diag_rows = [], []
        return out


#: Colours of the strategies in the weights figure (Tol's bright scheme: apart from the methods' own).
STRATEGY_COLOURS = ("#4477AA", "#EE6677", "#228833", "#CCBB44", "#66CCEE", "#AA3377")


def draw_weights(feedback: dict[str, np.ndarray], ax: Any, colour: str, params: dict[str, Any]) -> None:
    """The normalized strategy weights after each round (mean over seeds), and the ratings given."""
    rounds = np.unique(feedback["round"])
    for k, name in enumerate(dict.fromkeys(feedback["strategy"].tolist())):
        sel = feedback["strategy"] == name
        mean = [feedback["weight_after"][sel & (feedback["round"] == r)].mean() for r in rounds]
        ax.plot(rounds, mean, color=STRATEGY_COLOURS[k % len(STRATEGY_COLOURS)], lw=1.2, label=f"weight of {name}")
    twin = ax.twinx()
    first = feedback["strategy"] == feedback["strategy"][0]
    twin.scatter(feedback["round"][first], feedback["rating"][first], s=5, color=colour, alpha=0.6, label="rating H")
    twin.set(ylabel="rating H", ylim=(-1.1, 1.1))
    ax.set(xlabel="round", ylabel="normalized weight (mean over seeds)", ylim=(-0.02, 1.02))
    lines, labels = ax.get_legend_handles_labels()
    more, more_labels = twin.get_legend_handles_labels()
    ax.legend(lines + more, labels + more_labels, loc="center right", fontsize=6)
    ax.grid(True)


def rated_by(params: RewardExpertsParams, source: str) -> RewardExpertsParams:
    """The params with every rating from `source` (--feedback)."""
    return dataclasses.replace(params, feedback=source)


def _seed_index(seq: np.random.SeedSequence) -> int:
    """The seed index k of SeedSequence([base, k]), to pick a replayed session's own ratings."""
    entropy = seq.entropy
    return int(entropy[-1]) if isinstance(entropy, (list, tuple)) else 0


def check(mdp: TabularMDP, params: RewardExpertsParams, setting: Setting, source: str) -> None:
    """A replay needs a readable ratings file with a rating for every round of the run; weights must fit."""
    if params.init_weights is not None and len(params.init_weights) != len(params.strategies):
        raise MwurlError(
            f"methods.reward-experts.init_weights lists {len(params.init_weights)} weights for "
            f"{len(params.strategies)} strategies"
        )
    if params.feedback != "replay":
        return
    if not params.replay_file:
        raise MwurlError(
            "methods.reward-experts: feedback: replay needs replay_file (a feedback.csv or a list of ratings)"
        )
    rounds = setting.episodes // params.feedback_every
    ratings = read_ratings(Path(params.replay_file), mdp.name, None)  # the shortest seed's, in a feedback.csv
    if len(ratings) < rounds:
        raise MwurlError(
            f"{params.replay_file}: holds {len(ratings)} ratings for {mdp.name}, but the run "
            f"has {rounds} rounds ({setting.episodes} episodes / feedback_every {params.feedback_every})"
        )


SPEC = MethodSpec(
    name="reward-experts",
    params=RewardExpertsParams,
    build=RewardExperts,
    summary="MWU over reward strategies rated by a person (or an oracle), an inner learner on their mix (paper §4.3)",
    colour="#88CCEE",  # cyan (Paul Tol's muted scheme)
    check=check,
    logs=(FEEDBACK, DIAGNOSTICS),
    figures=(FigureSpec("weights", FEEDBACK.file, "strategy weights and ratings", draw_weights),),
    warnings=eta_warnings,
    person=lambda params: params.feedback == "human",
    rate_with=rated_by,
)
