# Random forest: tn.scenarios.random_forest(0.1, seed=1, size=(12, 9)), rounded to 1 cm.
# 0.1 circles per m^2 on 12 x 9 m: 11 circles.
name: forest
start: [1.0, 4.58, 0.3]
goal: [11.0, 7.65]
world:
  bounds: [0.0, 12.0, 0.0, 9.0]
  circles:
  - [1.73, 1.83, 0.45]
  - [11.38, 2.36, 0.57]
  - [3.74, 6.75, 0.22]
  - [5.08, 2.52, 0.41]
  - [9.93, 4.37, 0.38]
  - [4.91, 8.83, 0.22]
  - [6.6, 8.65, 0.46]
  - [0.33, 6.52, 0.54]
  - [9.04, 4.87, 0.44]
  - [6.46, 2.49, 0.3]
  - [3.96, 1.45, 0.54]
robot_radius: 0.3
