# Sutton & Barto Example 6.6: -1 per step, -100 and back to the start for stepping into the cliff. Q-learning
# against Sarsa and Expected Sarsa as in the book's Figure 6.4 (alpha 0.5, epsilon 0.1): while exploring,
# Q-learning walks the edge and falls in (online return about -50), the on-policy methods keep away from it
# (about -25 for Sarsa).
name: cliff
mazes: [mazes/cliff.txt]
dynamics: {slip: 0, cliff: teleport}
rewards: {step: -1, goal: -1, cliff: -100}
gamma: 1.0
episodes: 500
max_steps: 200
seeds: 5
eval_every: 10
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  sarsa: {alpha: 0.5, epsilon: 0.1}
  expected-sarsa: {alpha: 0.5, epsilon: 0.1}
