"""Reading and writing rosbag2-compatible MCAP files."""
