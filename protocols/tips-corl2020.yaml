# The TIPS study ("Interactive Imitation Learning in State-Space", CoRL 2020; the MSc thesis in
# seed/tips-thesis.txt, chapters 4-5), as this platform runs it.
#
# Design: between-subject in task (each participant does one task), within-subject in condition
# (each participant does all four conditions, in a counterbalanced order). 22 participants:
# 8 CartPole, 8 Reacher, 6 LunarLander, as in the paper.
#
# Loading this file validates it; every error names the file, line and field. Anything left out
# takes its default (study/protocol.py); values below that equal a default are there to be seen.

name: tips-corl2020
description: >-
  Teaching in state space (TIPS) vs in action space (D-COACH), and teleoperation in both spaces,
  by non-expert participants on CartPole, Reacher and LunarLander (CoRL 2020).
seed: 2020                    # every participant's seed derives from this and the participant id
# data_dir: data/tips-corl2020 # the default; relative to the directory you run `study` from

# What participants read first and last. Adapt the welcome to your ethics approval and
# information sheet (e.g. what is stored, and how to withdraw).
texts:
  welcome: |
    Welcome, and thank you for taking part!

    In this session you will work with a small simulated machine on the screen: a cart that
    balances a pole, a robot arm that reaches for a target, or a spacecraft that lands. You do
    not need any experience with robots or computer games.

    The session has a short practice round and then four parts. In two parts you drive the
    machine yourself with the arrow keys. In the other two you teach a computer program (the
    "agent") to do the task: the agent tries, and you press keys to correct it when it goes
    wrong. The agent learns from your corrections, so it should need fewer of them over time.
    Before each part the screen explains what your keys do.

    Each part is a series of short rounds (at most {max_rounds}). After every round you see a score; it
    tells you how well the round went. You may end a part when you feel you cannot do better.
    After each part you answer six short questions about how demanding it felt.

    There are no right or wrong answers: we are testing the methods, not you. You may take a
    break between rounds, and you may stop at any time without giving a reason. Your results
    are stored under a participant number, not under your name.
  thanks: |
    That was the last part - thank you very much for your time and your help!
    You may close this window now. If you have any questions about the study, please ask
    the researcher.

# The four conditions. `method` is what runs; `space` must agree with it (tips and teleop_state:
# state; dcoach and teleop_action: action). `label` and `instructions` are what participants read;
# the keys for each task are shown on screen from the task's key help (tips/tasks.py).
conditions:
  - id: teleop_action
    method: teleop_action
    space: action
    label: "Drive it yourself: keys work the controls directly"
    instructions: |
      You are in control. Each arrow key works one of the machine's controls directly (the screen
      shows what each key does), for as long as you hold it down. Try to get the best score you can.
  - id: teleop_state
    method: teleop_state
    space: state
    label: "Drive it yourself: keys say where it should go"
    instructions: |
      You are in control, but you do not work the controls. Instead, each arrow key says where the
      machine should move next (for example "tip of the pole to the left"), and the computer
      works out how to get there. Try to get the best score you can.
  - id: dcoach
    method: dcoach
    space: action
    label: "Teach the agent: keys correct its actions"
    instructions: |
      The agent drives and you are its teacher. When it works a control the wrong way,
      hold the arrow key for the way it should push instead; when it does well, press nothing.
      It learns from every correction. Keep teaching until it does the task on its own or stops
      getting better.
  - id: tips
    method: tips
    space: state
    label: "Teach the agent: keys correct where it goes"
    instructions: |
      The agent drives and you are its teacher. When it is heading the wrong way, hold the arrow
      key for where it should go instead (for example "tip of the pole to the left"); when it
      does well, press nothing. It learns from every correction. Keep teaching until it does the
      task on its own or stops getting better.

