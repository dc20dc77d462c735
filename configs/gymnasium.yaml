# Every method on Gymnasium's tabular environments, read exactly from their transition tables
# (pip install 'mwurl[gym]'; docs/gymnasium.md). max_steps is their registered time limit, 200.
name: gymnasium
mazes: [gym:FrozenLake8x8-v1, gym:CliffWalking-v1, gym:Taxi-v4]
gamma: 1.0
episodes: 2000
seeds: 5
eval_every: 100
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  sarsa: {alpha: 0.5, epsilon: 0.1}
  expected-sarsa: {alpha: 0.5, epsilon: 0.1}
  actor-critic: {}
  policy-experts: {update: exp}
  grid-experts: {}
  reward-experts: {}
