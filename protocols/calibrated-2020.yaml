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
    budget: 48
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
  seconds: 3815.4
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 4.5305
    cartpole/perception/action: 1.0462
    reacher/perception/state: 0.0295
    reacher/perception/action: 0.7697
    lunarlander/perception/state: 6.9523
    lunarlander/perception/action: 5.7825
    cartpole/teaching/tips: 7.9471
    cartpole/teaching/dcoach: 2.0695
    reacher/teaching/tips: 0.8645
    reacher/teaching/dcoach: 0.7382
    lunarlander/teaching/tips: 8.6563
    lunarlander/teaching/dcoach: 29.6378
  trials:
    cartpole/perception/state: 48
    cartpole/perception/action: 192
    reacher/perception/state: 48
    reacher/perception/action: 48
    lunarlander/perception/state: 48
    lunarlander/perception/action: 192
    cartpole/teaching/tips: 48
    cartpole/teaching/dcoach: 192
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
        dead_band_scale: 0.2947
        feedback_probability: 0.9933
        error_probability: 0.1228
        decision_interval: 1
        press_steps: 4
        notices_controls: 0.9968
        engagement: 0.808
        fatigue: 0.0318
        thinning: 0.5419
        min_episodes: 3
        patience: 4
        satisfied_return: 1.1414
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 0.25
        - 0.4144
        feedback_probability:
        - 0.5896
        - 1.0
        error_probability:
        - 0.0729
        - 0.1727
        engagement:
        - 0.4796
        - 1.0
        min_episodes:
        - 1
        - 6
        patience:
        - 1
        - 7
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.174
        physical: 0.124
        temporal: 0.1677
        performance: 0.0
        effort: 0.1615
        frustration: 0.1757
      feedback_weight: 0.5427
      performance_weight: 0.4383
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.1347
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 8
        dead_band_scale: 1.1529
        feedback_probability: 0.47
        error_probability: 0.1474
        decision_interval: 3
        press_steps: 4
        engagement: 0.0505
        fatigue: 0.0179
        thinning: 0.8414
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 4
        - 10
        dead_band_scale:
        - 0.6243
        - 1.6815
        feedback_probability:
        - 0.2545
        - 0.6855
        error_probability:
        - 0.0798
        - 0.2151
        engagement:
        - 0.0273
        - 0.0736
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
        reaction_delay: 0
        dead_band_scale: 3.5079
        feedback_probability: 0.4991
        error_probability: 0.0384
        decision_interval: 3
        press_steps: 2
        notices_controls: 0.7634
        engagement: 0.4088
        fatigue: 0.0508
        thinning: 0.7564
        teleop_episodes: 7
      variation:
        dead_band_scale:
        - 0.7623
        - 6.2535
        feedback_probability:
        - 0.2
        - 0.8898
        error_probability:
        - 0.0083
        - 0.0684
        engagement:
        - 0.0888
        - 0.7288
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5071
        physical: 0.4187
        temporal: 0.3749
        performance: 0.0
        effort: 0.4187
        frustration: 0.2087
      feedback_weight: 0.4883
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0879
      participant_sd: 0.0951
      noise_sd: 0.166
  lunarlander:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 1
        dead_band_scale: 6.3995
        feedback_probability: 0.8963
        error_probability: 0.0892
        decision_interval: 1
        press_steps: 4
        engagement: 0.4171
        fatigue: 0.013
        thinning: 0.4669
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 0
        - 2
        dead_band_scale:
        - 2.3469
        - 8.0
        feedback_probability:
        - 0.3287
        - 1.0
        error_probability:
        - 0.0327
        - 0.1456
        engagement:
        - 0.153
        - 0.6813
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
        reaction_delay: 4
        dead_band_scale: 4.1589
        feedback_probability: 0.7564
        error_probability: 0.108
        decision_interval: 6
        press_steps: 10
        notices_controls: 0.8227
        engagement: 0.8498
        fatigue: 0.0087
        thinning: 0.4521
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 7
        dead_band_scale:
        - 1.4665
        - 6.8514
        feedback_probability:
        - 0.2667
        - 1.0
        error_probability:
        - 0.0381
        - 0.1779
        engagement:
        - 0.2996
        - 1.0
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.6492
        physical: 0.582
        temporal: 0.457
        performance: 0.1944
        effort: 0.582
        frustration: 0.6194
      feedback_weight: 0.3066
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0791
      participant_sd: 0.109
      noise_sd: 0.1249
