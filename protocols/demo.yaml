# A small version of the TIPS study (protocols/tips-corl2020.yaml) for trying the platform out:
# the same four conditions and the same design, but few participants, few short sessions and
# smaller budgets (BC / GAIL too), so that simulating every participant takes a minute or two on
# 2 cores. Its numbers say nothing about the methods; use it to see the whole pipeline work
# (simulate -> store -> report), or to test a change quickly.
#
# Measured on the project's 2-core machine: `study simulate --protocol protocols/demo.yaml
# --workers 2` ran all 12 participants (4 conditions x 6 episodes + 1 practice each) in 77 s.
# Per participant on one core (tips.rollout.teach): CartPole ~6 s, Reacher ~12 s, LunarLander
# ~15 s; drop the LunarLander group for an even faster demo. With the calibrated profile (now the
# default) the demo does the same work: 273 s against 277 s for the oracle teachers, run one after the
# other on that machine while it was shared (load average ~11 on 2 cores); on a faster 2-core machine
# 12 s against 15 s, and `study analyze` of it 33 s (BC* and GAIL* 27 s of that).

name: demo
description: >-
  Demo: the TIPS study in miniature (4 participants per task, 6 episodes per condition).
seed: 7
# data_dir: data/demo        # the default; relative to the directory you run `study` from

texts:
  welcome: |
    Welcome to the demo of the study platform!

    You will see a practice round and then four short parts: two where you drive the machine
    yourself with the arrow keys, and two where you teach a computer program (the "agent") by
    correcting it with the arrow keys. Each part has at most {max_rounds} rounds. After each part there
    are six short questions about how demanding it felt. You may stop at any time.
  thanks: |
    That is the end of the demo - thank you! You may close this window now.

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
      machine should move next, and the computer works out how to get there.
  - id: dcoach
    method: dcoach
    space: action
    label: "Teach the agent: keys correct its actions"
    instructions: |
      The agent drives and you teach it. When it works a control the wrong way, hold the
      arrow key for the way it should push instead; when it does well, press nothing.
  - id: tips
    method: tips
    space: state
    label: "Teach the agent: keys correct where it goes"
    instructions: |
      The agent drives and you teach it. When it is heading the wrong way, hold the arrow key for
      where it should go instead; when it does well, press nothing.

# 4 participants per task fill the 4-order Williams square exactly (ids 1-4, 5-8, 9-12).
# Exploration before the first episode (N_e) is cut: it dominates a short TIPS session.
tasks:
  - task: cartpole
    participants: 4             # N_e is already small (500)
  - task: reacher
    participants: 4
    overrides:
      n_explore: 3000           # paper: 10 000
  - task: lunarlander
    participants: 4
    overrides:
      n_explore: 5000           # paper: 20 000

episodes:
  max_per_condition: 6          # paper: 50; a simulated teacher stops by its own (fitted) rule, or here
  evaluation_rollouts: 3        # paper's code: 9-10
  practice: 1

counterbalancing: williams

questionnaire:
  tlx:
    scale: raw10
    pairwise: false

# Simulated participants (`study simulate`): the profile calibrated on the 2020 participants, as in
# tips-corl2020.yaml (which says what it is and how far to trust it); "oracle" selects the earlier
# teachers whose action-space keys come from an expert controller:
#   simulated:
#     profile: oracle
#     variation: {reaction_delay: [1, 3], feedback_probability: [0.7, 0.9], error_probability: [0.02, 0.08]}
# Each participant's values come from their seed.
simulated:
  profile: calibrated-2020.yaml
  teacher: {}
  variation: {}
  tlx: {}

analysis:
  success_threshold: 0.4
  gail_timesteps:               # paper's budgets: 80 000 / 180 000 / 250 000; far too small to learn
    cartpole: 5000
    reacher: 5000
    lunarlander: 5000
  bc_epochs: 50
