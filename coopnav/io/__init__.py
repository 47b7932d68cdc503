"""Log and result I/O at the edge: atomic writes, and later ROS bags."""
