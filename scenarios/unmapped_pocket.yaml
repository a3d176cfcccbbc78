# A pocket of walls the map does not show, open towards the start, across the way to the
# goal: tn.scenarios.unmapped_walls(0, "pocket"), rounded to 1 cm. A robot that trusts
# the map drives in; one with a lidar sees the walls, replans and goes round.
name: unmapped_pocket
start: [1.0, 4.62, 0.0]
goal: [19.0, 4.62]
world:
  bounds: [0.0, 20.0, 0.0, 12.0]
  circles:
  - [0.82, 11.22, 0.46]
  - [0.33, 9.79, 0.36]
  - [16.27, 0.03, 0.29]
  - [18.26, 10.29, 0.33]
  - [14.59, 8.76, 0.24]
robot_radius: 0.3
unknown:
  walls:                                  # x1, y1, x2, y2 (m): on no map
  - [10.55, 2.62, 10.55, 6.62]
  - [8.05, 2.62, 10.55, 2.62]
  - [8.05, 6.62, 10.55, 6.62]
