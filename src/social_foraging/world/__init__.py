"""The pymunk physical world (metres, seconds, constant dt); no ROS in here."""
