# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).
# Data: /tmp/s25/people (cartpole 5 sets, reacher 4 sets, lunarlander 2 sets): tips2020 import of /work/shared/legacy-2020, files sha256 05f83e1dfdd8dd28.
# Fit targets only: teleoperation returns and keys (agreement with the perceived rule, but in Reacher's
# state space; its lag in action space and CartPole's state space) per space, episodes taught and
# feedback rates per method, NASA-TLX per subscale and condition. Never the outcomes of teaching (policy
# performance, learning curves, BC): those are what this profile predicts. Per task and feedback space
# one teacher (the same perception for teleoperation and teaching), its spread between people
# (variation), the TLX model.
calibration:
  optimiser: optuna 5.1.0 TPESampler (multivariate, seeded per study)
  settings:
    budget: 42
    seed: 0
    people: 8
    people_teaching: 6
    teleop_episodes: null
    perception_teleop_episodes: 3
    horizon: null
    workers: 2
    select: 3
    select_people: 6
    cheap_factor: 4
    cheap_ratio: 30.0
  seconds: 3153.8
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 4.5305
    cartpole/perception/action: 1.8113
    reacher/perception/state: 0.8375
    reacher/perception/action: 1.1423
    lunarlander/perception/state: 5.591
    lunarlander/perception/action: 1.4505
    cartpole/teaching/tips: 7.9471
    cartpole/teaching/dcoach: 2.1283
    reacher/teaching/tips: 0.8741
    reacher/teaching/dcoach: 4.4696
    lunarlander/teaching/tips: 8.1283
    lunarlander/teaching/dcoach: 7.7729
  trials:
    cartpole/perception/state: 42
    cartpole/perception/action: 168
    reacher/perception/state: 42
    reacher/perception/action: 42
    lunarlander/perception/state: 42
    lunarlander/perception/action: 168
    cartpole/teaching/tips: 42
    cartpole/teaching/dcoach: 168
    reacher/teaching/tips: 42
    reacher/teaching/dcoach: 42
    lunarlander/teaching/tips: 42
    lunarlander/teaching/dcoach: 42
  sets:
    cartpole: 5
    reacher: 4
    lunarlander: 2
  data: /tmp/s25/people
  imports:
  - format: tips2020
    source: /work/shared/legacy-2020
    source_git_commit: null
    files_sha256: 05f83e1dfdd8dd283116152e24efd0720f9b12caac74aca78b09ad1b48e75e55
    importer_version: tips2020-1
tasks:
  cartpole:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 5
        dead_band_scale: 0.4182
        feedback_probability: 0.9127
        error_probability: 0.073
        decision_interval: 1
        press_steps: 2
        engagement: 0.8328
        fatigue: 0.0622
        thinning: 0.2307
        min_episodes: 8
        patience: 24
        satisfied_return: 0.7459
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 2
        - 8
        dead_band_scale:
        - 0.25
        - 0.6877
        feedback_probability:
        - 0.3244
        - 1.0
        error_probability:
        - 0.026
        - 0.1201
        engagement:
        - 0.296
        - 1.0
        min_episodes:
        - 1
        - 15
        patience:
        - 3
        - 45
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 2
        dead_band_scale: 0.4017
        feedback_probability: 0.6711
        error_probability: 0.0806
        decision_interval: 1
        press_steps: 4
        notices_controls: 0.8693
        engagement: 0.741
        fatigue: 0.0262
        thinning: 0.4878
        min_episodes: 9
        patience: 11
        satisfied_return: 0.7855
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 0.25
        - 0.632
        feedback_probability:
        - 0.2862
        - 1.0
        error_probability:
        - 0.0344
        - 0.1268
        engagement:
        - 0.316
        - 1.0
        min_episodes:
        - 7
        - 11
        patience:
        - 8
        - 14
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.1612
        physical: 0.1112
        temporal: 0.155
        performance: 0.0
        effort: 0.1487
        frustration: 0.1757
      feedback_weight: 0.5823
      performance_weight: 0.4383
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.136
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 4
        dead_band_scale: 2.2416
        feedback_probability: 0.301
        error_probability: 0.0274
        decision_interval: 9
        press_steps: 2
        engagement: 0.1028
        fatigue: 0.0167
        thinning: 0.9003
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 2
        - 6
        dead_band_scale:
        - 1.1564
        - 3.3268
        feedback_probability:
        - 0.2
        - 0.4467
        error_probability:
        - 0.0141
        - 0.0406
        engagement:
        - 0.053
        - 0.1525
        teleop_episodes:
        - 3
        - 8
    action:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 1
        dead_band_scale: 3.8479
        feedback_probability: 0.8334
        error_probability: 0.0773
        decision_interval: 4
        press_steps: 1
        notices_controls: 0.6088
        engagement: 0.143
        fatigue: 0.1542
        thinning: 0.7835
        teleop_episodes: 7
      variation:
        dead_band_scale:
        - 3.5044
        - 4.1914
        feedback_probability:
        - 0.759
        - 0.9078
        error_probability:
        - 0.0704
        - 0.0842
        engagement:
        - 0.1303
        - 0.1558
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.6224
        physical: 0.6349
        temporal: 0.5912
        performance: 0.0
        effort: 0.6349
        frustration: 0.2087
      feedback_weight: 0.0327
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0
      participant_sd: 0.0951
      noise_sd: 0.1767
  lunarlander:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 3
        dead_band_scale: 7.7736
        feedback_probability: 0.7104
        error_probability: 0.1622
        decision_interval: 1
        press_steps: 5
        engagement: 0.3622
        fatigue: 0.0095
        thinning: 0.6665
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 1
        - 5
        dead_band_scale:
        - 2.5895
        - 8.0
        feedback_probability:
        - 0.2367
        - 1.0
        error_probability:
        - 0.054
        - 0.2704
        engagement:
        - 0.1207
        - 0.6037
        teleop_episodes:
        - 17
        - 21
    action:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 5
        dead_band_scale: 1.1993
        feedback_probability: 0.8422
        error_probability: 0.0625
        decision_interval: 8
        press_steps: 9
        notices_controls: 0.7418
        engagement: 0.6292
        fatigue: 0.0347
        thinning: 0.4802
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 4
        - 6
        dead_band_scale:
        - 1.0168
        - 1.3818
        feedback_probability:
        - 0.714
        - 0.9704
        error_probability:
        - 0.053
        - 0.072
        engagement:
        - 0.5335
        - 0.725
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.7303
        physical: 0.7178
        temporal: 0.5928
        performance: 0.1944
        effort: 0.7178
        frustration: 0.6194
      feedback_weight: 0.1053
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.109
      noise_sd: 0.126
