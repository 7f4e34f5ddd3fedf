# The default scenario: assisted corridor following (4.1, with the fixes of qpctl) for a user
# who drifts into the right wall with a constant omega, in the 1.8 m corridor of 4.1.5.
name: assisted_corridor_drift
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
  model: drift
  params: {omega: -0.3}
  goal: [22.0, 0.0]
