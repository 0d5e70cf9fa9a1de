# Simulated participants calibrated on people by `study calibrate` (do not edit by hand: run it again).
# Data: /tmp/c2/people (cartpole 5 sets, reacher 4 sets, lunarlander 2 sets).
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
  seconds: 1914.1
  storage: calibrated-2020.optuna.db
  loss:
    cartpole/perception/state: 0.0846
    cartpole/perception/action: 0.1224
    reacher/perception/state: 0.0184
    reacher/perception/action: 0.0451
    lunarlander/perception/state: 0.3711
    lunarlander/perception/action: 0.0083
    cartpole/teaching/tips: 4.0944
    cartpole/teaching/dcoach: 16.1871
    reacher/teaching/tips: 2.2567
    reacher/teaching/dcoach: 4.8933
    lunarlander/teaching/tips: 26.7346
    lunarlander/teaching/dcoach: 133.896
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
tasks:
  cartpole:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 10
        dead_band_scale: 1.6307
        feedback_probability: 0.9301
        error_probability: 0.082
        decision_interval: 1
        engagement: 0.6791
        fatigue: 0.0286
        thinning: 0.5501
        min_episodes: 4
        patience: 15
        satisfied_return: 0.9055
        satisfied_episodes: 5
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 8
        - 10
        dead_band_scale:
        - 1.2971
        - 1.9643
        feedback_probability:
        - 0.7398
        - 1.0
        engagement:
        - 0.5402
        - 0.8181
        min_episodes:
        - 3
        - 5
        patience:
        - 12
        - 18
        teleop_episodes:
        - 1
        - 44
    action:
      teacher:
        action_model: perceived
        reaction_delay: 8
        dead_band_scale: 3.2363
        feedback_probability: 0.6022
        error_probability: 0.2372
        decision_interval: 4
        engagement: 0.7369
        fatigue: 0.0139
        thinning: 0.793
        min_episodes: 10
        patience: 2
        satisfied_return: 1.0158
        satisfied_episodes: 2
        teleop_episodes: 18
      variation:
        reaction_delay:
        - 3
        - 10
        dead_band_scale:
        - 1.3733
        - 5.0994
        feedback_probability:
        - 0.2555
        - 0.9488
        engagement:
        - 0.3127
        - 1.0
        min_episodes:
        - 4
        - 16
        patience:
        - 1
        - 3
        teleop_episodes:
        - 10
        - 25
    tlx:
      base:
        mental: 0.3619
        physical: 0.0332
        temporal: 0.3557
        performance: 0.0
        effort: 0.0707
        frustration: 0.1757
      feedback_weight: 0.2781
      performance_weight: 0.4383
      duration_weight: 0.9383
      error_weight: 0.0
      time_weight: 0.0
      participant_sd: 0.1009
      noise_sd: 0.1655
  reacher:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 1
        dead_band_scale: 2.8851
        feedback_probability: 0.4828
        error_probability: 0.143
        decision_interval: 7
        engagement: 0.2351
        fatigue: 0.1339
        thinning: 0.7664
        min_episodes: 47
        patience: 41
        satisfied_return: 0.8533
        satisfied_episodes: 1
        teleop_episodes: 6
      variation:
        dead_band_scale:
        - 2.7341
        - 3.036
        feedback_probability:
        - 0.4575
        - 0.508
        engagement:
        - 0.2228
        - 0.2474
        min_episodes:
        - 45
        - 49
        patience:
        - 39
        - 43
        teleop_episodes:
        - 3
        - 8
    action:
      teacher:
        action_model: perceived
        reaction_delay: 0
        dead_band_scale: 0.8643
        feedback_probability: 0.7095
        error_probability: 0.1325
        decision_interval: 3
        engagement: 0.5244
        fatigue: 0.1347
        thinning: 0.584
        min_episodes: 18
        patience: 44
        satisfied_return: 0.9841
        satisfied_episodes: 4
        teleop_episodes: 7
      variation:
        dead_band_scale:
        - 0.6418
        - 1.0869
        feedback_probability:
        - 0.5268
        - 0.8922
        engagement:
        - 0.3894
        - 0.6594
        min_episodes:
        - 13
        - 23
        patience:
        - 33
        - 50
        teleop_episodes:
        - 5
        - 8
    tlx:
      base:
        mental: 0.6171
        physical: 0.6296
        temporal: 0.5859
        performance: 0.0
        effort: 0.6296
        frustration: 0.2087
      feedback_weight: 0.0535
      performance_weight: 0.4518
      duration_weight: 0.0
      error_weight: 0.1
      time_weight: 0.0
      participant_sd: 0.0951
      noise_sd: 0.1764
  lunarlander:
    state:
      teacher:
        action_model: perceived
        reaction_delay: 10
        dead_band_scale: 5.6917
        feedback_probability: 0.9424
        error_probability: 0.2619
        decision_interval: 9
        engagement: 0.4056
        fatigue: 0.0027
        thinning: 0.9755
        min_episodes: 40
        patience: 43
        satisfied_return: 1.006
        satisfied_episodes: 1
        teleop_episodes: 19
      variation:
        reaction_delay:
        - 8
        - 10
        dead_band_scale:
        - 4.8158
        - 6.5676
        feedback_probability:
        - 0.7973
        - 1.0
        engagement:
        - 0.3432
        - 0.468
        min_episodes:
        - 34
        - 46
        patience:
        - 36
        - 50
        teleop_episodes:
        - 17
        - 21
    action:
      teacher:
        action_model: perceived
        reaction_delay: 2
        dead_band_scale: 3.7076
        feedback_probability: 0.5686
        error_probability: 0.3274
        decision_interval: 2
        engagement: 0.6908
        fatigue: 0.049
        thinning: 0.7033
        min_episodes: 48
        patience: 48
        satisfied_return: 0.9072
        satisfied_episodes: 5
        teleop_episodes: 18
      variation:
        dead_band_scale:
        - 3.4454
        - 3.9699
        feedback_probability:
        - 0.5284
        - 0.6088
        engagement:
        - 0.6419
        - 0.7396
        min_episodes:
        - 45
        - 50
        patience:
        - 45
        - 50
        teleop_episodes:
        - 14
        - 21
    tlx:
      base:
        mental: 0.5665
        physical: 0.6845
        temporal: 0.5595
        performance: 0.0639
        effort: 0.6845
        frustration: 0.4889
      feedback_weight: 0.1898
      performance_weight: 0.1257
      duration_weight: 0.0
      error_weight: 0.1305
      time_weight: 0.0
      participant_sd: 0.109
      noise_sd: 0.1221
