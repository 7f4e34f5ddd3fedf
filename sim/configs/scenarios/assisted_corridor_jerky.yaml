# Assisted corridor following (4.1) for a user with random joystick jerks (omega spikes of
# 0.6 rad/s lasting 0.3-0.6 s, 0.2 per s), in the 1.8 m corridor of 4.1.5; `--seed` picks the jerks.
name: assisted_corridor_jerky
seed: 0
dt: 0.05
duration: 60.0
task: corridor_following
mode: analytic
world:
  corridor: {width: 1.8, length: 30.0}
robot:
  config: configs/robots/wheelchair.yaml
  start: [1.0, 0.0, 0.0]
user:
  model: jerky
  params: {amp: 0.6, rate: 0.2}
  goal: [22.0, 0.0]
