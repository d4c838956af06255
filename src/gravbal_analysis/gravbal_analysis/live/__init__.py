"""The live path's core (no rclpy): robots as the simulator and the balancer see them, and the
per-state balance the balancer node publishes."""
