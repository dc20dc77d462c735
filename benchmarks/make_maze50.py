"""Write mazes/maze50.txt: a 50x50 maze with corridors, dead ends and some loops (seeded, so it is reproducible)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def make_maze(cells: int = 25, loops: float = 0.08, seed: int = 50) -> list[str]:
    """A depth-first-search maze on cells x cells rooms (a 2 cells - 1 grid), opened to 2 cells by 2 cells."""
    rng = np.random.default_rng(seed)
    n = 2 * cells - 1
    grid = np.full((n, n), "#")
    seen = np.zeros((cells, cells), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True
    grid[0, 0] = "."
    while stack:
        r, c = stack[-1]
        options = [
            (r + dr, c + dc)
            for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
            if 0 <= r + dr < cells and 0 <= c + dc < cells and not seen[r + dr, c + dc]
        ]
        if not options:
            stack.pop()
            continue
        nr, nc = options[rng.integers(len(options))]
        seen[nr, nc] = True
        grid[2 * nr, 2 * nc] = "."
        grid[r + nr, c + nc] = "."
        stack.append((nr, nc))
    walls = [(r, c) for r in range(n) for c in range(n) if grid[r, c] == "#" and (r % 2) != (c % 2)]
    for i in rng.choice(len(walls), size=int(loops * len(walls)), replace=False):
        grid[walls[i]] = "."
    full = np.full((n + 1, n + 1), ".")
    full[:n, :n] = grid
    full[0, 0], full[n, n] = "S", "G"
    return ["".join(row) for row in full]


if __name__ == "__main__":
    path = Path(__file__).resolve().parent.parent / "mazes" / "maze50.txt"
    path.write_text("\n".join(make_maze()) + "\n")
    print(f"wrote {path}")
