# Sutton & Barto (2nd ed.), Example 6.6 and Figure 6.4: the cliff walk, -1 per step, -100 and back to the start
# for stepping into the cliff, epsilon-greedy (0.1) with alpha 0.5, 100 runs as in the book. The figure's measure
# is the online return (the sum of rewards during an episode, while exploring): Q-learning learns the optimal path
# along the edge and falls in while exploring (about -50), Sarsa the safer path (about -25). Expected Sarsa beside
# them (Figure 6.3's). docs/reproductions.md compares the mean over episodes 100-500 with the book.
name: cliff-walking
mazes: [../../mazes/cliff.txt]
dynamics: {cliff: teleport}
rewards: {step: -1, goal: -1, cliff: -100}
gamma: 1.0
episodes: 500
max_steps: 1000
seeds: 100
eval_every: 50
methods:
  q-learning: {alpha: 0.5, epsilon: 0.1}
  sarsa: {alpha: 0.5, epsilon: 0.1}
  expected-sarsa: {alpha: 0.5, epsilon: 0.1}
claims:
  - what: "Q-learning: online return, episodes 100-500"
    source: "Sutton & Barto (2018), Figure 6.4 (read off the figure, grid lines 25 apart)"
    method: q-learning
    measure: online_return
    episodes: [100, 500]
    published: -50
    tolerance: {se: 3, read: 2.5}
  - what: "Sarsa: online return, episodes 100-500"
    source: "Sutton & Barto (2018), Figure 6.4 (read off the figure, grid lines 25 apart)"
    method: sarsa
    measure: online_return
    episodes: [100, 500]
    published: -25
    tolerance: {se: 3, read: 2.5}
  - what: "Expected Sarsa's online return above Sarsa's, episodes 100-500"
    source: "Sutton & Barto (2018), §6.6 and Figure 6.3 (alpha 0.5)"
    method: expected-sarsa
    measure: online_return
    episodes: [100, 500]
    than: {method: sarsa}
    tolerance: {se: 3}
  - what: "Q-learning learns the optimal path along the edge (exact value, -1 a step)"
    source: "Sutton & Barto (2018), Example 6.6: 13 steps"
    method: q-learning
    measure: value
    published: -13
    tolerance: {exact: 0.5}
