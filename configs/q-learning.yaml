# Q-learning on Gymnasium's slippery FrozenLake 8x8: reward 1 for the goal, 0 otherwise. With gamma = 1 and no
# cost per step every action that does not fall in a hole is optimal in the long run, so a greedy policy need not
# head for the goal (over 30000 episodes every seed ends at success 0.38); gamma 0.99 makes the goal worth reaching
# soon. Every seed's greedy policy then reaches the goal within 200 steps with probability above 0.75 (the best
# policy: 0.913). `value` and `optimal` are discounted returns; `success` is the probability of reaching the goal.
name: q-learning
mazes: [mazes/frozenlake8.txt]
dynamics:
  slip: 2/3     # FrozenLake's ice: the intended move and each perpendicular one with probability 1/3
rewards: {step: 0, goal: 1, hole: 0}
gamma: 0.99
episodes: 30000
max_steps: 200
seeds: 4
eval_every: 500
methods:
  q-learning:
    alpha: 0.1
    epsilon: 1.0
    epsilon_final: 0.05
    epsilon_decay: 24000
    q_init: 0.0
