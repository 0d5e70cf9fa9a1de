# Robot fishing: teaching a (simulated) KUKA LBR iiwa 7 to swing a ball on a thread into a cup, with
# TIPS, as in the paper's validation (thesis sections 4.2.2 and 5.3, Table 4.1's last column, Figure
# 5.3). The task is tips/tasks.py's `fishing` (MuJoCo model tips/assets/fishing.xml; 30 s rounds of
# 300 steps of 0.1 s; feedback on the end effector's x and z, e = 5 cm).
#
# Design: one task; two conditions in a fixed order: state-space teleoperation first (the participant
# gets to know the arm and the keys by driving it, and it is the comparison: what the person achieves
# alone), then teaching with TIPS for up to 100 rounds, as the paper's demonstrator did. The platform's
# own practice block (action-space teleoperation) is off: the first condition is the practice.
#
# The report of this study has the analogue of Figure 5.3b (return and feedback rate over rounds,
# rolling window of 10) with the real robot's curve from 2020 drawn beside it.
#
# Measured on the project's 2-core machine (shared): one simulated participant through both
# conditions at 100 rounds each takes about 10 minutes.

name: fishing
description: >-
  Robot fishing with TIPS: a simulated KUKA LBR iiwa 7 swings a ball on a thread into a cup, taught
  with state-space feedback on the end effector (validation task of the TIPS paper).
seed: 2020

texts:
  welcome: |
    Welcome, and thank you for taking part!

    On the screen is a robot arm seen from the side. A ball hangs from the end of the arm on a
    thread, and there is a cup on a stand. The goal is to get the ball into the cup and to keep it
    there: bring the ball above the cup, wait until it hangs still over the cup's opening, then
    lower the arm so that the ball drops in - and then keep the arm still.

    First you drive the arm yourself with the arrow keys for a few rounds. Then you teach a computer
    program (the "agent") to do it: the agent moves the arm, and you press the arrow keys to say
    where the end of the arm should go instead when it goes wrong. The agent learns from your
    corrections, so it should need fewer of them over time. Each round lasts 30 seconds; after every
    round you see a score. You may stop teaching when the agent does the task well.

    After each part you answer six short questions about how demanding it felt. You may take a break
    between rounds, and you may stop at any time without giving a reason.
  thanks: |
    That was the last part - thank you very much for your time and your help!
    You may close this window now.

conditions:
  - id: teleop_state
    method: teleop_state
    space: state
    label: "Drive it yourself: keys say where the end of the arm should go"
    instructions: |
      You are in control. Each arrow key says where the end of the arm should move next, and the
      computer works out how to turn the joints to get there. Hold Z to keep the arm still.
      Get the ball into the cup and keep it there.
  - id: tips
    method: tips
    space: state
    label: "Teach the agent: keys correct where the end of the arm goes"
    instructions: |
      The agent moves the arm and you teach it. When the end of the arm goes the wrong way, hold the
      arrow key for where it should go instead; when the ball lies in the cup and the arm still
      moves, hold Z to teach it to keep still. When it does well, press nothing.

tasks:
  - task: fishing
    participants: 4

episodes:
  max_per_condition: 100        # the paper taught the robot for 100 rounds
  evaluation_rollouts: 10       # policy-only rollouts after every TIPS round (the old code ran 9)
  practice: 0                   # the first condition (state-space teleoperation) is the practice

counterbalancing: fixed         # teleoperation first: it teaches the keys

questionnaire:
  tlx:
    scale: raw10
    pairwise: false

# Simulated participants: the fishing teacher of tips/teachers/fishing.py with the platform's human
# imperfections (tips/teachers/params.py; steps here are 100 ms, so a reaction delay of 2 is 0.2 s).
# patience 100: the paper's demonstrator taught all 100 rounds, so the plateau rule does not end the
# teaching early. benchmarks/fishing.py teaches with these same parameters (without the variation).
simulated:
  teacher:
    patience: 100
  variation:
    reaction_delay: [1, 3]
    feedback_probability: [0.7, 0.9]
    error_probability: [0.02, 0.08]
  tlx: {}

analysis:
  success_threshold: 0.4
  gail_timesteps:
    fishing: 60000
  bc_epochs: 200
