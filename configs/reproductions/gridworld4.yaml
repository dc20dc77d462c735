# Sutton & Barto (2nd ed.), Example 4.1 and Figure 4.1: the 4x4 gridworld, two terminal corners, -1 per move, no
# discount. The values of the uniform random policy (the figure's k = infinity column: 0 -14 -20 -22 / -14 -18 -20
# -20 / -20 -20 -18 -14 / -22 -20 -14 0) are drawn by
#   mwurl show mazes/gridworld4.txt --values --policy random --config configs/reproductions/gridworld4.yaml
# and the greedy policy of those values is optimal (every move toward the nearer corner). The methods learn it.
name: gridworld4
mazes: [../../mazes/gridworld4.txt]
rewards: {step: -1, goal: -1}
gamma: 1.0
episodes: 200
max_steps: 1000
seeds: 10
eval_every: 10
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  policy-experts: {update: exp, signal: q-star, eta: 0.4, n: 10}
claims:
  - what: "v_pi of the uniform random policy at the start cell (1, 2)"
    source: "Sutton & Barto (2018), Figure 4.1, k = infinity (whole numbers)"
    method: q-learning
    measure: value
    of: uniform
    published: -14
    tolerance: {exact: 0.5}
