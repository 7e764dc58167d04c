"""Many robots, one show: lockstep over DDS (Cyclone DDS, the RTPS of ROS 2).

A conductor (`animotion show`) publishes the show clock and a timestamped,
sequence-numbered command log; each robot (`animotion run ROBOT --join SHOW`)
estimates the conductor's clock and computes its own frames from (plan, seed,
show clock, command log). Nothing here is imported unless a show runs, so the
core install never needs `cyclonedds` (the `show` extra). See docs/ros2.md.
"""
