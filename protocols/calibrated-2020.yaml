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
  seconds: 3410.2
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 4.5305
    cartpole/perception/action: 5.3277
    reacher/perception/state: 0.0295
    reacher/perception/action: 0.7697
    lunarlander/perception/state: 6.9523
    lunarlander/perception/action: 2.289
    cartpole/teaching/tips: 7.9471
    cartpole/teaching/dcoach: 17.0927
    reacher/teaching/tips: 0.8645
    reacher/teaching/dcoach: 1.3484
    lunarlander/teaching/tips: 8.6563
    lunarlander/teaching/dcoach: 13.4435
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
        reaction_delay: 4
        dead_band_scale: 3.5612
        feedback_probability: 0.9857
        error_probability: 0.2903
        decision_interval: 2
        press_steps: 4
        engagement: 0.724
        fatigue: 0.0159
        thinning: 0.3698
        min_episodes: 6
        patience: 2
        satisfied_return: 1.0806
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 0
        - 8
        dead_band_scale:
        - 0.3932
        - 6.7291
        feedback_probability:
        - 0.2
        - 1.0
        error_probability:
        - 0.0321
        - 0.4
        engagement:
        - 0.0799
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
        mental: 0.2097
        physical: 0.0668
        temporal: 0.2034
        performance: 0.0
        effort: 0.1043
        frustration: 0.1757
      feedback_weight: 0.5638
      performance_weight: 0.4383
      duration_weight: 0.3127
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.1528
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
        dead_band_scale: 3.4849
        feedback_probability: 0.4252
        error_probability: 0.0116
        decision_interval: 2
        press_steps: 4
        engagement: 0.193
        fatigue: 0.0939
        thinning: 0.372
        teleop_episodes: 7
      variation:
        dead_band_scale:
        - 0.7408
        - 6.2289
        feedback_probability:
        - 0.2
        - 0.76
        error_probability:
        - 0.0025
        - 0.0207
        engagement:
        - 0.041
        - 0.345
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5465
        physical: 0.5052
        temporal: 0.4614
        performance: 0.0
        effort: 0.5052
        frustration: 0.2087
      feedback_weight: 0.2703
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0469
      participant_sd: 0.0951
      noise_sd: 0.1716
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
        reaction_delay: 5
        dead_band_scale: 2.6705
        feedback_probability: 0.7237
        error_probability: 0.0795
        decision_interval: 6
        press_steps: 8
        engagement: 1.0
        fatigue: 0.0
        thinning: 0.5
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 3
        - 7
        dead_band_scale:
        - 1.6851
        - 3.6558
        feedback_probability:
        - 0.4567
        - 0.9908
        error_probability:
        - 0.0502
        - 0.1089
        engagement:
        - 0.631
        - 1.0
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.7058
        physical: 0.6644
        temporal: 0.5394
        performance: 0.1944
        effort: 0.6644
        frustration: 0.6194
      feedback_weight: 0.1702
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.0
      time_weight: 0.04
      participant_sd: 0.109
      noise_sd: 0.1264
