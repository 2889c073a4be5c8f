# Train the RL baseline on polo/ObjectNav-v0: behaviour cloning on runner=demos demonstrations,
# critic warm-up, then PPO (sb3-contrib RecurrentPPO, an LSTM policy); writes checkpoints/
# (bc.zip, ppo_<steps>.zip), train_log.jsonl, policy.zip, training_curve.png into the run dir.
# Same command = resume. The shipped policy's commands: polo/assets/rl/README.md.
#   python run.py runner=train_rl runner.bc.demos_dir=outputs/demos/demos
_target_: runners.train_rl.TrainRLRunner
_recursive_: false    # sim/detector/logger arrive as configs: every worker builds its own
sim: ${sim}
detector: ${detector}
logger: ${logger}
output_dir: ${hydra:runtime.output_dir}
total_timesteps: 100000
n_envs: 2             # parallel environments
vec_env: subproc      # subproc (one process per env) | dummy (in this process)
start_method: forkserver
split: train
episodes: 200         # episode pool: the first N episodes of the split
max_steps: ${sim.max_steps}  # training horizon = evaluation's; the step fraction is relative to it
success_reward: 2.5   # habitat ObjectNav reward: geodesic progress + success bonus - slack
slack_reward: 0.01
charge_remaining_slack: true  # a failed STOP pays the slack of the steps it skips (no early-STOP collapse)
obs_width: 24         # downsampled depth / goal-mask image
obs_height: 32
obs_prev_action: true # the state ends with a one-hot of the previous action (habitat's ObjectNav policies get it)
obs_receptacle: true  # a third image channel: the detector's receptacle score (the paper's RL sees a receptacle mask)
algo: recurrent_ppo   # recurrent_ppo (sb3-contrib, LSTM policy) | ppo (memory-less)
lstm_hidden_size: 128
bc:                   # behaviour cloning before PPO (polo/rl/bc.py)
  demos_dir: null     # a runner=demos <run dir>/demos; null = PPO from scratch
  epochs: 20
  learning_rate: 2.0e-3
  batch_episodes: 8
  seq_len: 128        # truncated-BPTT chunk, steps
  stop_weight: 1.0    # cross-entropy weight of STOP (1 = calibrated: the policy samples its STOP)
  val_fraction: 0.1   # episodes held out to pick the best epoch
  failed: no_stop     # skip | no_stop: clone failed demonstrations too, minus their wrong STOP
  failed_weight: 1.0  # loss weight of a failed demonstration's steps (successful ones weigh 1)
  max_grad_norm: 1.0
stop_threshold: null  # the policy's STOP rule, saved with it: STOP when P(STOP) >= this; null = sampled
critic_warmup_steps: 8192  # first PPO timesteps train the critic only (actor frozen)
ppo_stop: learn       # learn | bc: STOP not sampled in PPO rollouts, the cloned STOP head is kept (runners/train_rl.py)
eval_split: val       # learning-curve evaluation: the first eval_episodes of eval_split
eval_episodes: 20     # 0 = none
eval_every: 40000     # PPO timesteps
# PPO (stable-baselines3 names)
learning_rate: 1.0e-4  # fine-tuning a cloned policy (the memory-less baseline trained from scratch at 3e-4)
n_steps: 256          # per env and rollout
batch_size: 128
n_epochs: 4
gamma: 0.99
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.002       # small: an entropy bonus raises the sampled STOP probability at every step
vf_coef: 0.5
max_grad_norm: 0.5
init_stop_bias: -3.0  # from scratch only: added to the initial STOP logit (else 1 in 4 ends it)
resume: true          # continue from the newest checkpoint in the run dir
resume_from: null     # an empty run dir starts from this policy zip (+ its train_log.jsonl), e.g. polo/assets/rl/policy.zip
checkpoint_every: 10000
keep_checkpoints: 3
max_wall_s: null      # stop PPO early (and save) after this many seconds of the command (cloning included)
progress: true
seed: ${seed}
device: cpu
torch_threads: 1      # torch threads per process (workers and learner)
