# Sutton & Barto (2nd ed.), Figure 6.3: the cliff walk's online return against the step size alpha (0.1 to 1.0)
# for Sarsa, Expected Sarsa and Q-learning, epsilon 0.1. Interim: the mean over the first 100 episodes; asymptotic:
# the mean over the rest (the book averages 100,000 episodes over 10 runs; here 900 episodes over 100 runs each).
# The text gives no numbers; the claims below are its statements, checked at every alpha: Expected Sarsa above
# Sarsa by more than 3 standard errors of the difference, interim and asymptotic, Expected Sarsa as good at alpha 1
# as at 0.5 in the long run, and Sarsa good in the long run only at small alpha. The runs are as many as the
# closest of these needs: at alpha 0.1 the interim difference is about 4 with a seed's standard deviation about 9,
# so 3 standard errors fall below it from about 40 runs on average; 20 and 40 runs were too few (+2.91 against
# 6.29, +3.79 against 4.43), 100 hold it with room (+4.82 against 2.66).
name: cliff-alpha
mazes: [../../mazes/cliff.txt]
dynamics: {cliff: teleport}
rewards: {step: -1, goal: -1, cliff: -100}
gamma: 1.0
episodes: 1000
max_steps: 1000
seeds: 100
eval_every: 100
methods:
  sarsa: {epsilon: 0.1}
  expected-sarsa: {epsilon: 0.1}
  q-learning: {epsilon: 0.1}
sweep:
  method: grid
  params:
    methods.sarsa.alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    methods.expected-sarsa.alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    methods.q-learning.alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
claims:
  - what: "interim (episodes 0-100), alpha {alpha}: Expected Sarsa above Sarsa"
    each: {alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]}
    source: "Sutton & Barto (2018), §6.6 and Figure 6.3"
    method: expected-sarsa
    at: {alpha: "{alpha}"}
    measure: online_return
    episodes: [0, 100]
    than: {method: sarsa, at: {alpha: "{alpha}"}}
  - what: "asymptotic (episodes 100-1,000), alpha {alpha}: Expected Sarsa above Sarsa"
    each: {alpha: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]}
    source: "Sutton & Barto (2018), §6.6 and Figure 6.3"
    method: expected-sarsa
    at: {alpha: "{alpha}"}
    measure: online_return
    episodes: [100, 1000]
    than: {method: sarsa, at: {alpha: "{alpha}"}}
  - what: "asymptotic: Expected Sarsa at alpha 1 as good as at alpha 0.5"
    source: "Sutton & Barto (2018), §6.6 (alpha = 1 without loss of asymptotic performance)"
    method: expected-sarsa
    at: {alpha: 1.0}
    measure: online_return
    episodes: [100, 1000]
    than: {method: expected-sarsa, at: {alpha: 0.5}}
    holds: same
  - what: "asymptotic: Sarsa at alpha 0.1 above Sarsa at alpha 1"
    source: "Sutton & Barto (2018), §6.6 (Sarsa performs well in the long run only at small alpha)"
    method: sarsa
    at: {alpha: 0.1}
    measure: online_return
    episodes: [100, 1000]
    than: {method: sarsa, at: {alpha: 1.0}}
