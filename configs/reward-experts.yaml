# §4.3 reward-strategy experts rated by the simulated person (oracle): the maze's own reward against a strategy that
# pays +1 per step (energy scaled by -1). The rating should move the weight to `task`.
name: reward-experts
mazes: [mazes/open5.txt]
rewards: {step: -1, goal: 0}
gamma: 1.0
episodes: 1000
max_steps: 100
seeds: 5
eval_every: 50
methods:
  reward-experts:
    eta: 0.2
    strategies: {task: 1, energy: -1}
    feedback_every: 50
    feedback: oracle
    learner: q-learning
    learner_params: {alpha: 0.5, epsilon: 0.1}
