"""`mwurl show`: a maze drawn on the terminal, with its exact optimal values and a greedy policy on request."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def show_maze(maze: str, values: bool = False, config: Path | None = None, policy: str = "optimal") -> None:
    """Draw MAZE; with `values` also its exact values under `policy` (optimal, or the uniform random one) and the
    greedy policy of those values. A gym: environment is drawn from its map where it has one (FrozenLake,
    CliffWalking), else listed state by state (Taxi)."""
    import numpy as np
    from rich.console import Console

    from mwurl_cli.config.load import load_config
    from mwurl_cli.face.render import VALUE_WIDTH, render_maze, render_policy, render_table, render_values
    from mwurl_cli.model.gym_import import is_gym, load_gym, parse_source, time_limit
    from mwurl_cli.model.maze import load_maze
    from mwurl_cli.model.mdp import (
        Dynamics,
        Rewards,
        build_mdp,
        evaluate_policy,
        optimal_values,
        uniform_policy,
    )

    console = Console()
    cfg = load_config(config) if config else None
    if is_gym(maze):
        source = parse_source(maze, "mwurl show")
        mdp = load_gym(source)
        default_horizon = time_limit(source, "mwurl show") or 200
    else:
        mdp = build_mdp(load_maze(maze), cfg.dynamics if cfg else Dynamics(), cfg.rewards if cfg else Rewards())
        default_horizon = 200
    starts = f"start {mdp.label(mdp.start)}" if len(mdp.start_states) == 1 else f"{len(mdp.start_states)} starts"
    facts = f"{mdp.n_states} states, {mdp.n_actions} actions ({', '.join(mdp.actions)}), {starts}"
    if mdp.maze is not None:
        facts = f"{mdp.maze.height}x{mdp.maze.width}, {facts}"
    if not values:
        if mdp.maze is not None:
            console.print(render_maze(mdp.maze))
        else:
            console.print(render_table(mdp, np.zeros(mdp.n_states), np.ones((mdp.n_states, mdp.n_actions))))
        console.print(f"{mdp.name}: {facts}")
        return
    gamma, horizon = (cfg.gamma, cfg.max_steps) if cfg else (1.0, default_horizon)
    if policy == "random":
        v = evaluate_policy(mdp, uniform_policy(mdp), gamma, horizon, success=False).values
        q = np.einsum("saj,saj->sa", mdp.prob, mdp.reward + gamma * v[mdp.next_state])
    else:
        v, q = optimal_values(mdp, gamma, horizon)
    console.print(render_policy(mdp, v, tied_policy(q)))
    if mdp.maze is not None and VALUE_WIDTH * mdp.maze.width <= console.width:
        console.print(render_values(mdp, v, VALUE_WIDTH))
    console.print(f"{mdp.name}: {facts}")
    whose = "the uniform random policy's value" if policy == "random" else "optimal value"
    console.print(
        f"{whose} from the start {mdp.from_start(v):.6g} (gamma {gamma:g}, horizon {horizon}); "
        "arrows: the greedy action of those values, + where several tie; red = low value, green = high"
    )


def tied_policy(q: Any) -> Any:
    """The greedy policy of Q (S, A) with every action within rounding of the best (1e-9 of its size) sharing it:
    actions that tie exactly in the model may differ in their last bits after a long sum, and each is marked."""
    import numpy as np

    top = q.max(axis=1, keepdims=True)
    near = q >= top - 1e-9 * np.maximum(1.0, np.abs(top))
    return near / near.sum(axis=1, keepdims=True)
