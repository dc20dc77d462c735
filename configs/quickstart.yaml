# The README's main job: Q-learning on the 10x10 corridor maze, five seeds, measured exactly.
name: quickstart
mazes: [mazes/maze10.txt]
dynamics:
  slip: 0.0
rewards:
  step: -1      # every move costs 1, so the return is minus the number of steps taken
  goal: 0
gamma: 1.0
episodes: 300
max_steps: 200
seeds: 5
seed: 0
eval_every: 10
methods:
  q-learning:
    alpha: 0.5
    epsilon: 0.1
