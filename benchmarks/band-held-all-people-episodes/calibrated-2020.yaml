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
    perception_teleop_episodes: null
    horizon: null
    workers: 2
    select: 3
    select_people: 6
    cheap_factor: 4
    cheap_ratio: 30.0
    perception_held_trials: null
    correction_band: true
  seconds: 3645.1
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 2.9571
    cartpole/perception/action: 1.2707
    reacher/perception/state: 0.3542
    reacher/perception/action: 0.3728
    lunarlander/perception/state: 9.5014
    lunarlander/perception/action: 1.6904
    cartpole/teaching/tips: 6.7145
    cartpole/teaching/dcoach: 6.8109
    reacher/teaching/tips: 0.7895
    reacher/teaching/dcoach: 1.4058
    lunarlander/teaching/tips: 15.7914
    lunarlander/teaching/dcoach: 25.1822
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
        dead_band_scale: 2.5581
        feedback_probability: 0.9762
        error_probability: 0.0646
        decision_interval: 1
        press_steps: 3
        correction_band_scale: 0.0577
        engagement: 0.4648
        fatigue: 0.2446
        thinning: 0.1576
        min_episodes: 1
        patience: 15
        satisfied_return: 0.6387
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 3
        - 5
        dead_band_scale:
        - 1.7456
        - 3.3706
        feedback_probability:
        - 0.6662
        - 1.0
        error_probability:
        - 0.0441
        - 0.0851
        engagement:
        - 0.3172
        - 0.6124
        patience:
        - 13
        - 17
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 4
        dead_band_scale: 0.3578
        feedback_probability: 0.687
        error_probability: 0.0785
        decision_interval: 2
        press_steps: 1
        notices_controls: 0.7047
        correction_band_scale: 0.8052
        engagement: 0.8166
        fatigue: 0.0143
        thinning: 0.3826
        min_episodes: 6
        patience: 2
        satisfied_return: 1.1904
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 2
        - 6
        dead_band_scale:
        - 0.25
        - 0.5744
        feedback_probability:
        - 0.2711
        - 1.0
        error_probability:
        - 0.031
        - 0.126
        engagement:
        - 0.3223
        - 1.0
        min_episodes:
        - 1
        - 11
        patience:
        - 1
        - 4
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.2236
        physical: 0.092
        temporal: 0.2173
        performance: 0.0
        effort: 0.1295
        frustration: 0.1757
      feedback_weight: 0.5077
      performance_weight: 0.4383
      duration_weight: 0.2744
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.1518
  reacher:
    state:
      teacher:
        action_model: perceived
        min_episodes: 50
        patience: 50
        satisfied_return: 10.0
        satisfied_episodes: 1
        reaction_delay: 5
        dead_band_scale: 1.353
        feedback_probability: 0.5256
        error_probability: 0.1255
        decision_interval: 10
        press_steps: 4
        correction_band_scale: 0.2809
        engagement: 0.0706
        fatigue: 0.0447
        thinning: 0.52
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 1
        - 9
        dead_band_scale:
        - 0.3062
        - 2.3998
        feedback_probability:
        - 0.2
        - 0.9322
        error_probability:
        - 0.0284
        - 0.2227
        engagement:
        - 0.02
        - 0.1253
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
        dead_band_scale: 4.2789
        feedback_probability: 0.2388
        error_probability: 0.0568
        decision_interval: 3
        press_steps: 2
        notices_controls: 0.5667
        correction_band_scale: 0.6643
        engagement: 0.9677
        fatigue: 0.2005
        thinning: 0.0548
        teleop_episodes: 7
      variation:
        dead_band_scale:
        - 1.9472
        - 6.6107
        feedback_probability:
        - 0.2
        - 0.369
        error_probability:
        - 0.0259
        - 0.0878
        engagement:
        - 0.4404
        - 1.0
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5331
        physical: 0.4784
        temporal: 0.4347
        performance: 0.0
        effort: 0.4784
        frustration: 0.2087
      feedback_weight: 0.5264
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0585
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
        reaction_delay: 1
        dead_band_scale: 2.2649
        feedback_probability: 0.6012
        error_probability: 0.1061
        decision_interval: 5
        press_steps: 8
        correction_band_scale: 0.1446
        engagement: 0.8833
        fatigue: 0.0247
        thinning: 0.5641
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 0
        - 2
        dead_band_scale:
        - 0.4322
        - 4.0975
        feedback_probability:
        - 0.2
        - 1.0
        error_probability:
        - 0.0202
        - 0.1919
        engagement:
        - 0.1686
        - 1.0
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
        reaction_delay: 10
        dead_band_scale: 0.6189
        feedback_probability: 0.5925
        error_probability: 0.0443
        decision_interval: 7
        press_steps: 2
        notices_controls: 0.6267
        correction_band_scale: 0.689
        engagement: 0.7346
        fatigue: 0.0044
        thinning: 0.7253
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 2
        - 10
        dead_band_scale:
        - 0.25
        - 1.1005
        feedback_probability:
        - 0.2
        - 1.0
        error_probability:
        - 0.0098
        - 0.0788
        engagement:
        - 0.163
        - 1.0
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.4016
        physical: 0.6681
        temporal: 0.5431
        performance: 0.0
        effort: 0.6681
        frustration: 0.421
      feedback_weight: 0.2288
      performance_weight: 0.0
      duration_weight: 0.0
      error_weight: 0.2889
      time_weight: 0.0
      participant_sd: 0.109
      noise_sd: 0.1216
