# A suite: the quickstart's six methods on 50 perfect 11x11 mazes (each a uniform spanning tree of its cells, made
# from seed 0 by Wilson's algorithm: one path between any two cells), 10 seeds each, 3,000 runs. mwurl compare
# aggregates them across the mazes on exact normalized scores, as rliable does; --per-maze adds each maze's own.
name: suite-perfect-11x11
mazes:
  - {family: perfect, size: 11x11, count: 50, seed: 0}
dynamics: {slip: 0.0}
rewards: {step: -1, goal: 0}
gamma: 1.0
episodes: 300
max_steps: 200
seeds: 10
seed: 0
eval_every: 10
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  actor-critic: {alpha_actor: 0.1, alpha_critic: 0.2}
  policy-experts: {update: exp, signal: immediate}       # the paper's §4.1 loss (immediate reward)
  policy-experts@q-star: {update: exp, signal: q-star}   # the same MWU with the optimal Q as its signal
  grid-experts: {eta: 0.1, n: 5}
  reward-experts: {strategies: {task: 1, progress: 1}, feedback_every: 10, learner_params: {alpha: 0.5}}
