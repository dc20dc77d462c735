# §4.2 grid-based experts on the 5x5 room: one expert per (state, action), losses from 5-step reward windows.
name: grid-experts
mazes: [mazes/open5.txt]
rewards: {step: -1, goal: 0}
gamma: 1.0
episodes: 500
max_steps: 100
seeds: 5
eval_every: 10
methods:
  grid-experts:
    eta: 0.1
    n: 5
    update: linear
