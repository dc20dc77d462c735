# §4.3 reward-strategy experts rated by the simulated person (oracle): the maze's own reward against a strategy that
# pays +1 per step (energy scaled by -1). Rounds of 100 episodes give the learner time to become good while a
# strategy leads, so the ratings move the weight to `task`: above 0.999 at the end in each of these 5 seeds (over
# 10 seeds, 9; with rounds of 50 episodes, 4 of these 5, the fifth oscillating around 1/2).
name: reward-experts
mazes: [mazes/open5.txt]
rewards: {step: -1, goal: 0}
gamma: 1.0
episodes: 2000
max_steps: 100
seeds: 5
eval_every: 50
methods:
  reward-experts:
    eta: 0.2
    strategies: {task: 1, energy: -1}
    feedback_every: 100
    feedback: oracle
    learner: q-learning
    learner_params: {alpha: 0.5, epsilon: 0.1}
