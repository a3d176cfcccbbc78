# A mover coming down the robot's way towards it: tn.scenarios.head_on(0), rounded to 1 cm
# (velocity to 1 mm/s): it walks at 0.44 m/s from 70 % along the straight
# start-goal line back towards the start, within 0.3 m of the line all the way.
name: head_on
start: [1.0, 6.27, -0.07]
goal: [11.0, 5.54]
world:
  bounds: [0.0, 12.0, 0.0, 12.0]
  circles: []
robot_radius: 0.3
movers:                                   # on no map: centre = position + velocity * t
- position: [8.06, 5.94]
  velocity: [-0.441, 0.036]
  radius: 0.26
