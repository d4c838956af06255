"""The ROS 2 nodes (rclpy): analyser, balancer, recorder, player, their common runtime and the
service client helpers. Each node wraps the core in a few lines per callback."""
