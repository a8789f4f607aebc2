# The default run on the report's reward (section 3.2.2) instead of BipedalWalker's native one: every joint
# agent gets w_I * (w_P r_P + w_V r_V) of its own joint (eq. 1, against the shipped reference gait) plus
# w_G * r_G (eq. 2, the reference's mean forward speed), with the report's best weights (w_I 0.8, w_G 0.2,
# w_P 0.7, w_V 0.3) and no native reward. Everything else is the default run's. The base of
# configs/ablation_schedule.yaml; `decentral evaluate` still reports the native return (does it walk?).
reward:
  native: 0.0
  goal: 0.2
  imitation: 0.8
  pose: 0.7
  velocity: 0.3
run:
  name: report_reward
