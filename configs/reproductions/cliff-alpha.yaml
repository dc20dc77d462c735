# Sutton & Barto (2nd ed.), Figure 6.3: the cliff walk's online return against the step size alpha (0.1 to 1.0)
# for Sarsa, Expected Sarsa and Q-learning, epsilon 0.1. Interim: the mean over the first 100 episodes; asymptotic:
# the mean over the rest (the book averages 100,000 episodes over 10 runs; here 900 episodes over 20 runs each,
# enough to separate the methods by many standard errors). docs/reproductions.md has the numbers.
name: cliff-alpha
mazes: [../../mazes/cliff.txt]
dynamics: {cliff: teleport}
rewards: {step: -1, goal: -1, cliff: -100}
gamma: 1.0
episodes: 1000
max_steps: 1000
seeds: 20
eval_every: 100
methods:
  sarsa: {epsilon: 0.1}
  expected-sarsa: {epsilon: 0.1}
  q-learning: {epsilon: 0.1}
sweep:
  method: grid
  params:
    methods.sarsa.alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    methods.expected-sarsa.alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    methods.q-learning.alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
