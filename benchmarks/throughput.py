"""mwurl's speed, side by side with the loops a user would otherwise write.

    pip install '.[bench]' && python benchmarks/throughput.py [--quick] [--json FILE]

For every method: environment steps per second on one seed and one core (median and spread over repeats, after
compilation), on FrozenLake 8x8 (slippery) and on the 50x50 maze, with its ratio to the Gymnasium tutorial loop
(FrozenLake-v1) and to a plain-Python loop run in this same process on the same maze; compile and cached-load
times; enumerated policy-experts' rounds per second at 4^10 policies; seeds per second of `mwurl run` with --jobs 1
and 2, for short and long seeds; the time of one exact evaluation on the 50x50 maze (horizon 1000); the time of
`mwurl --help` and of a cached `mwurl run`; and the peak memory of policy-experts at the max_experts cap. Nothing
here is a test: it prints figures. About 8 minutes; --quick takes about one.

    python benchmarks/throughput.py --baseline DIR [--rounds 10]

compares every kernel's steps/s with another checkout's (a git worktree of an earlier commit) instead: one process
per checkout, each measurement in one taken right after the same one in the other (the order swapped every round),
and the median of the paired ratios. On a shared machine whose speed drifts by half within minutes, two full runs
one after the other cannot tell 5% apart; pairs seconds apart can.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from mwurl_cli.methods import REGISTRY, Setting  # noqa: E402
from mwurl_cli.model.maze import load_maze  # noqa: E402
from mwurl_cli.model.mdp import Dynamics, Rewards, build_mdp, evaluate_policy, uniform_policy  # noqa: E402

#: The reference setting of the issue: tabular Q-learning on slippery FrozenLake 8x8, alpha 0.1, gamma 0.99,
#: epsilon 0.1, 100-step limit. Every method runs with its defaults otherwise.
ALPHA, GAMMA, EPSILON, LIMIT = 0.1, 0.99, 0.1, 100
#: reward-experts rates every 10 episodes (its default). Its own row replays the ratings its simulated person gave
#: in the same run (the same rounds, weights and episodes): the method and its inner learner without the rater, as
#: with a person, whose time is not the method's. The @oracle row includes the simulated person, who evaluates the
#: learner's policy exactly once per round.
PARAMS = {
    "q-learning": {"alpha": ALPHA, "epsilon": EPSILON},
    "sarsa": {"alpha": ALPHA, "epsilon": EPSILON},
    "expected-sarsa": {"alpha": ALPHA, "epsilon": EPSILON},
    "actor-critic": {},
    "grid-experts": {},
    "policy-experts": {"update": "exp", "form": "factored"},
    "reward-experts": {"feedback": "replay"},
    "reward-experts@oracle": {},
}


def mazes() -> dict[str, tuple]:
    """(model, gamma, max_steps) of the two benchmark mazes."""
    lake = build_mdp(
        load_maze(ROOT / "mazes" / "frozenlake8.txt"), Dynamics(slip=2 / 3), Rewards(step=0, goal=1, hole=0)
    )
    big = build_mdp(load_maze(ROOT / "mazes" / "maze50.txt"), Dynamics(slip=0.1), Rewards(step=-1, goal=0))
    return {"frozenlake8": (lake, GAMMA, LIMIT), "maze50": (big, GAMMA, 1000)}


def repeat(fn, repeats: int) -> tuple[float, float, float]:
    """Median, min and max of `repeats` measurements of fn() (each returns a rate)."""
    rates = [fn() for _ in range(repeats)]
    return statistics.median(rates), min(rates), max(rates)


def gym_tutorial_loop(episodes: int, seed: int = 0) -> float:
    """Steps/s of the Gymnasium tutorial's Q-learning loop on FrozenLake-v1 8x8 (slippery, 100-step limit)."""
    import gymnasium as gym

    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=True, max_episode_steps=LIMIT)
    q = np.zeros((env.observation_space.n, env.action_space.n))
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    steps = 0
    start = time.perf_counter()
    for episode in range(episodes):
        state, _ = env.reset(seed=seed + episode)
        done = False
        while not done:
            action = env.action_space.sample() if rng.random() < EPSILON else int(np.argmax(q[state]))
            new_state, reward, terminated, truncated, _ = env.step(action)
            q[state, action] += ALPHA * (reward + GAMMA * np.max(q[new_state]) * (not terminated) - q[state, action])
            state, done = new_state, terminated or truncated
            steps += 1
    return steps / (time.perf_counter() - start)


