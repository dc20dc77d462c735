# §2.4 one-step actor-critic (Sutton & Barto §13.5) on the Dyna maze of Example 8.1.
name: actor-critic
mazes: [mazes/dyna-maze.txt]
rewards: {step: -1, goal: 0}
gamma: 1.0
episodes: 500
max_steps: 200
seeds: 5
eval_every: 10
methods:
  actor-critic:
    alpha_actor: 0.1
    alpha_critic: 0.2
    critic: v
