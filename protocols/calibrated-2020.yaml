# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).
# Data: /tmp/c2/people (cartpole 5 sets, reacher 4 sets, lunarlander 2 sets): tips2020 import of /work/shared/legacy-2020, files sha256 05f83e1dfdd8dd28.
# Fit targets only: teleoperation returns per space, episodes taught and feedback rates per method,
# NASA-TLX per subscale and condition. Never the outcomes of teaching (policy performance, learning
# curves, BC): those are what this profile predicts. Per task and feedback space one teacher (the same
# perception for teleoperation and teaching), its spread between people (variation), the TLX model.
calibration:
  optimiser: optuna 5.1.0 TPESampler (multivariate, seeded per study)
  settings:
    budget: 48
    seed: 0
    people: 4
    people_teaching: 3
    teleop_episodes: 3
    horizon: null
    workers: 2
  seconds: 1505.8
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 0.015
    cartpole/perception/action: 0.0351
    reacher/perception/state: 0.0164
    reacher/perception/action: 0.0517
    lunarlander/perception/state: 0.1008
    lunarlander/perception/action: 0.0094
    cartpole/teaching/tips: 3.8684
    cartpole/teaching/dcoach: 10.4537
    reacher/teaching/tips: 2.5701
    reacher/teaching/dcoach: 12.22
    lunarlander/teaching/tips: 23.0842
    lunarlander/teaching/dcoach: 19.2719
  trials:
    cartpole/perception/state: 48
    cartpole/perception/action: 48
    reacher/perception/state: 48
    reacher/perception/action: 48
    lunarlander/perception/state: 48
    lunarlander/perception/action: 48
    cartpole/teaching/tips: 48
    cartpole/teaching/dcoach: 48
    reacher/teaching/tips: 48
    reacher/teaching/dcoach: 48
    lunarlander/teaching/tips: 48
    lunarlander/teaching/dcoach: 48
  sets:
    cartpole: 5
    reacher: 4
    lunarlander: 2
  data: /tmp/c2/people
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
        dead_band_scale: 2.0333
        feedback_probability: 0.792
        error_probability: 0.082
        decision_interval: 1
        press_steps: 3
        engagement: 0.5762
        fatigue: 0.0341
        thinning: 0.6917
        min_episodes: 35
        patience: 3
        satisfied_return: 0.9213
        satisfied_episodes: 3
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 3
        - 7
        dead_band_scale:
        - 1.4205
        - 2.6462
        feedback_probability:
        - 0.5533
        - 1.0
        engagement:
        - 0.4025
        - 0.7498
        min_episodes:
        - 24
        - 46
        patience:
        - 2
        - 4
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 2
        dead_band_scale: 2.0886
        feedback_probability: 0.678
        error_probability: 0.0883
        decision_interval: 2
        press_steps: 7
        engagement: 0.7328
        fatigue: 0.0089
        thinning: 0.5333
        min_episodes: 11
        patience: 5
        satisfied_return: 0.8032
        satisfied_episodes: 4
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 0.7159
        - 3.4614
        feedback_probability:
        - 0.2324
        - 1.0
        engagement:
        - 0.2511
        - 1.0
        min_episodes:
        - 4
        - 18
        patience:
        - 2
        - 8
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.1799
        physical: 0.1299
        temporal: 0.1736
        performance: 0.0
        effort: 0.1674
        frustration: 0.1757
      feedback_weight: 0.5434
      performance_weight: 0.4383
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.141
  reacher:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 10
        dead_band_scale: 0.7873
        feedback_probability: 0.8932
        error_probability: 0.1419
        decision_interval: 10
        press_steps: 9
        engagement: 0.0715
        fatigue: 0.0292
        thinning: 0.2188
        min_episodes: 42
        patience: 36
        satisfied_return: 0.559
        satisfied_episodes: 2
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 7
        - 10
        dead_band_scale:
        - 0.5809
        - 0.9937
        feedback_probability:
        - 0.659
        - 1.0
        engagement:
        - 0.0527
        - 0.0902
        min_episodes:
        - 31
        - 50
        patience:
        - 27
        - 45
        teleop_episodes:
        - 3
        - 8
    action:
      teacher:
        action_model: perceived
        reaction_delay: 0
        dead_band_scale: 5.3824
        feedback_probability: 0.5787
        error_probability: 0.1284
        decision_interval: 3
        press_steps: 2
        engagement: 0.4862
        fatigue: 0.1806
        thinning: 0.9114
        min_episodes: 44
        patience: 50
        satisfied_return: 0.92
        satisfied_episodes: 4
        teleop_episodes: 7
      variation:
        dead_band_scale:
        - 3.8358
        - 6.9289
        feedback_probability:
        - 0.4124
        - 0.745
        engagement:
        - 0.3465
        - 0.6259
        min_episodes:
        - 31
        - 50
        patience:
        - 36
        - 50
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5358
        physical: 0.4804
        temporal: 0.4367
        performance: 0.0
        effort: 0.4804
        frustration: 0.2087
      feedback_weight: 0.3185
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0591
      participant_sd: 0.0951
      noise_sd: 0.1649
  lunarlander:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 2
        dead_band_scale: 0.3866
        feedback_probability: 0.6852
        error_probability: 0.2629
        decision_interval: 3
        press_steps: 7
        engagement: 0.7781
        fatigue: 0.0607
        thinning: 0.1972
        min_episodes: 28
        patience: 25
        satisfied_return: 0.8809
        satisfied_episodes: 1
        teleop_episodes: 19
      variation:
        dead_band_scale:
        - 0.3568
        - 0.4163
        feedback_probability:
        - 0.6324
        - 0.738
        engagement:
        - 0.7182
        - 0.8381
        min_episodes:
        - 26
        - 30
        patience:
        - 23
        - 27
        teleop_episodes:
        - 17
        - 21
    action:
      teacher:
        action_model: perceived
        reaction_delay: 10
        dead_band_scale: 1.9894
        feedback_probability: 0.54
        error_probability: 0.3696
        decision_interval: 5
        press_steps: 7
        engagement: 0.7028
        fatigue: 0.0126
        thinning: 0.0386
        min_episodes: 39
        patience: 44
        satisfied_return: 0.5167
        satisfied_episodes: 5
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 7
        - 10
        dead_band_scale:
        - 1.3387
        - 2.6401
        feedback_probability:
        - 0.3634
        - 0.7166
        engagement:
        - 0.4729
        - 0.9326
        min_episodes:
        - 26
        - 50
        patience:
        - 30
        - 50
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.5515
        physical: 0.6564
        temporal: 0.5314
        performance: 0.0634
        effort: 0.6564
        frustration: 0.4884
      feedback_weight: 0.2005
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.1311
      time_weight: 0.031
      participant_sd: 0.109
      noise_sd: 0.1231
