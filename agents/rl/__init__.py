"""Learning agents trained against the planners (the ``rl`` extra).

* `seeds`: the disjoint seed ranges of training, validation, evaluation, tuning and tests.
* `envs`: training and validation envs (SB3's ``make_vec_env``, ``DummyVecEnv``) that draw
  their maps from their own seed range, with the observation wrappers of
  `lunar_nav_env.wrappers`.
* `vec_env`: `SplitVecEnv`, the training envs stepped in several processes (the same
  weights as ``DummyVecEnv``), and `RolloutThreads`.
* `hyperparams`: RL-Zoo-format YAML files in ``agents/hyperparams/``.
* `validation`: success and SPL on validation maps (SB3's ``EvalCallback`` plus SPL).
* `train`: PPO, SAC and RecurrentPPO through SB3 / sb3-contrib ``learn`` with SB3's
  callbacks; a killed run resumes from its last checkpoint.
* `imitation`: behaviour cloning plus DAgger with a planner (`PlannerPolicy`) as the expert,
  on an SB3 PPO policy (the result is an SB3 model).
* `cards`: the JSON card written next to every model.
* `cli`: ``lunar-nav train``.
"""
