# gravbal suite: every node and its parameters, in the ROS 2 parameter-file format.
#
# `gravbal up` (and `gravbal demo`) start one process per top-level key. The key is the node's
# fully qualified name /<namespace>/<node>, and the node name picks the executable: sim
# (gravbal_sim), balancer, analyser, recorder, player (gravbal_analysis). Every process gets
# this file as --params-file, so each reads its own section. launch/gravbal.launch.py starts
# the same nodes from the same file on a full ROS 2 install.
#
# The simulators start publishing once the balancer and the recorder subscribe to them (the
# bring-up calls their ~/start); rates are per robot, up to 1000 Hz.

/puma560/sim:
  ros__parameters:
    robot: puma560
    trajectory: puma560_pick_and_place
    rate: 250.0
    loop: true

/delta/sim:
  ros__parameters:
    robot: delta
    trajectory: delta_fig14_line_circle
    speed_level: table2_medium
    rate: 250.0
    loop: true

/puma560/balancer:
  ros__parameters:
    robot: puma560
    mechanism: parallelogram
    design: physical

/delta/balancer:
  ros__parameters:
    robot: delta
    mechanism: pantograph
    design: physical

/analyser:
  ros__parameters:
    robots: [puma560, delta]
    design: physical
    output_dir: output

/recorder:
  ros__parameters:
    output_dir: bags
    qos_depth: 10000          # 10 s of a 1 kHz topic: a recorder that falls behind loses nothing
    compression: zstd
    max_bag_duration: 0.0
    max_bag_size: 0
