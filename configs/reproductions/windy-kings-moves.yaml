# Sutton & Barto (2nd ed.), Exercises 6.9 and 6.10 on the windy gridworld of Example 6.5: the king's moves (eight
# moves; an optimal episode takes 7 steps, against 15 with four), with a ninth move that stays (still 7: staying
# never helps here), and stochastic wind (in a windy column the push is the wind, one more or one less, each with
# probability 1/3). The book leaves open how a move and the wind meet the border. With stochastic wind and king's
# moves the two readings differ: mwurl's default (dynamics.wind_border: bump: move, bump, then push) gives an optimal
# expected episode of 11.8198 steps, one displacement clipped at the border (wind_border: clip) 10.9646; with four
# moves both give 20.6283 (docs/reproductions.md). Sarsa as in Example 6.5.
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
claims:
  - what: "an optimal episode with king's moves takes 7 steps (exact optimum, -1 a step)"
    source: "Sutton & Barto (2018), Exercise 6.9 (the answer: the book gives no number)"
    method: sarsa
    measure: value
    of: optimal
    published: -7
    tolerance: {exact: 0}
