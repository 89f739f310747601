# a ROS map_server map whose origin is a typo (1e300 m): sapling must refuse it naming the field
image: ../../../sim/worlds/default.pgm
mode: trinary
resolution: 0.05
origin: [1e300, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
