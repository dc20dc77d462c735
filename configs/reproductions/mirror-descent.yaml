# Exact policy mirror descent (softmax natural policy gradient; Agarwal, Kakade, Lee & Mahajan 2021, §5.3) beside
# the paper's §4.1 policy experts, with the paper's own loss (the immediate reward: policy-experts@immediate) and
# with the exact Q of the current policy as their signal (policy-experts, signal: q-pi). Mirror descent and the
# q-pi experts are both Hedge in every state fed with Q, but §4.1 updates only the states a round of n steps visited, with its max-min
# scaled loss, while mirror descent updates every state with the exact advantage. The gap V*(rho) - V_t(rho) stays
# under Theorem 16's bound log|A| / (eta t) + (r_max - r_min) / ((1 - gamma)^2 t) at every update (mirror.csv; the
# figure <maze>-mirror-descent-gap), on two mazes, both slippery (slip 0.2).
name: mirror-descent
mazes: [../../mazes/maze10.txt, ../../mazes/frozenlake4.txt]
dynamics: {slip: 0.2}
rewards: {step: -1, goal: 0, hole: -10}
gamma: 0.95
episodes: 300
max_steps: 200
seeds: 5
eval_every: 10
methods:
  mirror-descent: {eta: 0.5}
  policy-experts: {update: exp, signal: q-pi, eta: 0.5, n: 10}
  policy-experts@immediate: {update: exp, signal: immediate, eta: 0.5, n: 10}
claims:
  - what: "mirror descent's gap never exceeds Theorem 16's bound ({maze}: updates above it)"
    each: {maze: [maze10, frozenlake4]}
    source: "Agarwal, Kakade, Lee & Mahajan (2021), Theorem 16"
    method: mirror-descent
    maze: "{maze}"
    measure: rows_above
    file: mirror.csv
    column: gap
    bound: bound
    published: 0
    tolerance: {exact: 0}
