# The README's main job: the paper's MWU methods beside Q-learning and actor-critic on the 10x10 corridor maze,
# five seeds, measured exactly. Every move costs 1 and the move into the goal 0: the best return, -21, is 22 moves.
name: quickstart
mazes: [mazes/maze10.txt]
dynamics: {slip: 0.0}
rewards: {step: -1, goal: 0}
gamma: 1.0
episodes: 300
max_steps: 200
seeds: 5
seed: 0
eval_every: 10
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  actor-critic: {alpha_actor: 0.1, alpha_critic: 0.2}
  policy-experts: {update: exp, signal: immediate}       # the paper's §4.1 loss (immediate reward)
  policy-experts@q-star: {update: exp, signal: q-star}   # the same MWU with the optimal Q as its signal
  grid-experts: {eta: 0.1, n: 5}
  reward-experts: {strategies: {task: 1, progress: 1}, feedback_every: 10, learner_params: {alpha: 0.5}}
