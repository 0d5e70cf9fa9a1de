# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).
# Data: /tmp/s25/people (cartpole 5 sets, reacher 4 sets, lunarlander 2 sets): tips2020 import of /work/shared/legacy-2020, files sha256 05f83e1dfdd8dd28.
# Fit targets only: teleoperation returns and keys (agreement with the perceived rule) per space,
# episodes taught and feedback rates per method,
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
    teleop_episodes: null
    perception_teleop_episodes: 3
    horizon: null
    workers: 2
    select: 3
    select_people: 6
  seconds: 3086.8
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 0.6862
    cartpole/perception/action: 2.1952
    reacher/perception/state: 1.476
    reacher/perception/action: 2.195
    lunarlander/perception/state: 7.9831
    lunarlander/perception/action: 7.8446
    cartpole/teaching/tips: 3.8166
    cartpole/teaching/dcoach: 2.632
    reacher/teaching/tips: 2.7738
    reacher/teaching/dcoach: 3.431
    lunarlander/teaching/tips: 17.0547
    lunarlander/teaching/dcoach: 25.8245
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
        reaction_delay: 10
        dead_band_scale: 2.004
        feedback_probability: 0.8159
        error_probability: 0.009
        decision_interval: 2
        press_steps: 5
        engagement: 0.7759
        fatigue: 0.0927
        thinning: 0.9381
        min_episodes: 4
        patience: 15
        satisfied_return: 1.065
        satisfied_episodes: 2
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 5
        - 10
        dead_band_scale:
        - 0.9528
        - 3.0553
        feedback_probability:
        - 0.3879
        - 1.0
        error_probability:
        - 0.0043
        - 0.0137
        engagement:
        - 0.3689
        - 1.0
        min_episodes:
        - 1
        - 7
        patience:
        - 2
        - 28
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 7
        dead_band_scale: 3.1305
        feedback_probability: 0.963
        error_probability: 0.0713
        decision_interval: 1
        press_steps: 7
        engagement: 1.0
        fatigue: 0.0
        thinning: 0.5
        min_episodes: 6
        patience: 5
        satisfied_return: 1.2
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 2
        - 10
        dead_band_scale:
        - 0.9006
        - 5.3604
        feedback_probability:
        - 0.2771
        - 1.0
        error_probability:
        - 0.0205
        - 0.1221
        engagement:
        - 0.2877
        - 1.0
        min_episodes:
        - 2
        - 10
        patience:
        - 2
        - 8
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.1514
        physical: 0.0303
        temporal: 0.0862
        performance: 0.0
        effort: 0.0678
        frustration: 0.1757
      feedback_weight: 0.6936
      performance_weight: 0.4383
      duration_weight: 0.041
      error_weight: 0.0
      time_weight: 0.4679
      participant_sd: 0.1009
      noise_sd: 0.1348
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 7
        dead_band_scale: 0.2934
        feedback_probability: 0.89
        error_probability: 0.0179
        decision_interval: 8
        press_steps: 5
        engagement: 0.087
        fatigue: 0.0811
        thinning: 0.6708
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 2
        - 10
        dead_band_scale:
        - 0.25
        - 0.497
        feedback_probability:
        - 0.2726
        - 1.0
        error_probability:
        - 0.0055
        - 0.0303
        engagement:
        - 0.0266
        - 0.1473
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
        dead_band_scale: 6.2429
        feedback_probability: 0.2883
        error_probability: 0.0461
        decision_interval: 2
        press_steps: 3
        engagement: 0.3004
        fatigue: 0.0539
        thinning: 0.3855
        teleop_episodes: 7
      variation:
        reaction_delay:
        - 0
        - 2
        dead_band_scale:
        - 2.3354
        - 8.0
        feedback_probability:
        - 0.2
        - 0.4688
        error_probability:
        - 0.0172
        - 0.075
        engagement:
        - 0.1124
        - 0.4884
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5075
        physical: 0.4181
        temporal: 0.3743
        performance: 0.0
        effort: 0.4181
        frustration: 0.2087
      feedback_weight: 0.4026
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0888
      participant_sd: 0.0951
      noise_sd: 0.1669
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
        reaction_delay: 1
        dead_band_scale: 1.2018
        feedback_probability: 0.7737
        error_probability: 0.1029
        decision_interval: 3
        press_steps: 9
        engagement: 0.4857
        fatigue: 0.0463
        thinning: 0.4686
        teleop_episodes: 18
      variation:
        dead_band_scale:
        - 0.9637
        - 1.44
        feedback_probability:
        - 0.6204
        - 0.9271
        error_probability:
        - 0.0825
        - 0.1233
        engagement:
        - 0.3895
        - 0.582
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.6834
        physical: 0.527
        temporal: 0.402
        performance: 0.1944
        effort: 0.527
        frustration: 0.6194
      feedback_weight: 0.2027
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.2034
      participant_sd: 0.109
      noise_sd: 0.1247
