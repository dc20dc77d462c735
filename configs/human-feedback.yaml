# §4.3 with a person in the loop: you rate the agent after every round of 5 episodes on the cliff walk.
# Start it with `mwurl run configs/human-feedback.yaml`; q or Ctrl-D saves it, `mwurl resume FOLDER` goes on.
name: human-feedback
mazes: [mazes/cliff.txt]
dynamics: {cliff: teleport}
rewards: {step: -1, goal: -1, cliff: -100}
gamma: 1.0
episodes: 100
max_steps: 100
seeds: 1
eval_every: 5
methods:
  reward-experts:
    eta: 0.2
    strategies: {task: 1, progress: 1, safety: 1}
    feedback_every: 5
    feedback: human
    learner: q-learning
    learner_params: {alpha: 0.5, epsilon: 0.1}
