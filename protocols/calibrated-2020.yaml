# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).
# Data: /tmp/s25/people (cartpole 5 sets, reacher 4 sets, lunarlander 2 sets): tips2020 import of /work/shared/legacy-2020, files sha256 05f83e1dfdd8dd28.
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
    select: 3
    select_people: 6
  seconds: 69.4
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 0.0556
    cartpole/perception/action: 0.0322
    reacher/perception/state: 0.0292
    reacher/perception/action: 0.2026
    lunarlander/perception/state: 0.4623
    lunarlander/perception/action: 0.0311
    cartpole/teaching/tips: 2.8339
    cartpole/teaching/dcoach: 7.5874
    reacher/teaching/tips: 1.761
    reacher/teaching/dcoach: 13.6628
    lunarlander/teaching/tips: 19.0561
    lunarlander/teaching/dcoach: 18.7513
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
  resumed_trials:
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
        reaction_delay: 3
        dead_band_scale: 2.9947
        feedback_probability: 0.7599
        error_probability: 0.3116
        decision_interval: 4
        press_steps: 3
        engagement: 0.7009
        fatigue: 0.0237
        thinning: 0.6465
        min_episodes: 10
        patience: 14
        satisfied_return: 1.0058
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 5
        dead_band_scale:
        - 1.4133
        - 4.5762
        feedback_probability:
        - 0.3586
        - 1.0
        engagement:
        - 0.3308
        - 1.0
        min_episodes:
        - 8
        - 12
        patience:
        - 12
        - 16
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 2
        dead_band_scale: 1.5186
        feedback_probability: 0.8503
        error_probability: 0.1511
        decision_interval: 4
        press_steps: 1
        engagement: 0.691
        fatigue: 0.0355
        thinning: 0.5099
        min_episodes: 11
        patience: 2
        satisfied_return: 1.0376
        satisfied_episodes: 2
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 0.8045
        - 2.2327
        feedback_probability:
        - 0.4504
        - 1.0
        engagement:
        - 0.3661
        - 1.0
        min_episodes:
        - 2
        - 20
        patience:
        - 1
        - 4
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.185
        physical: 0.0
        temporal: 0.032
        performance: 0.0
        effort: 0.0257
        frustration: 0.1757
      feedback_weight: 0.7029
      performance_weight: 0.4383
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.8992
      participant_sd: 0.1009
      noise_sd: 0.1383
  reacher:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 1
        dead_band_scale: 0.721
        feedback_probability: 0.5962
        error_probability: 0.0763
        decision_interval: 7
        press_steps: 5
        engagement: 0.1067
        fatigue: 0.1781
        thinning: 0.7733
        min_episodes: 36
        patience: 50
        satisfied_return: 0.7612
        satisfied_episodes: 4
        teleop_episodes: 6
      variation:
        dead_band_scale:
        - 0.5801
        - 0.8618
        feedback_probability:
        - 0.4797
        - 0.7127
        engagement:
        - 0.0858
        - 0.1275
        min_episodes:
        - 29
        - 43
        patience:
        - 41
        - 50
        teleop_episodes:
        - 3
        - 8
    action:
      teacher:
        action_model: perceived
        reaction_delay: 1
        dead_band_scale: 0.9103
        feedback_probability: 0.4219
        error_probability: 0.1665
        decision_interval: 2
        press_steps: 2
        engagement: 0.7482
        fatigue: 0.0882
        thinning: 0.0056
        min_episodes: 11
        patience: 41
        satisfied_return: 1.1341
        satisfied_episodes: 4
        teleop_episodes: 7
      variation:
        reaction_delay:
        - 0
        - 2
        dead_band_scale:
        - 0.2583
        - 1.5623
        feedback_probability:
        - 0.2
        - 0.7241
        engagement:
        - 0.2123
        - 1.0
        min_episodes:
        - 10
        - 12
        patience:
        - 39
        - 43
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5103
        physical: 0.4262
        temporal: 0.3824
        performance: 0.0
        effort: 0.4262
        frustration: 0.2087
      feedback_weight: 0.5044
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0841
      participant_sd: 0.0951
      noise_sd: 0.1655
  lunarlander:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 5
        dead_band_scale: 0.823
        feedback_probability: 0.8349
        error_probability: 0.1226
        decision_interval: 1
        press_steps: 1
        engagement: 0.3664
        fatigue: 0.0039
        thinning: 0.0267
        min_episodes: 20
        patience: 40
        satisfied_return: 1.0307
        satisfied_episodes: 4
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 4
        - 6
        dead_band_scale:
        - 0.5955
        - 1.0505
        feedback_probability:
        - 0.6041
        - 1.0
        engagement:
        - 0.2651
        - 0.4677
        min_episodes:
        - 16
        - 24
        patience:
        - 31
        - 49
        teleop_episodes:
        - 17
        - 21
    action:
      teacher:
        action_model: perceived
        reaction_delay: 4
        dead_band_scale: 2.4558
        feedback_probability: 0.9099
        error_probability: 0.1645
        decision_interval: 4
        press_steps: 8
        engagement: 0.8987
        fatigue: 0.0327
        thinning: 0.3075
        min_episodes: 45
        patience: 48
        satisfied_return: 1.1927
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 3
        - 5
        dead_band_scale:
        - 1.6926
        - 3.219
        feedback_probability:
        - 0.6271
        - 1.0
        engagement:
        - 0.6194
        - 1.0
        min_episodes:
        - 41
        - 49
        patience:
        - 43
        - 50
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.687
        physical: 0.5992
        temporal: 0.4742
        performance: 0.1944
        effort: 0.5992
        frustration: 0.6194
      feedback_weight: 0.199
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0975
      participant_sd: 0.109
      noise_sd: 0.1233
