# End-to-end PPO baseline (depth + goal mask + GPS/compass -> action); retrain with runner=train_rl.
_target_: polo.agents.rl_agent.RLAgent
name: rl
policy_path: null     # null = the packaged policy polo/assets/rl/policy.zip
deterministic: false  # sample actions (seeded per episode); the argmax policy mostly turns in place
stop_threshold: policy  # the policy's STOP rule (runner.stop_threshold of its training); a number in (0, 1] overrides; null = sample STOP too
device: cpu
num_threads: 1        # torch intra-op threads (process-wide; null = torch default). 1: parallel jobs
                      # and a busy machine make OpenMP threads spin (5.6 steps/s against 76 with 1)
