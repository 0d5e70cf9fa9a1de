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
    perception_held_trials: 1000
    correction_band: true
  seconds: 2449.0
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 4.5305
    cartpole/perception/action: 1.8113
    reacher/perception/state: 0.8375
    reacher/perception/action: 1.1423
    lunarlander/perception/state: 5.591
    lunarlander/perception/action: 1.4505
    cartpole/teaching/tips: 12.7496
    cartpole/teaching/dcoach: 1.8413
    reacher/teaching/tips: 1.3235
    reacher/teaching/dcoach: 0.5306
    lunarlander/teaching/tips: 5.2304
    lunarlander/teaching/dcoach: 4.4268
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
  resumed_trials:
    cartpole/perception/state: 42
    cartpole/perception/action: 168
    reacher/perception/state: 42
    reacher/perception/action: 42
    lunarlander/perception/state: 42
    lunarlander/perception/action: 168
    cartpole/teaching/tips: 0
    cartpole/teaching/dcoach: 0
    reacher/teaching/tips: 0
    reacher/teaching/dcoach: 0
    lunarlander/teaching/tips: 0
    lunarlander/teaching/dcoach: 0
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
        reaction_delay: 3
        dead_band_scale: 1.0241
        feedback_probability: 0.9754
        error_probability: 0.0278
        decision_interval: 2
        press_steps: 1
        correction_band_scale: 2.8268
        engagement: 0.7883
        fatigue: 0.2427
        thinning: 0.1679
        min_episodes: 5
        patience: 18
        satisfied_return: 0.8875
        satisfied_episodes: 2
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 2
        - 4
        dead_band_scale:
        - 0.8302
        - 1.218
        feedback_probability:
        - 0.7907
        - 1.0
        error_probability:
        - 0.0225
        - 0.0331
        engagement:
        - 0.6391
        - 0.9376
        min_episodes:
        - 3
        - 7
        patience:
        - 12
        - 24
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 2
        dead_band_scale: 0.4773
        feedback_probability: 0.767
        error_probability: 0.0703
        decision_interval: 2
        press_steps: 3
        notices_controls: 0.696
        correction_band_scale: 0.2728
        engagement: 0.9284
        fatigue: 0.072
        thinning: 0.2135
        min_episodes: 2
        patience: 3
        satisfied_return: 1.1479
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 0.261
        - 0.6936
        feedback_probability:
        - 0.4194
        - 1.0
        error_probability:
        - 0.0384
        - 0.1022
        engagement:
        - 0.5076
        - 1.0
        min_episodes:
        - 1
        - 3
        patience:
        - 2
        - 4
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.1106
        physical: 0.0769
        temporal: 0.1206
        performance: 0.0
        effort: 0.1144
        frustration: 0.1757
      feedback_weight: 0.6947
      performance_weight: 0.4046
      duration_weight: 0.0
      error_weight: 0.0297
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.1341
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 0
        dead_band_scale: 1.2787
        feedback_probability: 0.3927
        error_probability: 0.0914
        decision_interval: 10
        press_steps: 1
        correction_band_scale: 0.3758
        engagement: 0.0802
        fatigue: 0.038
        thinning: 0.0418
        teleop_episodes: 6
      variation:
        dead_band_scale:
        - 0.25
        - 2.3217
        feedback_probability:
        - 0.2
        - 0.7131
        error_probability:
        - 0.0168
        - 0.1659
        engagement:
        - 0.02
        - 0.1456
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
        notices_controls: 0.719
        correction_band_scale: 0.6042
        engagement: 0.5003
        fatigue: 0.121
        thinning: 0.9361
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
        - 0.2978
        - 0.7028
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5051
        physical: 0.4185
        temporal: 0.3748
        performance: 0.0
        effort: 0.4185
        frustration: 0.2087
      feedback_weight: 0.7051
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0862
      participant_sd: 0.0951
      noise_sd: 0.1657
  lunarlander:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 0
        dead_band_scale: 0.4057
        feedback_probability: 0.8392
        error_probability: 0.233
        decision_interval: 2
        press_steps: 5
        correction_band_scale: 1.9586
        engagement: 0.5116
        fatigue: 0.0453
        thinning: 0.3905
        teleop_episodes: 19
      variation:
        dead_band_scale:
        - 0.3124
        - 0.4989
        feedback_probability:
        - 0.6463
        - 1.0
        error_probability:
        - 0.1794
        - 0.2865
        engagement:
        - 0.394
        - 0.6292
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
        notices_controls: 0.0583
        correction_band_scale: 0.0684
        engagement: 0.4311
        fatigue: 0.0137
        thinning: 0.8629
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
        - 0.3812
        - 0.481
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.7214
        physical: 0.7089
        temporal: 0.5839
        performance: 0.1944
        effort: 0.7089
        frustration: 0.6194
      feedback_weight: 0.1067
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.109
      noise_sd: 0.1248