def plain_python_loop(mdp, gamma: float, max_steps: int, episodes: int, seed: int = 0) -> float:
    """Steps/s of Q-learning written the way a user would in plain Python, on mwurl's model of the same maze."""
    nxt, prob, rew = mdp.next_state.tolist(), mdp.prob.tolist(), mdp.reward.tolist()
    term = mdp.terminal.tolist()
    q = [[0.0] * 4 for _ in range(mdp.n_states)]
    rng = random.Random(seed)
    steps = 0
    start = time.perf_counter()
    for _ in range(episodes):
        s = mdp.start
        for _ in range(max_steps):
            if rng.random() < EPSILON:
                a = rng.randrange(4)
            else:
                best = max(q[s])
                a = rng.choice([i for i in range(4) if q[s][i] == best])
            j = rng.choices(range(3), weights=prob[s][a])[0]
            s2, r = nxt[s][a][j], rew[s][a][j]
            target = r if term[s2] else r + gamma * max(q[s2])
            q[s][a] += ALPHA * (target - q[s][a])
            s = s2
            steps += 1
            if term[s]:
                break
    return steps / (time.perf_counter() - start)


def build(name: str, mdp, setting: Setting, seed: int, **extra):
    spec = REGISTRY[name.partition("@")[0]]
    return spec.build(mdp, spec.params(**{**PARAMS[name], **extra}), setting, np.random.SeedSequence([seed, 0]))


@functools.lru_cache
def recorded_ratings(mdp, setting: Setting, episodes: int, seed: int) -> str:
    """The ratings reward-experts' simulated person gives in a run of `episodes` episodes, one per line."""
    method = build("reward-experts@oracle", mdp, setting, seed)
    method.run_episodes(0, episodes)
    rows = method.drain_logs()["feedback.csv"]
    return "".join(f"{row[2]!r}\n" for row in rows if row[3] == rows[0][3])  # one row per strategy and round


def method_rate(name: str, mdp, gamma: float, max_steps: int, episodes: int, seed: int = 0) -> float:
    """Steps/s of one method's run_episodes (its compiled kernel and its per-round work), after a warm-up."""
    setting = Setting(gamma, max_steps, 10 * episodes)
    if PARAMS[name].get("feedback") == "replay":
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "ratings.txt"
            path.write_text(recorded_ratings(mdp, setting, 5 + episodes, seed))
            method = build(name, mdp, setting, seed, replay_file=str(path))  # reads the file now
    else:
        method = build(name, mdp, setting, seed)
    method.run_episodes(0, 5)
    start = time.perf_counter()
    out = method.run_episodes(5, episodes)
    return float(out["steps"].sum()) / (time.perf_counter() - start)


