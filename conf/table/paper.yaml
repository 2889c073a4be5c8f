# Numbers of the paper's Table II (Wang & Soh, ICRA 2024) beside ours in the results table.
# Only numbers we could verify are filled in; everything else shows as "n/a". Never fill in a
# number that is not in the paper. Known: POLoNet reaches 20.3% success with
# DETIC and 56.7% with ground-truth perception; the paper's ground-truth row is POLoNet beta = 5,
# and we take its DETIC counterpart to be the same beta.
# Rows match on (agent, beta, detector); beta: null for agents without one.
names:
  rl: RL (BC + PPO)
  fbe: FBE
  max_coverage: Max Coverage
  max_prob: Max Object Prob.
  polo_2d: POLo-2D
  polo_r: POLo-R
  polonet: POLoNet
  polonet_tuned: POLoNet (tuned on val)
  polo_exact: POLo exact (all candidates)
  random: Random
  oracle: Oracle (ground-truth path)
# Whether beta changes an agent's decisions is the agent's own ``uses_beta``, recorded in every
# episode record. Records written before it was recorded (the published archives of 2026-12-16
# and earlier) fall back to these names of agents that ignore beta; their rows show no beta.
legacy_beta_free: [random, rl, fbe, max_coverage, max_prob, oracle]
order: [random, rl, fbe, max_coverage, max_prob, polo_2d, polo_r, polonet, polonet_tuned, polo_exact, oracle]
rows:
  - {agent: polonet, beta: 5.0, detector: detic_like, success: 20.3}
  - {agent: polonet, beta: 5.0, detector: gt, success: 56.7}
