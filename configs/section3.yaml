# The paper's §3 rules side by side in policy-experts, every deterministic policy an expert: the meta-algorithm
# (Algorithm 2: a policy drawn with probability w_i / W plays a round of n steps, its experts scored by §4.1's
# loss), the Weighted Majority Algorithm (Algorithm 1, play: majority: at every step the action whose experts
# carry the most weight, every wrong expert multiplied by 1 - eta) and Halving (§3.1: a wrong expert's weight
# halved). "Correct" is mwurl's reading (the paper leaves it open in RL): optimal by Q* (signal: q-star), or of the
# highest expected immediate reward (signal: immediate). Two small mazes, so that every policy is enumerated: the
# 2x3 tiny maze (one hole) and a 3x3 room with a hole in the middle. mistakes.csv logs the majority rules'
# mistakes after every episode with the bounds of their theorems (<maze>-<method>-mistakes); experts.csv the
# meta-algorithm's regret against its bound (<maze>-<method>-regret). docs/methods.md says what the figures show.
name: section3
mazes: [mazes/tiny.txt, mazes/hole3.txt]
dynamics: {slip: 0.1}
rewards: {step: -1, goal: 0, hole: -10}
gamma: 1.0
episodes: 100
max_steps: 50
seeds: 5
eval_every: 5
methods:
  policy-experts@meta-q-star: {play: sample, update: linear, signal: q-star, eta: 0.1, n: 10}
  policy-experts@majority-q-star: {play: majority, update: linear, signal: q-star, eta: 0.1}
  policy-experts@halving-q-star: {play: majority, update: halving, signal: q-star}
  policy-experts@meta-immediate: {play: sample, update: linear, signal: immediate, eta: 0.1, n: 10}
  policy-experts@majority-immediate: {play: majority, update: linear, signal: immediate, eta: 0.1}
  policy-experts@halving-immediate: {play: majority, update: halving, signal: immediate}