# Participants. A count takes the next free ids in file order: 1-8, 9-16, 17-22. You may give ids
# instead: participants: "1-8" (in quotes) or [1, 2, 3].
# Table 4.1 of the thesis is each task's default (tips/tasks.py), so no overrides are needed.
# Any Task field can be overridden per group, e.g.
#   overrides:
#     error_constant: 0.1       # e: the state change one key press asks for (TIPS)
#     n_explore: 500            # N_e: random exploration steps before the first episode
#     n_action_samples: 500     # N_a: candidate actions (continuous tasks)
#     fdm_lr: 0.005             # learning rates (the old code effectively used 0.001)
#     policy_lr: 0.005
#     update_fdm_every_episode: true   # false: the old code's model, fixed after exploration
#     dcoach_label_state: current      # previous: the old code's D-COACH label on s_{t-1}
#     max_steps: 490            # episode limit (Reacher: the old code used 490)
#     step_ms: 50               # how long one step lasts for a person
#     hold_key: z               # Reacher's "hold still" key (null: none)
#
# The paper's design as it reads: 22 sets, each person one task (ids 1-8, 9-16, 17-22). The 2020
# study in fact had 8 people do one to three tasks; to write that, list the same ids in the groups
# of several tasks - each (participant, task) is then a set with its own order (the task's square)
# and seed, and `study run --participant 2` runs that person's next unfinished set (--task names one):
#   - task: cartpole
#     participants: "1-8"
#   - task: reacher
#     participants: "1,2,4,5,6,7,8"
#   - task: lunarlander
#     participants: "2,5,6,8"
tasks:
  - task: cartpole
    participants: 8
  - task: reacher
    participants: 8
  - task: lunarlander
    participants: 6             # not a multiple of 4: two orders are used twice (a plan warning)

episodes:
  max_per_condition: 50         # the paper's limit; a participant may stop a condition earlier
  evaluation_rollouts: 10       # policy-only rollouts after every episode of TIPS / D-COACH
  practice: 1                   # action-space teleoperation before the first condition, not analysed

# williams: balanced Latin square (each condition once in each position, each condition followed by
# each other equally often); 4 conditions -> 4 orders. Other schemes: full (all 24 orders), fixed
# (the order above for everyone), random (seeded random orders).
counterbalancing: williams

questionnaire:
  tlx:
    scale: raw10                # the paper's 0..10 ratings (Appendix B); tlx100: 0..100 in steps of 5
    pairwise: false             # the paper used raw TLX, without the 15 pairwise weights

# Simulated participants (`study simulate`): the profile calibrated on the 2020 participants
# (`study calibrate --data DIR --out protocols/calibrated-2020.yaml`): per task and feedback space one
# teacher that knows only what a person can see, the same for teleoperation and corrective teaching in
# that space, with its spread between people, and a NASA-TLX model driven by what the person
# experienced. Each participant's values come from their seed. Held against the people it passes
# about two thirds of its fit targets, and the policies its teachers teach learn far less than the
# people's did (python -m benchmarks.calibration; the README's "Simulated participants"): use it to
# pilot and test the pipeline, not to predict a study's outcome.
# `teacher` and `variation` here apply over the profile's, for every task and space; leave them empty
# to simulate the profile as it was fitted.
# The earlier teachers (action-space keys from an expert controller, the COACH papers' simulated
# teacher) stay available as the profile "oracle", e.g.
#   simulated:
#     profile: oracle
#     teacher: {}               # e.g. {reaction_delay: 2, feedback_probability: 0.8}
#     variation:
#       reaction_delay: [1, 3]  # in steps: 75 / 50 / 80 ms each (step_ms of each task)
#       feedback_probability: [0.7, 0.9]
#       error_probability: [0.02, 0.08]
simulated:
  profile: calibrated-2020.yaml
  teacher: {}
  variation: {}
  tlx: {}

analysis:
  success_threshold: 0.4        # normalised return for a teleoperation episode to count for BC* / GAIL*
  gail_timesteps:               # the old code's budgets
    cartpole: 80000
    reacher: 180000
    lunarlander: 250000
  bc_epochs: 200
