"""rclpy nodes, one per file, each a thin translation between messages and the core."""
