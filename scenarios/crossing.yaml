# A mover crossing the robot's way from the side: tn.scenarios.crossing(0), rounded to 1 cm
# (velocity to 1 mm/s). Its centre crosses the straight start-goal line 40 % along,
# at t = 6.7 s, when a robot driving that line at 0.6 m/s from t = 0 would be there.
name: crossing
start: [1.0, 6.27, -0.07]
goal: [11.0, 5.54]
world:
  bounds: [0.0, 12.0, 0.0, 12.0]
  circles: []
robot_radius: 0.3
movers:                                   # on no map: centre = position + velocity * t
- position: [5.72, 2.81]
  velocity: [-0.102, 0.47]
  radius: 0.26
