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
    perception_held_trials: 12
  seconds: 3632.4
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 4.5305
    cartpole/perception/action: 1.8113
    reacher/perception/state: 0.8375
    reacher/perception/action: 1.1423
    lunarlander/perception/state: 5.591
    lunarlander/perception/action: 1.4505
    cartpole/teaching/tips: 9.0209
    cartpole/teaching/dcoach: 1.9595
    reacher/teaching/tips: 0.5694
    reacher/teaching/dcoach: 0.5013
    lunarlander/teaching/tips: 21.2976
    lunarlander/teaching/dcoach: 5.9475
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
        reaction_delay: 4
        dead_band_scale: 0.3069
        feedback_probability: 0.8226
        error_probability: 0.0234
        decision_interval: 1
        press_steps: 3
        engagement: 0.1541
        fatigue: 0.0384
        thinning: 0.263
        min_episodes: 5
        patience: 36
        satisfied_return: 0.8751
        satisfied_episodes: 2
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 3
        - 5
        dead_band_scale:
        - 0.2622
        - 0.3515
        feedback_probability:
        - 0.7029
        - 0.9423
        error_probability:
        - 0.02
        - 0.0268
        engagement:
        - 0.1316
        - 0.1765
        min_episodes:
        - 1
        - 9
        patience:
        - 5
        - 50
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 2
        dead_band_scale: 0.5218
        feedback_probability: 0.7588
        error_probability: 0.0794
        decision_interval: 1
        press_steps: 4
        notices_controls: 0.7497
        engagement: 0.9638
        fatigue: 0.0178
        thinning: 0.5468
        min_episodes: 7
        patience: 3
        satisfied_return: 1.1327
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 0.25
        - 0.8289
        feedback_probability:
        - 0.3122
        - 1.0
        error_probability:
        - 0.0327
        - 0.1262
        engagement:
        - 0.3966
        - 1.0
        min_episodes:
        - 2
        - 12
        patience:
        - 1
        - 5
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.2048
        physical: 0.1548
        temporal: 0.1985
        performance: 0.0
        effort: 0.1923
        frustration: 0.1757
      feedback_weight: 0.4698
      performance_weight: 0.4383
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.142
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 1
        dead_band_scale: 0.9506
        feedback_probability: 0.5908
        error_probability: 0.0286
        decision_interval: 10
        press_steps: 1
        engagement: 0.066
        fatigue: 0.0663
        thinning: 0.0038
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 0
        - 2
        dead_band_scale:
        - 0.25
        - 1.7051
        feedback_probability:
        - 0.2
        - 1.0
        error_probability:
        - 0.0059
        - 0.0514
        engagement:
        - 0.02
        - 0.1185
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
        reaction_delay: 2
        dead_band_scale: 6.3157
        feedback_probability: 0.3748
        error_probability: 0.0342
        decision_interval: 3
        press_steps: 2
        notices_controls: 0.5742
        engagement: 0.6408
        fatigue: 0.1246
        thinning: 0.8716
        teleop_episodes: 7
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 3.7599
        - 8.0
        feedback_probability:
        - 0.2231
        - 0.5265
        error_probability:
        - 0.0203
        - 0.048
        engagement:
        - 0.3815
        - 0.9001
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5248
        physical: 0.4589
        temporal: 0.4152
        performance: 0.0
        effort: 0.4589
        frustration: 0.2087
      feedback_weight: 0.4948
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0682
      participant_sd: 0.0951
      noise_sd: 0.1649
  lunarlander:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 2
        dead_band_scale: 1.5509
        feedback_probability: 0.7213
        error_probability: 0.2284
        decision_interval: 2
        press_steps: 3
        engagement: 0.2442
        fatigue: 0.0056
        thinning: 0.8963
        teleop_episodes: 19
      variation:
        dead_band_scale:
        - 1.1819
        - 1.9199
        feedback_probability:
        - 0.5497
        - 0.8929
        error_probability:
        - 0.174
        - 0.2827
        engagement:
        - 0.1861
        - 0.3023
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
        reaction_delay: 3
        dead_band_scale: 0.4689
        feedback_probability: 0.9895
        error_probability: 0.008
        decision_interval: 8
        press_steps: 10
        notices_controls: 0.3915
        engagement: 0.3965
        fatigue: 0.002
        thinning: 0.7853
        teleop_episodes: 18
      variation:
        dead_band_scale:
        - 0.4147
        - 0.5232
        feedback_probability:
        - 0.875
        - 1.0
        error_probability:
        - 0.0071
        - 0.009
        engagement:
        - 0.3506
        - 0.4424
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.7288
        physical: 0.7163
        temporal: 0.5913
        performance: 0.1944
        effort: 0.7163
        frustration: 0.6194
      feedback_weight: 0.0993
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.109
      noise_sd: 0.1256
