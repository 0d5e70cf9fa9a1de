# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).
# Data: /tmp/s25/people (cartpole 5 sets, reacher 4 sets, lunarlander 2 sets): tips2020 import of /work/shared/legacy-2020, files sha256 05f83e1dfdd8dd28.
# Fit targets only: teleoperation returns and keys (agreement with the perceived rule, but in Reacher's
# state space; its lag in action space) per space, episodes taught and feedback rates per method,
# NASA-TLX per subscale and condition. Never the outcomes of teaching (policy performance, learning
# curves, BC): those are what this profile predicts. Per task and feedback space one teacher (the same
# perception for teleoperation and teaching), its spread between people (variation), the TLX model.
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
  seconds: 3892.5
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 2.3075
    cartpole/perception/action: 3.8386
    reacher/perception/state: 0.3091
    reacher/perception/action: 1.2728
    lunarlander/perception/state: 5.2484
    lunarlander/perception/action: 1.3299
    cartpole/teaching/tips: 6.1354
    cartpole/teaching/dcoach: 6.503
    reacher/teaching/tips: 0.9686
    reacher/teaching/dcoach: 2.3692
    lunarlander/teaching/tips: 9.5676
    lunarlander/teaching/dcoach: 17.7676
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
        reaction_delay: 5
        dead_band_scale: 2.2285
        feedback_probability: 0.7017
        error_probability: 0.3683
        decision_interval: 2
        press_steps: 7
        engagement: 0.4845
        fatigue: 0.0212
        thinning: 0.578
        min_episodes: 12
        patience: 21
        satisfied_return: 1.1211
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 9
        dead_band_scale:
        - 0.3939
        - 4.0631
        feedback_probability:
        - 0.2
        - 1.0
        error_probability:
        - 0.0651
        - 0.4
        engagement:
        - 0.0856
        - 0.8834
        min_episodes:
        - 8
        - 16
        patience:
        - 14
        - 28
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 0
        dead_band_scale: 0.3617
        feedback_probability: 0.5061
        error_probability: 0.0148
        decision_interval: 2
        press_steps: 6
        engagement: 1.0
        fatigue: 0.0
        thinning: 0.5
        min_episodes: 6
        patience: 5
        satisfied_return: 1.2
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        dead_band_scale:
        - 0.3403
        - 0.3831
        feedback_probability:
        - 0.4761
        - 0.536
        error_probability:
        - 0.0139
        - 0.0156
        engagement:
        - 0.9409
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
        mental: 0.1397
        physical: 0.0
        temporal: 0.0744
        performance: 0.0
        effort: 0.0341
        frustration: 0.1757
      feedback_weight: 0.7644
      performance_weight: 0.4383
      duration_weight: 0.1146
      error_weight: 0.0
      time_weight: 0.3822
      participant_sd: 0.1009
      noise_sd: 0.1356
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 8
        dead_band_scale: 2.2853
        feedback_probability: 0.5936
        error_probability: 0.2019
        decision_interval: 6
        press_steps: 9
        engagement: 0.032
        fatigue: 0.0266
        thinning: 0.7576
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 4
        - 10
        dead_band_scale:
        - 1.0338
        - 3.5367
        feedback_probability:
        - 0.2685
        - 0.9187
        error_probability:
        - 0.0913
        - 0.3124
        engagement:
        - 0.02
        - 0.0495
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
        dead_band_scale: 5.9739
        feedback_probability: 0.3324
        error_probability: 0.018
        decision_interval: 4
        press_steps: 4
        engagement: 0.5879
        fatigue: 0.0971
        thinning: 0.5807
        teleop_episodes: 7
      variation:
        dead_band_scale:
        - 1.6811
        - 8.0
        feedback_probability:
        - 0.2
        - 0.5712
        error_probability:
        - 0.0051
        - 0.0309
        engagement:
        - 0.1655
        - 1.0
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5072
        physical: 0.4194
        temporal: 0.3756
        performance: 0.0
        effort: 0.4194
        frustration: 0.2087
      feedback_weight: 0.507
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0874
      participant_sd: 0.0951
      noise_sd: 0.1659
  lunarlander:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 3
        dead_band_scale: 4.7201
        feedback_probability: 0.928
        error_probability: 0.1068
        decision_interval: 1
        press_steps: 4
        engagement: 0.3691
        fatigue: 0.0131
        thinning: 0.48
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 1
        - 5
        dead_band_scale:
        - 2.3596
        - 7.0805
        feedback_probability:
        - 0.4639
        - 1.0
        error_probability:
        - 0.0534
        - 0.1602
        engagement:
        - 0.1845
        - 0.5536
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
        dead_band_scale: 2.0099
        feedback_probability: 0.7593
        error_probability: 0.0353
        decision_interval: 6
        press_steps: 7
        engagement: 0.434
        fatigue: 0.0008
        thinning: 0.2634
        teleop_episodes: 18
      variation:
        dead_band_scale:
        - 1.7816
        - 2.2382
        feedback_probability:
        - 0.6731
        - 0.8455
        error_probability:
        - 0.0313
        - 0.0393
        engagement:
        - 0.3847
        - 0.4833
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.6843
        physical: 0.6308
        temporal: 0.5058
        performance: 0.1944
        effort: 0.6308
        frustration: 0.6194
      feedback_weight: 0.2039
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0575
      participant_sd: 0.109
      noise_sd: 0.1252
