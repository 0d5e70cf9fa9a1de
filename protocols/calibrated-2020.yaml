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
    teleop_episodes: 3
    horizon: null
    workers: 2
    select: 3
    select_people: 6
  seconds: 2704.0
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 0.6862
    cartpole/perception/action: 2.1952
    reacher/perception/state: 1.476
    reacher/perception/action: 2.195
    lunarlander/perception/state: 7.9831
    lunarlander/perception/action: 7.8446
    cartpole/teaching/tips: 4.5587
    cartpole/teaching/dcoach: 2.6005
    reacher/teaching/tips: 2.8382
    reacher/teaching/dcoach: 3.6929
    lunarlander/teaching/tips: 40.1927
    lunarlander/teaching/dcoach: 46.0284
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
        reaction_delay: 9
        dead_band_scale: 2.6417
        feedback_probability: 0.6946
        error_probability: 0.0468
        decision_interval: 1
        press_steps: 2
        engagement: 0.9463
        fatigue: 0.0553
        thinning: 0.1599
        min_episodes: 30
        patience: 5
        satisfied_return: 0.9695
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 6
        - 10
        dead_band_scale:
        - 1.8372
        - 3.4463
        feedback_probability:
        - 0.4831
        - 0.9061
        error_probability:
        - 0.0326
        - 0.0611
        engagement:
        - 0.6581
        - 1.0
        min_episodes:
        - 6
        - 50
        patience:
        - 1
        - 9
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
        mental: 0.1356
        physical: 0.0856
        temporal: 0.1293
        performance: 0.0
        effort: 0.1231
        frustration: 0.1757
      feedback_weight: 0.6661
      performance_weight: 0.4383
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.1344
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 2
        dead_band_scale: 1.2635
        feedback_probability: 0.362
        error_probability: 0.0869
        decision_interval: 2
        press_steps: 8
        engagement: 0.0331
        fatigue: 0.0689
        thinning: 0.8957
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 1
        - 3
        dead_band_scale:
        - 0.4043
        - 2.1227
        feedback_probability:
        - 0.2
        - 0.6082
        error_probability:
        - 0.0278
        - 0.146
        engagement:
        - 0.02
        - 0.0556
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
        dead_band_scale: 2.5597
        feedback_probability: 0.4767
        error_probability: 0.0597
        decision_interval: 3
        press_steps: 2
        engagement: 0.3378
        fatigue: 0.041
        thinning: 0.5498
        teleop_episodes: 7
      variation:
        reaction_delay:
        - 0
        - 2
        dead_band_scale:
        - 1.0102
        - 4.1092
        feedback_probability:
        - 0.2
        - 0.7652
        error_probability:
        - 0.0236
        - 0.0959
        engagement:
        - 0.1333
        - 0.5423
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5071
        physical: 0.4176
        temporal: 0.3738
        performance: 0.0
        effort: 0.4176
        frustration: 0.2087
      feedback_weight: 0.4274
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0888
      participant_sd: 0.0951
      noise_sd: 0.1668
  lunarlander:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 3
        dead_band_scale: 5.8245
        feedback_probability: 0.7082
        error_probability: 0.2473
        decision_interval: 1
        press_steps: 6
        engagement: 0.3328
        fatigue: 0.0087
        thinning: 0.684
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 2
        - 4
        dead_band_scale:
        - 3.097
        - 8.0
        feedback_probability:
        - 0.3766
        - 1.0
        error_probability:
        - 0.1315
        - 0.3631
        engagement:
        - 0.1769
        - 0.4886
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
        reaction_delay: 0
        dead_band_scale: 5.3622
        feedback_probability: 0.9765
        error_probability: 0.258
        decision_interval: 2
        press_steps: 7
        engagement: 0.7959
        fatigue: 0.0002
        thinning: 0.4321
        teleop_episodes: 18
      variation:
        dead_band_scale:
        - 3.9449
        - 6.7795
        feedback_probability:
        - 0.7184
        - 1.0
        error_probability:
        - 0.1898
        - 0.3262
        engagement:
        - 0.5855
        - 1.0
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.4914
        physical: 0.6764
        temporal: 0.5514
        performance: 0.0
        effort: 0.6764
        frustration: 0.4249
      feedback_weight: 0.1797
      performance_weight: 0.1153
      duration_weight: 0.0
      error_weight: 0.2018
      time_weight: 0.0066
      participant_sd: 0.109
      noise_sd: 0.1234
