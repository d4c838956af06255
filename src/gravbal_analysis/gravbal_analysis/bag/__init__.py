"""rosbag2-layout MCAP bags without rosbag2: type definitions, writing, reading, re-indexing
(no rclpy; the recorder and player nodes wrap them)."""
