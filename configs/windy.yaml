# Sutton & Barto's windy gridworld (Example 6.5): 7x10, start (3, 0), goal (3, 7), a wind of 0 0 0 1 1 1 2 2 1 0
# pushing up from the column a move starts in, -1 per step until the goal. The shortest episode takes 15 steps
# (optimal return -15). Q-learning with epsilon 0.1 and alpha 0.5 (the book's) finds an optimal greedy policy
# (gap 0) in every seed, and its online return settles near -17 (the epsilon-greedy policy of Q* takes 17.05
# steps on average; the book's figure shows about 17).
name: windy
mazes: [mazes/windy.txt]
dynamics: {wind: [0, 0, 0, 1, 1, 1, 2, 2, 1, 0]}
rewards: {step: -1, goal: -1}
gamma: 1.0
episodes: 300
max_steps: 1000
seeds: 5
eval_every: 10
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  actor-critic: {}
