# Sutton & Barto (2nd ed.), Example 6.5: the windy gridworld (7x10, wind 0 0 0 1 1 1 2 2 1 0 pushing up from the
# column a move starts in), -1 per step, Sarsa with epsilon 0.1 and alpha 0.5 (Q starts at 0). The book's figure
# plots episodes completed against time steps for one run: about 170 episodes by step 8,000, and an optimal
# episode of 15 steps. docs/reproductions.md compares the episodes completed by step 8,000 over 100 runs.
name: windy-gridworld
mazes: [../../mazes/windy.txt]
dynamics: {wind: [0, 0, 0, 1, 1, 1, 2, 2, 1, 0]}
rewards: {step: -1, goal: -1}
gamma: 1.0
episodes: 250
max_steps: 10000
seeds: 100
eval_every: 25
methods:
  sarsa: {alpha: 0.5, epsilon: 0.1}
