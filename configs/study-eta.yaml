# A parameter study (docs/study.md): how sensitive are the paper's MWU methods to eta, and grid experts to their
# window n, on two mazes, against Q-learning tuned over alpha the same way. Every method is tuned on seeds 0-4 by
# the mean of its exact values over the evaluation points (auc); its best point is rerun on seeds 5-9, and the final comparison (the table
# mwurl prints, summary.csv) uses those test runs alone. mwurl compare draws sensitivity curves (exact value at the
# end and over the first 10% of training, against each parameter) and grid experts' eta x n heatmap.
name: study-eta
mazes: [mazes/open5.txt, mazes/tiny.txt]
rewards: {step: -1, goal: 0, hole: -10}
gamma: 1.0
episodes: 300
max_steps: 50
seeds: 5
eval_every: 10
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  policy-experts: {eta: 0.1, n: 10, update: exp, signal: q-star}
  grid-experts: {eta: 0.1, n: 5}
  reward-experts: {eta: 0.2, strategies: {task: 1, progress: 1}, feedback_every: 20}
sweep:
  method: grid
  params:
    methods.q-learning.alpha: [0.05, 0.1, 0.3, 0.5, 0.9]
    methods.policy-experts.eta: [0.01, 0.03, 0.1, 0.3, 0.9]
    methods.grid-experts.eta: [0.01, 0.03, 0.1, 0.3, 0.5]
    methods.grid-experts.n: [1, 5, 20]
    methods.reward-experts.eta: [0.01, 0.03, 0.1, 0.3, 0.5]
  select: {metric: auc, test_seeds: 5}
