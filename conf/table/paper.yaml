# The paper's Table II (Wang & Soh, ICRA 2024) beside ours in the results table, the pairs of rows
# compared episode by episode, and the paper's claims checked on our test split.
# Never fill in a number that is not in the paper.
names:
  rl: RL (BC)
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
# The paper's Table II: 200 test episodes, DETIC perception (detector: detic_like, the default of
# a row here). Its E/D and CP/D are ratios of sums (total area over total path length), as the
# authors' code computes them, so they stand beside our ratio-of-sums aggregates. With
# ground-truth perception the paper reports only POLoNet's success (56.7%, beta = 5); its other
# ground-truth numbers are unknown (n/a). A row matches ours on (agent, beta, detector): beta null
# for the agents that ignore it (uses_beta false), whose rows carry no beta. POLo-2D uses beta, but
# the paper does not state which: we compare it with our POLo-2D row, which runs beta = 5 like
# POLo-R (conf/row/polo_2d.yaml); the table prints the note below it.
rows:
  - {agent: rl, beta: null, success: 12.50, spl: 0.060, e_d: 1.91, cp_d: 0.014}
  - {agent: fbe, beta: null, success: 10.99, spl: 0.049, e_d: 0.98, cp_d: 0.010}
  - {agent: max_coverage, beta: null, success: 12.95, spl: 0.051, e_d: 3.49, cp_d: 0.021}
  - {agent: max_prob, beta: null, success: 10.94, spl: 0.054, e_d: 3.80, cp_d: 0.040}
  - {agent: polo_2d, beta: 5.0, success: 13.20, spl: 0.050, e_d: 4.48, cp_d: 0.033,
     note: "the paper does not state POLo-2D's beta; its numbers stand beside our beta = 5 row"}
  - {agent: polo_r, beta: 5.0, success: 17.71, spl: 0.066, e_d: 3.17, cp_d: 0.040}
  - {agent: polonet, beta: 1.0, success: 16.23, spl: 0.055, e_d: 3.30, cp_d: 0.037}
  - {agent: polonet, beta: 3.0, success: 17.71, spl: 0.083, e_d: 3.35, cp_d: 0.040}
  - {agent: polonet, beta: 5.0, success: 20.31, spl: 0.083, e_d: 3.52, cp_d: 0.044}
  - {agent: polonet, beta: 5.0, detector: gt, success: 56.7}
# Paired differences in success (A minus B on the same episodes; Newcombe 95% interval, exact
# McNemar p; `beta: any` matches a row of any beta). The reference is compared with every other
# row of its split and detector; then the pairs the paper compares. A pair whose rows are absent
# from a sweep is skipped.
paired_reference: {agent: polonet, beta: 5.0, detector: detic_like}
paired_pairs:
  - [{agent: polo_r, beta: 5.0}, {agent: polo_2d, beta: 5.0}]          # 3D vs 2D maps
  - [{agent: polonet, beta: 3.0}, {agent: polonet, beta: 1.0}]         # beta 1 -> 3 -> 5
  - [{agent: polonet, beta: 5.0}, {agent: polonet, beta: 3.0}]
  - [{agent: polonet, beta: 5.0}, {agent: polonet, beta: 1.0}]
  - [{agent: polonet, beta: 1.0}, {agent: polo_r, beta: 5.0}]          # POLoNet vs POLo-R
  - [{agent: polonet, beta: 3.0}, {agent: polo_r, beta: 5.0}]
  - [{agent: polonet, beta: 5.0}, {agent: polo_r, beta: 5.0}]
  - [{agent: fbe, detector: gt}, {agent: fbe}]                         # ground truth vs DETIC
  - [{agent: polonet, beta: 5.0, detector: gt}, {agent: polonet, beta: 5.0}]
  # beyond the paper: the row tuned on val against the fixed betas (its beta comes from the study)
  - [{agent: polonet_tuned, beta: any}, {agent: polonet, beta: 1.0}]
  - [{agent: polonet_tuned, beta: any}, {agent: polonet, beta: 3.0}]
# The paper's claims, checked on our test split (the "Claims" section of table.md and claims.json;
# the tests and verdict rules are in polo/metrics/claims.py). test: greater (rows [A, B]: A above
# B), highest (rows [S, ...]: S above each other row), increasing (success rising along the rows);
# always on success, paired. rank: where a row stands on other aggregates, reported without a test.
claims:
  - id: C1
    claim: POLoNet (β = 5) has the highest success, and the highest SPL and CP/D
    test: highest
    rows: &table_ii   # POLoNet beta 5, then every other DETIC row of the paper's Table II
      - {agent: polonet, beta: 5.0}
      - {agent: rl}
      - {agent: fbe}
      - {agent: max_coverage}
      - {agent: max_prob}
      - {agent: polo_2d, beta: 5.0}
      - {agent: polo_r, beta: 5.0}
      - {agent: polonet, beta: 1.0}
      - {agent: polonet, beta: 3.0}
    rank: {metrics: [spl, cp_d]}
  - id: C2
    claim: POLo-R beats POLo-2D (a 3D map tells a table from a wall); POLo-2D has the highest E/D
    test: greater
    rows: [{agent: polo_r, beta: 5.0}, {agent: polo_2d, beta: 5.0}]
    rank: {row: {agent: polo_2d, beta: 5.0}, metrics: [e_d], among: *table_ii}
  - id: C3
    claim: A higher β raises success and CP/D (POLoNet β = 1, 3, 5)
    test: increasing
    rows: [{agent: polonet, beta: 1.0}, {agent: polonet, beta: 3.0}, {agent: polonet, beta: 5.0}]
    rank: {row: {agent: polonet, beta: 5.0}, metrics: [cp_d]}
  - id: C4
    claim: POLoNet beats POLo-R (it scores every location, not 150 samples)
    test: greater
    rows: [{agent: polonet, beta: 5.0}, {agent: polo_r, beta: 5.0}]
  - id: C5
    claim: "Failures are mostly perception: ground-truth perception lifts success (the paper's
      POLoNet β = 5: 20.3% with DETIC, 56.7% with ground truth)"
    test: greater
    rows: [{agent: polonet, beta: 5.0, detector: gt}, {agent: polonet, beta: 5.0}]
