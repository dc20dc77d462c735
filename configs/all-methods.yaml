# Every method that learns from episodes (seven of the eight) on the same mazes and seeds, into one results
# folder. The eighth, mirror-descent, plans from the exact Q: configs/reproductions/mirror-descent.yaml.
name: all-methods
mazes: [mazes/tiny.txt, mazes/open5.txt]
rewards: {step: -1, goal: 0, hole: -10}
gamma: 1.0
episodes: 300
max_steps: 50
seeds: 3
eval_every: 10
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  sarsa: {alpha: 0.5, epsilon: 0.1}
  expected-sarsa: {alpha: 0.5, epsilon: 0.1}
  actor-critic: {alpha_actor: 0.1, alpha_critic: 0.2}
  policy-experts: {eta: 0.1, n: 10, update: exp, signal: q-star}
  grid-experts: {eta: 0.1, n: 5}
  reward-experts: {eta: 0.2, strategies: {task: 1, progress: 1}, feedback_every: 20}
