# PPO with the best parameters of the Optuna study (scripts/tune_agents.py; record
# docs/rl/tuning-ppo.json): trial 2, SPL 0.871 on 40 validation maps of
# LunarNav-A-v0 (paper field) after 200000 env steps, against 0.743 for ppo.yml.
# Written by `python scripts/tune_agents.py --record-only`; the other keys are ppo.yml's.
# lunar-nav train --algo ppo --conf-file agents/hyperparams/ppo_tuned.yml ...
default: &ppo_tuned
  batch_size: 256
  clip_range: 0.3
  ent_coef: 0.001
  env_wrapper:
  - lunar_nav_env.wrappers.MemoryLunarNav
  gae_lambda: 0.95
  gamma: 0.995
  learning_rate: 7.476109826414983e-05
  n_envs: 8
  n_epochs: 3
  n_steps: 512
  n_timesteps: 1000000.0
  policy: MlpPolicy
  policy_kwargs: dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.3066105535177202)

LunarNav-v0: *ppo_tuned
LunarNav-A-v0: *ppo_tuned
LunarNav-B-v0: *ppo_tuned
LunarNav-C-v0: *ppo_tuned
