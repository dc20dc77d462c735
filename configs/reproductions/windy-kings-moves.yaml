# Sutton & Barto (2nd ed.), Exercises 6.9 and 6.10 on the windy gridworld of Example 6.5: the king's moves (eight
# moves; optimal episode 7 steps, against 15 with four), with a ninth move that stays (still 7: staying never
# helps here), and stochastic wind (in a windy column the push is the wind, one more or one less, each with
# probability 1/3; the optimal expected episode takes 11.82 steps with king's moves). Sarsa as in Example 6.5.
# `mwurl show mazes/windy.txt --values --config configs/reproductions/windy-kings-moves.yaml` draws the optimum.
name: windy-kings-moves
mazes: [../../mazes/windy.txt]
dynamics: {wind: [0, 0, 0, 1, 1, 1, 2, 2, 1, 0], moves: king}
rewards: {step: -1, goal: -1}
gamma: 1.0
episodes: 300
max_steps: 10000
seeds: 20
eval_every: 25
methods:
  sarsa: {alpha: 0.5, epsilon: 0.1}