def episodes_for(name: str, limit: int, scale: float) -> int:
    """Episodes of one measurement: 20,001 on FrozenLake, 401 on the 50x50 maze (a quarter for policy-experts)."""
    episodes = int((20000 if limit == LIMIT else 400) * scale) + 1
    if name == "policy-experts" and limit != LIMIT:
        episodes = max(episodes // 4, 2)
    return episodes


#: A measuring process for one checkout: its own package and its own copy of this file, one rate per request.
WORKER = """
import json, sys
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/benchmarks"]
import throughput as T
models = T.mazes()
for line in sys.stdin:
    maze, name, episodes = json.loads(line)
    mdp, gamma, limit = models[maze]
    print(json.dumps(T.method_rate(name, mdp, gamma, limit, episodes)), flush=True)
"""


def side_by_side(baseline: Path, rounds: int, scale: float) -> None:
    """Every kernel's steps/s here and in `baseline`, in pairs of measurements seconds apart."""
    workers = {
        tree: subprocess.Popen(
            [sys.executable, "-c", WORKER, str(tree)],
            cwd=tree,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for tree in (ROOT, baseline.resolve())
    }
    order = list(workers)
    keys = [(maze, name) for maze, (_, _, limit) in mazes().items() for name in PARAMS]
    rates: dict[tuple, dict[Path, list[float]]] = {key: {tree: [] for tree in order} for key in keys}
    try:
        for r in range(rounds + 1):  # round 0 compiles or loads every kernel in both and is not counted
            for maze, name in keys:
                limit = LIMIT if maze == "frozenlake8" else 1000
                for tree in order if r % 2 else order[::-1]:
                    episodes = episodes_for(name, limit, scale) if r else 5
                    workers[tree].stdin.write(json.dumps([maze, name, episodes]) + "\n")
                    workers[tree].stdin.flush()
                    rate = json.loads(workers[tree].stdout.readline())
                    if r:
                        rates[(maze, name)][tree].append(rate)
    finally:
        for worker in workers.values():
            worker.kill()
    print(f"{rounds} rounds, each measurement here right after or before the same one in {baseline}")
    print(f"{'':23s}{'maze':13s}{'here M/s':>10s}{'baseline':>10s}{'here/baseline (median of pairs, quartiles)':>46s}")
    for maze, name in keys:
        here, there = (rates[(maze, name)][tree] for tree in order)
        ratios = sorted(a / b for a, b in zip(here, there, strict=True))
        q1, _, q3 = statistics.quantiles(ratios, n=4)
        print(
            f"{name:23s}{maze:13s}{statistics.median(here) / 1e6:10.3f}{statistics.median(there) / 1e6:10.3f}"
            f"{statistics.median(ratios):>26.3f} ({q1:.2f}-{q3:.2f})"
        )


COMPILE = """
import time, numpy as np
t = time.perf_counter()
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import build_mdp, evaluate_policy, uniform_policy
from mwurl_cli.methods import REGISTRY, Setting
imported = time.perf_counter() - t
mdp = build_mdp(parse_maze("S..\\n.H.\\n..G\\n"))
t = time.perf_counter()
for name, spec in REGISTRY.items():
    spec.build(mdp, spec.params(), Setting(0.9, 20, 20), np.random.SeedSequence([0, 0])).run_episodes(0, 2)
evaluate_policy(mdp, uniform_policy(mdp), 0.9, 5)
print(imported, time.perf_counter() - t)
"""


def compile_times() -> dict[str, float]:
    """Seconds to compile every kernel (an empty cache) and to load them from the cache, each in a fresh process."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = [
            subprocess.run(
                [sys.executable, "-c", COMPILE], env=env, capture_output=True, text=True, check=True, cwd=ROOT
            ).stdout.split()
            for _ in range(2)
        ]
    return {"import_s": float(runs[1][0]), "compile_s": float(runs[0][1]), "cached_load_s": float(runs[1][1])}


ENUMERATED = """
import resource, sys, time, tracemalloc, numpy as np
from mwurl_cli.model.maze import parse_maze
from mwurl_cli.model.mdp import Rewards, build_mdp
from mwurl_cli.methods import Setting
from mwurl_cli.methods.policy_experts import EnumeratedExperts, PolicyExpertsParams
mdp = build_mdp(parse_maze("S....\\n.....\\nG####\\n"), rewards=Rewards(step=-1, goal=0))
tracemalloc.start()
agent = EnumeratedExperts(mdp, PolicyExpertsParams(update=sys.argv[1], form="enumerate", n=10, eta=0.1),
                      Setting(1.0, 200, 1000), np.random.SeedSequence([0, 0]))
agent.run_episodes(0, 1)
start, rounds = time.perf_counter(), agent.rounds
agent.run_episodes(1, int(sys.argv[2]))
rate = (agent.rounds - rounds) / (time.perf_counter() - start)
traced = tracemalloc.get_traced_memory()[1]
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(len(agent.logw), rate, traced / 2**20, peak / 1024)
"""


def enumerated(update: str, episodes: int) -> dict[str, float]:
    """Rounds per second of enumerated policy-experts at 4^10 policies with 10-step rounds, and its peak memory."""
    out = subprocess.run(
        [sys.executable, "-c", ENUMERATED, update, str(episodes)], capture_output=True, text=True, check=True, cwd=ROOT
    ).stdout.split()
    return {
        "experts": int(out[0]),
        "rounds_per_s": float(out[1]),
        "method_peak_mib": float(out[2]),
        "peak_rss_mib": float(out[3]),
    }


def mwurl_command() -> list[str]:
    """The installed `mwurl` next to this Python, else `python -m mwurl_cli`."""
    exe = Path(sys.executable).with_name("mwurl")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "mwurl_cli"]


def jobs_scaling(seeds: int, episodes: int, repeats: int) -> dict[str, float]:
    """Seeds per second of `mwurl run` with --jobs 1 and --jobs 2, as a user runs it (start-up, workers, row writing
    and the final sort included): grid-experts on the 50x50 maze, each seed a few seconds of work. Best of `repeats`
    runs each, alternating, since other load on a shared machine only ever slows a run down."""
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "jobs.yaml"
        config.write_text(f"""name: bench
mazes: [{ROOT / "mazes" / "maze50.txt"}]
dynamics: {{slip: 0.1}}
gamma: 0.99
episodes: {episodes}
max_steps: 1000
seeds: {seeds}
eval_every: {episodes}
methods: {{grid-experts: {{}}}}
""")
        seconds: dict[int, list[float]] = {1: [], 2: []}
        for _ in range(repeats):
            for jobs in seconds:
                start = time.perf_counter()
                subprocess.run(
                    [*mwurl_command(), "run", str(config), "--jobs", str(jobs), "--out", tmp],
                    capture_output=True,
                    check=True,
                    cwd=ROOT,
                )
                seconds[jobs].append(time.perf_counter() - start)
    rates = {f"jobs{jobs}_s": min(times) for jobs, times in seconds.items()}
    rates |= {f"jobs{jobs}_seeds_per_s": seeds / min(times) for jobs, times in seconds.items()}
    rates["speedup"] = rates["jobs2_seeds_per_s"] / rates["jobs1_seeds_per_s"]
    return rates


def command_times(repeats: int) -> dict[str, float]:
    """Median seconds of `mwurl --help` and of a cached `mwurl run` of a small config."""
    cmd = mwurl_command()
    config = ROOT / "configs" / "grid-experts.yaml"

    def timed(args: list[str]) -> float:
        start = time.perf_counter()
        subprocess.run([*cmd, *args], capture_output=True, check=True, cwd=ROOT)
        return time.perf_counter() - start

    with tempfile.TemporaryDirectory() as tmp:
        small = ["run", str(config), "--episodes", "50", "--seeds", "1", "--jobs", "1", "--out", tmp]
        timed(small)  # fill the cache
        return {
            "help_s": statistics.median(timed(["--help"]) for _ in range(repeats)),
            "small_run_s": statistics.median(timed(small) for _ in range(repeats)),
        }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer episodes and repeats (a smoke run)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--baseline", type=Path, help="another checkout: only the kernels, side by side with it")
    parser.add_argument("--rounds", type=int, default=10, help="with --baseline: pairs of each measurement")
    args = parser.parse_args()
    scale, repeats = (0.1, 3) if args.quick else (1.0, 5)
    if args.baseline:
        side_by_side(args.baseline, args.rounds, scale)
        return
    results: dict[str, object] = {"machine": {"cores": os.cpu_count(), "python": sys.version.split()[0]}}
    models = mazes()

    gym_rate = None
    try:
        gym_rate = repeat(lambda: gym_tutorial_loop(int(2000 * scale)), repeats)
    except ImportError:
        print("gymnasium is not installed (pip install '.[bench]'): no Gymnasium column")
    results["gymnasium_tutorial"] = gym_rate
    print(f"{'':23s}{'maze':13s}{'M steps/s (median, min-max)':>32s}{'x Gymnasium':>13s}{'x plain Python':>16s}")
    if gym_rate:
        print(
            f"{'gymnasium loop':23s}{'frozenlake8':13s}{gym_rate[0] / 1e6:12.3f} "
            f"({gym_rate[1] / 1e6:.3f}-{gym_rate[2] / 1e6:.3f})"
        )
    rows = {}
    for maze, (mdp, gamma, limit) in models.items():
        plain = repeat(
            lambda mdp=mdp, gamma=gamma, limit=limit: plain_python_loop(
                mdp, gamma, limit, int(3000 * scale) if limit == LIMIT else int(60 * scale) + 1
            ),
            repeats,
        )
        rows[(maze, "plain python")] = plain
        print(f"{'plain python':23s}{maze:13s}{plain[0] / 1e6:12.3f} ({plain[1] / 1e6:.3f}-{plain[2] / 1e6:.3f})")
        for name in PARAMS:
            episodes = episodes_for(name, limit, scale)
            rate = repeat(
                lambda name=name, mdp=mdp, gamma=gamma, limit=limit, episodes=episodes: method_rate(
                    name, mdp, gamma, limit, episodes
                ),
                repeats,
            )
            rows[(maze, name)] = rate
            vs_gym = f"{rate[0] / gym_rate[0]:13.0f}" if gym_rate and maze == "frozenlake8" else f"{'':>13s}"
            print(
                f"{name:23s}{maze:13s}{rate[0] / 1e6:12.3f} ({rate[1] / 1e6:.3f}-{rate[2] / 1e6:.3f}){vs_gym}"
                f"{rate[0] / plain[0]:16.1f}"
            )
    results["steps_per_s"] = {f"{maze}/{name}": list(v) for (maze, name), v in rows.items()}

    results["compile"] = compile_times()
    print(
        "kernels: compile {compile_s:.1f} s from an empty cache, cached load {cached_load_s:.2f} s "
        "(import {import_s:.2f} s)".format(**results["compile"])
    )
    for update in ("linear", "exp"):
        results[f"enumerated_{update}"] = e = enumerated(update, max(int(20 * scale), 3))
        print(
            f"policy-experts enumerated, {update}: {e['experts']:,} policies, {e['rounds_per_s']:.0f} rounds/s "
            f"(10-step rounds); peak memory of the method {e['method_peak_mib']:.0f} MiB (traced allocations), "
            f"of the whole process {e['peak_rss_mib']:.0f} MiB"
        )
    mdp = models["maze50"][0]
    pi = uniform_policy(mdp)
    evaluate_policy(mdp, pi, GAMMA, 10)
    times = []
    for _ in range(3 * repeats):
        start = time.perf_counter()
        evaluate_policy(mdp, pi, GAMMA, 1000)
        times.append(time.perf_counter() - start)
    results["evaluation_ms"] = [1000 * statistics.median(times), 1000 * min(times), 1000 * max(times)]
    print(
        f"exact evaluation, maze50 ({mdp.n_states} states), horizon 1000: {results['evaluation_ms'][0]:.1f} ms "
        f"(median; {results['evaluation_ms'][1]:.1f}-{results['evaluation_ms'][2]:.1f})"
    )
    # Two run lengths: a run's fixed costs (start-up, workers' imports, the summary) weigh less as its seeds grow.
    for episodes in (30000, 120000):
        results[f"jobs_{episodes}"] = j = jobs_scaling(seeds=4, episodes=max(int(episodes * scale), 20), repeats=2)
        print(
            f"seeds per second of `mwurl run`, 4 seeds of {max(int(episodes * scale), 20)} episodes of grid-experts "
            f"on maze50: --jobs 1 {j['jobs1_seeds_per_s']:.3f}, --jobs 2 {j['jobs2_seeds_per_s']:.3f} "
            f"({j['speedup']:.2f}x; wall {j['jobs1_s']:.1f} s and {j['jobs2_s']:.1f} s)"
        )
    results["commands"] = c = command_times(repeats)
    print(f"mwurl --help {c['help_s']:.3f} s; cached `mwurl run` of a small config {c['small_run_s']:.2f} s")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2, default=list) + "\n")


if __name__ == "__main__":
    main()
