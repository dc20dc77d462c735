# §4.1 every deterministic policy an expert, on the tiny maze (4 non-terminal cells: 256 policies, enumerated).
# signal: immediate is the paper's loss; try --set methods.policy-experts.signal=q-star for the principled fix.
# deploy: marginal (the default) evaluates the per-state marginal of the weights, the default so earlier runs keep
# their numbers; deploy: leader the policy of highest weight. evals.csv's behaviour_value is the rounds the method
# plays (exact here): -29.98 at the end, against the marginal's -7.50.
name: policy-experts
mazes: [mazes/tiny.txt]
rewards: {step: -1, goal: 0, hole: -10}
gamma: 1.0
episodes: 300
max_steps: 50
seeds: 5
eval_every: 10
methods:
  policy-experts:
    eta: 0.1
    n: 10
    update: linear
    form: enumerate
    signal: immediate
    deploy: marginal
