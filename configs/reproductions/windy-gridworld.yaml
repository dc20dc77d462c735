# Sutton & Barto (2nd ed.), Example 6.5: the windy gridworld (7x10, wind 0 0 0 1 1 1 2 2 1 0 pushing up from the
# column a move starts in), -1 per step, Sarsa with epsilon 0.1 and alpha 0.5 (Q starts at 0). The book's figure
# plots episodes completed against time steps for one run: about 170 episodes by step 8,000, and an optimal
# episode of 15 steps. The claims below compare the episodes completed by step 8,000 over 100 runs (a run of the
# book's is one draw, so the rule is 3 standard deviations of one seed). How a move meets the border under wind is
# left open by the book: mwurl's default (dynamics.wind_border: bump) moves first, bumping at the border, then
# pushes; `clip` (one displacement, clipped) is the other common reading. With four moves both give the optimum 15.
# Sarsa's greedy policy at the end still loops in some runs (they never reach the goal within 10,000 steps, which
# is why the mean deployed value is far below -15): the summary's `no goal` column gives their share.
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
claims:
  - what: "Sarsa: episodes completed by time step 8,000"
    source: "Sutton & Barto (2018), Example 6.5, its figure (one run; read to 5 episodes)"
    method: sarsa
    measure: episodes_within
    steps: 8000
    published: 170
    tolerance: {sd: 3, read: 5}
  - what: "an optimal episode takes 15 steps (exact optimum, -1 a step)"
    source: "Sutton & Barto (2018), Example 6.5"
    method: sarsa
    measure: value
    of: optimal
    published: -15
    tolerance: {exact: 0}
