# Q-learning on Gymnasium's slippery FrozenLake 8x8: reward 1 for the goal, 0 otherwise, no discount.
name: q-learning
mazes: [mazes/frozenlake8.txt]
dynamics:
  slip: 2/3     # FrozenLake's ice: the intended move and each perpendicular one with probability 1/3
rewards: {step: 0, goal: 1, hole: 0}
gamma: 1.0
episodes: 5000
max_steps: 200
seeds: 4
eval_every: 100
methods:
  q-learning:
    alpha: 0.1
    epsilon: 1.0
    epsilon_final: 0.05
    epsilon_decay: 4000
    q_init: 0.0
