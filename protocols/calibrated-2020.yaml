# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).
# Data: /tmp/calib/people (cartpole 5 sets, reacher 4 sets, lunarlander 2 sets).
# Fit targets only: teleoperation returns per space, episodes taught and feedback rates per method,
# NASA-TLX per subscale and condition. Never the outcomes of teaching (policy performance, learning
# curves, BC): those are what this profile predicts. Per task and feedback space one teacher (the same
# perception for teleoperation and teaching), its spread between people (variation), the TLX model.
calibration:
  optimiser: optuna 5.1.0 TPESampler (multivariate, seeded per study)
  settings:
    budget: 16
    seed: 0
    people: 4
    people_teaching: 3
    teleop_episodes: 3
    horizon: 10
    workers: 2
  seconds: 1645.8
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 0.0937
    cartpole/perception/action: 0.0599
    reacher/perception/state: 0.0184
    reacher/perception/action: 0.7056
    lunarlander/perception/state: 0.5761
    lunarlander/perception/action: 0.1503
    cartpole/teaching/tips: 0.9821
    cartpole/teaching/dcoach: 14.4565
    reacher/teaching/tips: 1.4945
    reacher/teaching/dcoach: 2.2386
    lunarlander/teaching/tips: 6.6685
    lunarlander/teaching/dcoach: 406.2696
  trials:
    cartpole/perception/state: 16
    cartpole/perception/action: 16
    reacher/perception/state: 16
    reacher/perception/action: 16
    lunarlander/perception/state: 16
    lunarlander/perception/action: 16
    cartpole/teaching/tips: 16
    cartpole/teaching/dcoach: 16
    reacher/teaching/tips: 16
    reacher/teaching/dcoach: 16
    lunarlander/teaching/tips: 16
    lunarlander/teaching/dcoach: 16
  sets:
    cartpole: 5
    reacher: 4
    lunarlander: 2
  data: /tmp/calib/people
tasks:
  cartpole:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 8
        dead_band_scale: 4.5172
        feedback_probability: 0.9265
        error_probability: 0.0007
        decision_interval: 7
        engagement: 1.0
        fatigue: 0.0
        thinning: 0.5
        min_episodes: 10
        patience: 5
        satisfied_return: 1.2
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 5
        - 10
        dead_band_scale:
        - 3.005
        - 6.0294
        feedback_probability:
        - 0.6164
        - 1.0
        engagement:
        - 0.7
        - 1.0
        min_episodes:
        - 7
        - 13
        patience:
        - 4
        - 7
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 8
        dead_band_scale: 1.637
        feedback_probability: 0.686
        error_probability: 0.0537
        decision_interval: 4
        engagement: 0.3339
        fatigue: 0.0029
        thinning: 0.1773
        min_episodes: 2
        patience: 24
        satisfied_return: 1.1515
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 2
        - 10
        dead_band_scale:
        - 0.3503
        - 2.9238
        feedback_probability:
        - 0.2
        - 1.0
        engagement:
        - 0.2807
        - 0.3871
        patience:
        - 20
        - 28
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.2084
        physical: 0.003
        temporal: 0.0651
        performance: 0.0
        effort: 0.0405
        frustration: 0.1757
      feedback_weight: 0.699
      performance_weight: 0.4383
      duration_weight: 0.0619
      error_weight: 0.0
      time_weight: 1.0
      participant_sd: 0.1009
      noise_sd: 0.139
  reacher:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 5
        dead_band_scale: 1.3496
        feedback_probability: 0.9668
        error_probability: 0.1292
        decision_interval: 6
        engagement: 0.1159
        fatigue: 0.1558
        thinning: 0.9621
        min_episodes: 49
        patience: 7
        satisfied_return: 0.5892
        satisfied_episodes: 1
        teleop_episodes: 6
      variation:
        reaction_delay:
        - 3
        - 7
        dead_band_scale:
        - 0.8825
        - 1.8168
        feedback_probability:
        - 0.6322
        - 1.0
        engagement:
        - 0.0491
        - 0.1827
        min_episodes:
        - 21
        - 50
        patience:
        - 3
        - 11
        teleop_episodes:
        - 3
        - 8
    action:
      teacher:
        action_model: perceived
        reaction_delay: 1
        dead_band_scale: 0.4384
        feedback_probability: 0.9422
        error_probability: 0.1713
        decision_interval: 2
        engagement: 0.753
        fatigue: 0.0043
        thinning: 0.1871
        min_episodes: 31
        patience: 48
        satisfied_return: 1.0646
        satisfied_episodes: 3
        teleop_episodes: 7
      variation:
        reaction_delay:
        - 0
        - 2
        dead_band_scale:
        - 0.25
        - 0.665
        feedback_probability:
        - 0.4552
        - 1.0
        engagement:
        - 0.5885
        - 0.9174
        min_episodes:
        - 24
        - 38
        patience:
        - 38
        - 50
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.5387
        physical: 0.4868
        temporal: 0.443
        performance: 0.0
        effort: 0.4868
        frustration: 0.2087
      feedback_weight: 0.2506
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0561
      participant_sd: 0.0951
      noise_sd: 0.171
  lunarlander:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 6
        dead_band_scale: 4.3505
        feedback_probability: 0.5935
        error_probability: 0.045
        decision_interval: 7
        engagement: 0.6069
        fatigue: 0.0002
        thinning: 0.1095
        min_episodes: 33
        patience: 2
        satisfied_return: 0.6998
        satisfied_episodes: 5
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 5
        - 7
        dead_band_scale:
        - 3.8399
        - 4.8611
        feedback_probability:
        - 0.5238
        - 0.6632
        engagement:
        - 0.478
        - 0.7358
        min_episodes:
        - 26
        - 40
        teleop_episodes:
        - 17
        - 21
    action:
      teacher:
        action_model: perceived
        reaction_delay: 5
        dead_band_scale: 4.9365
        feedback_probability: 0.6967
        error_probability: 0.1414
        decision_interval: 3
        engagement: 1.0
        fatigue: 0.0
        thinning: 0.5
        min_episodes: 10
        patience: 5
        satisfied_return: 1.2
        satisfied_episodes: 1
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 4
        - 6
        dead_band_scale:
        - 4.3171
        - 5.5558
        feedback_probability:
        - 0.6093
        - 0.7841
        engagement:
        - 0.7
        - 1.0
        min_episodes:
        - 7
        - 13
        patience:
        - 4
        - 7
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.4728
        physical: 0.609
        temporal: 0.484
        performance: 0.0458
        effort: 0.609
        frustration: 0.4708
      feedback_weight: 0.4153
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.1487
      time_weight: 0.0
      participant_sd: 0.109
      noise_sd: 0.1226
