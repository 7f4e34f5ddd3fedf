# Across a real crowd (issue 12): the pedestrians of UCY's zara01 (Lerner et al. 2007, the
# original 0.4 s annotations, sim.replayed), replayed from t = 214 s of the recording, with the
# chair crossing their main flow on Risk-RRT's plan (thesis 5.3.3; a plan every 0.3 s grown for
# 300 RRT iterations and delivered 0.08 s after its snapshot). The recording's frame is shifted
# by (7.5, -13) m: the chair crosses the walkway's flow along the world's x axis, from
# (-6.5, 13) to (2, 13) of the recording. The people do not react to the chair; they appear and
# leave as the recording has them. There are no walls in the recording: the "corridor" is 16 m
# wide, wider than the walkway. Social measures (distance to people, intimate zone entries,
# personal space and O-space encroachments) are in result.json; each tick's in trajectory.csv.
#   asc run crowd_zara01                 # the planner alone
#   asc run crowd_zara01 --mode qp       # shared with an ideal user under the safety levels
name: crowd_zara01
dt: 0.05
duration: 35.0
task: navigation
mode: autonomous
world:
  corridor: {width: 16.0, length: 15.0}
  replay:
    scene: zara01
    data: ../shared/data/eth_ucy/original   # the dataset's original/ folder (beside this file, or from the working directory)
    t0: 214.0
    origin: [7.5, -13.0, 0.0]
robot:
  start: [1.0, 0.0, 0.0]
user:
  model: ideal
  goal: [9.5, 0.0]
planner: {name: riskrrt, period: 0.3, budget: 0.08, iterations: 300}
