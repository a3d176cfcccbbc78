# The office floor of scenarios/maps/office.yaml (a ROS map_server map: 400 x 300 cells at
# 0.05 m): from a room at the bottom left, along the corridor, into the top right room.
name: office
start: [2.3, 3.0, 1.5707963267948966]
goal: [16.8, 12.0]
world:
  map: maps/office.yaml
robot:
  radius: 0.3
